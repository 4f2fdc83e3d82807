"""The documentation's sources: the theory page's evidence, the API reference's coverage."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

import flexhub

DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.fixture(scope="module")
def evidence():
    spec = importlib.util.spec_from_file_location(
        "flexhub_evidence", DOCS / "_ext" / "flexhub_evidence.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.evidence()


def test_each_correction_of_the_seed_is_borne_out(evidence):
    e = evidence
    # Eq. 24: the corrected f is expm's; the printed Re{cos σx} is not (β < 0)
    assert abs(e["f_corrected"] - e["f_expm"]) < 1e-13 and abs(e["f_printed"] - e["f_expm"]) > 0.5
    # Eqs. 13-14 (and 28-29): the corrected closed form is RK45's, on real s and on s = jω
    assert e["gss_rk45_real"] < 1e-10 and e["gss_rk45_jw"] < 1e-10
    assert e["gss_printed_jw"] > 0.5
    # Eqs. 35, 38: the corrected assumed modes reproduce the printed Table 2
    assert e["am_table2"] < 2e-5 and e["am_table2_table1"] < 2e-4 and e["am_above_exact"]
    assert e["phi_root"] == 0 and e["phi_tip_curvature"] < 1e-12
    # Eq. 31: rigid body at low frequency, the hub alone at high frequency
    assert e["rigid_limit"] < 1e-8 and e["hub_limit"] < 1e-4
    # the printed closed form cancels at high frequency: visible, not rounding
    assert e["gss_sigma_l"] > 8 and e["gss_cancellation"] > 1e-8


def test_the_theory_page_quotes_every_number_it_computes_and_no_other(evidence):
    text = (DOCS / "theory.md").read_text(encoding="utf-8")
    used = set(re.findall(r"\{\{\s*(\w+)\s*\}\}", text))
    assert used == set(evidence)


def test_the_api_reference_lists_every_public_name():
    text = (DOCS / "api.rst").read_text(encoding="utf-8")
    listed = set(re.findall(r"^   (\w+)$", text, flags=re.M))
    public = set(flexhub.__all__) - {"__version__"}
    assert public <= listed, sorted(public - listed)
    assert listed <= public, sorted(listed - public)
    assert "__version__" in text


def test_the_readme_gives_the_docs_command():
    readme = (DOCS.parent / "README.md").read_text(encoding="utf-8")
    assert 'python -m pip install -e ".[docs]"' in readme
    assert "python -m sphinx -W --keep-going -b html docs docs/_build/html" in readme


def test_the_built_reference_has_a_page_per_public_name_with_its_parameters():
    import os

    html = Path(os.environ.get("FLEXHUB_DOCS_HTML", DOCS / "_build" / "html"))
    if not (html / "api.html").exists():
        if os.environ.get("FLEXHUB_REQUIRE_BROWSER") == "1":
            raise AssertionError(f"the documentation is not built at {html}")
        pytest.skip(f"the documentation is not built at {html}")
    for name in set(flexhub.__all__) - {"__version__"}:
        page = html / "generated" / f"flexhub.{name}.html"
        assert page.exists(), name
        text = page.read_text(encoding="utf-8")
        if callable(getattr(flexhub, name)) and name not in ("CertificationError",):
            assert "Parameters" in text, name
