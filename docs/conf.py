"""Sphinx configuration of the tescharge API reference (``make docs``)."""

from tescharge import __version__

project = "tescharge"
author = "tescharge contributors"
copyright = "2026, tescharge contributors"
release = __version__
version = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinx.ext.mathjax",
]

# The reference is built offline in CI: no intersphinx, no remote fetches.
templates_path = ["_templates"]
exclude_patterns = ["_build"]

# One stub page per module, recursively, so a new module appears without editing the docs.
autosummary_generate = True
autosummary_imported_members = False
# Modules whose page leaves out the summary table (their members are documented in full): the first
# sentence of a docstring there splits inside an inline literal (``a .. b``), which autosummary reports.
# To be removed once those docstrings are fixed (their owners are editing these files).
autosummary_context = {
    "no_summary_table": [
        "tescharge.planning.commissioning",  # commissioning_charges, stratified_charges
        "tescharge.planning.plan",  # scenario_profiles
    ],
}
autodoc_member_order = "bysource"
autodoc_class_signature = "mixed"
autodoc_preserve_defaults = False

# numpy-style docstrings throughout the package. numpydoc (not napoleon) because it makes each
# docstring's References labels ([1], [2], ...) unique, which several functions of a module share.
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

html_theme = "alabaster"
html_title = f"tescharge {version}"
html_static_path = []
