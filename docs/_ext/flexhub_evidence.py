"""The theory page's evidence, computed at build time (a Sphinx extension).

Each correction to the seed's printed equations is backed by a number computed here, against an
independent route (scipy's ``expm``, RK45, the seed's Table 2, closed-form limits), and put on
the page through MyST substitutions (``{{ name }}``). Nothing on the page is typed in.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from flexhub import AssumedModesModel, ExactModel, HubBeam
from flexhub.exact.gss import GSS, fundamental_family, fundamental_seed
from flexhub.report.paper import SEED_TABLE2, _expm_f  # f = exp(Qx)[0, 0] by scipy's expm


def evidence() -> dict[str, Any]:
    """Every number the theory page quotes, as floats (the tests read these)."""
    system = HubBeam.paper()
    exact = ExactModel(system)
    gss = GSS(system)
    beta, x = -0.5, 1.3
    f_expm = complex(_expm_f(beta, np.array([x]))[0])
    f_fixed = complex(fundamental_family(beta, x)[0])
    f_seed = complex(fundamental_seed(beta, x))
    real = gss.paper_check(2.0, 0.1)
    w_exact = exact.natural_frequencies(6)
    jw = gss.paper_check(1j * 0.5 * w_exact[0], 0.1)
    z_seed = gss.states_seed(1j * 0.5 * w_exact[0], jw.x, 0.1)[2]
    am = AssumedModesModel(system.replace(tip_mass=0.156941), 20).natural_frequencies(6)
    am_table1 = AssumedModesModel(system, 20).natural_frequencies(6)
    basis = AssumedModesModel(system, 6)
    L = np.array([0.0, system.length])
    w6 = 0.99 * w_exact[5]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g_gss = complex(gss.hub_angle(1j * w6))
    g_ex = complex(exact.hub_angle(1j * w6))
    lo, hi = 1e-4j, 1e7j
    return {
        "f_expm": f_expm.real,
        "f_corrected": f_fixed.real,
        "f_printed": f_seed.real,
        "f_corrected_error": abs(f_fixed - f_expm),
        "gss_rk45_real": float(np.max(real.error) / np.max(np.abs(real.closed_form))),
        "gss_rk45_jw": float(np.max(jw.error) / np.max(np.abs(jw.closed_form))),
        "gss_printed_jw": float(
            np.max(np.abs(z_seed - jw.closed_form)) / np.max(np.abs(jw.closed_form))
        ),
        "jw_omega": 0.5 * float(w_exact[0]),
        "am_table2": float(np.max(np.abs(am / np.array(SEED_TABLE2) - 1))),
        "am_table2_table1": float(np.max(np.abs(am_table1 / np.array(SEED_TABLE2) - 1))),
        "am_above_exact": bool(np.all(am_table1 > w_exact)),
        "phi_root": float(np.max(np.abs(basis.basis(L[:1], 0)) + np.abs(basis.basis(L[:1], 1)))),
        "phi_tip_curvature": float(np.max(np.abs(basis.basis(L[1:], 2)))),
        "rigid_limit": abs(complex(exact.hub_angle(lo)) * system.total_inertia * lo**2 - 1),
        "hub_limit": abs(complex(exact.hub_angle(hi)) * system.hub_inertia * hi**2 - 1),
        "gss_sigma_l": float(gss.sigma_L(1j * w6)),
        "gss_cancellation": abs(g_gss / g_ex - 1),
        "w6": float(w6),
    }


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float) and (abs(v) < 1e-3 or abs(v) >= 1e4) and v != 0:
        mant, exp = f"{v:.1e}".split("e")
        return f"{mant} × 10{str(int(exp)).translate(_SUPERSCRIPT)}"
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def _config_inited(app: Any, config: Any) -> None:
    subs = dict(config.myst_substitutions or {})
    subs.update({k: _fmt(v) for k, v in evidence().items()})
    config.myst_substitutions = subs


def setup(app: Any) -> dict[str, Any]:
    app.connect("config-inited", _config_inited)
    return {"parallel_read_safe": True, "version": "1"}
