"""Sphinx configuration of the vkc-gym docs site (``make docs``).

Sphinx + furo + myst-parser, as Gymnasium's docs. Two kinds of page are generated at build time, from the code, into
``docs/_generated/`` (never committed, so they cannot drift): one page per environment (``_ext/env_pages.py``) and
the API reference's module pages (``_ext/api_pages.py``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))
os.environ.setdefault("MUJOCO_GL", "egl")

import vkc_gym  # noqa: E402

project = "vkc-gym"
author = "the vkc-gym authors"
copyright = "the vkc-gym authors, BSD-3-Clause"
release = vkc_gym.__version__
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "sphinx.ext.mathjax",
    "env_pages",
    "api_pages",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "residual/**"]
myst_enable_extensions = ["colon_fence", "dollarmath", "deflist"]
myst_heading_anchors = 3

autodoc_default_options = {"show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_mock_imports: list[str] = []
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_attr_annotations = True
# the type hints name numpy/mujoco/pinocchio classes that have no inventory here: keep them as plain text
nitpicky = False

html_theme = "furo"
html_title = f"vkc-gym {release}"
html_static_path: list[str] = []
html_theme_options = {"sidebar_hide_name": False}
