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
autosummary_context = {"no_summary_table": []}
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
