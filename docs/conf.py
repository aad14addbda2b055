"""Sphinx configuration of the ldvkit documentation.

Build (from the repository root, with the ``docs`` extra installed: ``pip install -e ".[docs]"``)::

    python -m sphinx -W docs docs/_build

``-W`` turns every warning into an error (CI builds it so).  The gallery (``docs/examples``) and the tutorial
(``docs/tutorial``) are executed on every build: each is small (short chains, the bundled sample data), so the
whole build takes about a minute on two cores.
"""
import os
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

import ldvkit  # noqa: E402

project = "ldvkit"
author = "the ldvkit developers"
copyright = "the ldvkit developers, BSD-3-Clause"  # noqa: A001
release = version = ldvkit.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
templates_path = ["_templates"]
exclude_patterns = ["_build", "**/.ipynb_checkpoints", "tutorial", "examples",
                    "auto_examples/*.ipynb", "auto_tutorial/*.ipynb"]

# ---- API reference: autosummary pages from the numpydoc docstrings ----
autosummary_generate = True
autosummary_imported_members = False
autodoc_typehints = "none"              # the numpydoc Parameters sections carry types and units
numpydoc_show_class_members = False     # the class template lists the members
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True
numpydoc_xref_param_type = False
add_module_names = False

# ---- Markdown (docs/DESIGN.md is included as it is) ----
myst_heading_anchors = 3
suppress_warnings = ["myst.header", "myst.xref_missing"]

# ---- the gallery and the tutorial, executed on every build ----
sphinx_gallery_conf = {
    "examples_dirs": ["tutorial", "examples"],
    "gallery_dirs": ["auto_tutorial", "auto_examples"],
    "filename_pattern": r"/plot_",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "abort_on_example_error": True,
    "reset_modules": ("matplotlib",),
    "matplotlib_animations": False,
    "remove_config_comments": True,
    "show_memory": False,
    "plot_gallery": "True",
}

# ---- HTML ----
html_theme = "pydata_sphinx_theme"
html_title = f"ldvkit {release}"
html_theme_options = {"navigation_with_keys": False, "show_prev_next": False, "navbar_align": "left",
                      "secondary_sidebar_items": ["page-toc"]}
html_static_path = []
html_show_sourcelink = False

# numba's caching and matplotlib's font cache print notes on a fresh machine; they are not about the docs
warnings.filterwarnings("ignore", message=".*Matplotlib is building the font cache.*")
