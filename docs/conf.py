"""Sphinx configuration of the diskjet documentation.

Build: ``sphinx-build -W -b html docs docs/_build/html`` (``pip install -e ".[docs]"``).
The scene-file and output-format references are generated from the code at
build time (``docs/_ext/diskjet_docs.py`` calls :mod:`diskjet._reference`).
"""
import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(DOCS.parent))  # the package of this source tree, installed or not
os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # building the reference scenes needs no parallel passes

import diskjet  # noqa: E402

project = "diskjet"
author = "the diskjet developers"
copyright = "2026, the diskjet developers"
release = diskjet.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "numpydoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "diskjet_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_generated", "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["colon_fence", "dollarmath", "deflist"]
myst_heading_anchors = 3  # links such as disk.md#unit-spellings

autodoc_default_options = {"members": True, "member-order": "bysource", "ignore-module-all": True}
autodoc_typehints = "none"  # the numpydoc sections state types and units
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks = set()

html_theme = "alabaster"
html_title = f"diskjet {release}"
html_theme_options = {
    "description": "3D SPH accretion disks and pseudo-MHD jets",
    "fixed_sidebar": True,
    "page_width": "1180px",
    "sidebar_width": "230px",
}
html_static_path = []
