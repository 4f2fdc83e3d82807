"""Sphinx configuration of the flexhub documentation.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html`` (the README's docs
command). The tutorials in ``docs/tutorials`` are sphinx-gallery scripts, executed at every build;
their figures come from that run. The theory page's evidence numbers are computed at build time
by ``docs/_ext/flexhub_evidence.py``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import flexhub  # noqa: E402

project = "flexhub"
author = "the flexhub developers"
copyright = "2026, the flexhub developers"
release = flexhub.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.intersphinx",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "flexhub_evidence",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "tutorials/README.rst", "**/*.ipynb"]
myst_enable_extensions = ["substitution", "colon_fence", "deflist"]
myst_heading_anchors = 3

# API reference: one page per public name, parameters from the numpydoc sections
templates_path = ["_templates"]
autosummary_generate = True
autodoc_default_options = {"members": True, "inherited-members": False}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry types and units
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

intersphinx_mapping: dict[str, tuple[str, str | None]] = {}  # offline builds: no inventories

sphinx_gallery_conf = {
    "examples_dirs": "tutorials",
    "gallery_dirs": "auto_tutorials",
    "filename_pattern": r"/tutorial_",
    "ignore_pattern": r"__init__\.py",
    "within_subsection_order": "FileNameSortKey",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "plot_gallery": os.environ.get("FLEXHUB_DOCS_RUN", "1") != "0",
}

html_theme = "pydata_sphinx_theme"
html_title = f"flexhub {release}"
html_static_path = ["_static"]
html_css_files = ["flexhub.css"]
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_sidebars = {"**": ["sidebar-nav-bs"]}
html_show_sourcelink = False
# matplotlib figures have white backgrounds: light by default (an empty default logs a console
# error from the theme on a first visit, which the browser test catches)
html_context = {"default_mode": "light"}


# ---------------------------------------------------------------- docstrings
# The docstrings write moduli as |s| and |σ|L, which reStructuredText would read as substitution
# references; show them as literals instead.
import re  # noqa: E402

_MODULUS = re.compile(r"(?<![`|\w])\|([^|`\s][^|`\n]*?)\|(\w*)(?![`|_])")


def _literal_moduli(app, what, name, obj, options, lines):
    for i, line in enumerate(lines):
        row = line.strip()
        if "|" in line and not (row.startswith(("+", "|")) and row.endswith(("+", "|"))):
            lines[i] = _MODULUS.sub(r"``|\1|\2``", line)


def setup(app):
    app.connect("autodoc-process-docstring", _literal_moduli, priority=400)
