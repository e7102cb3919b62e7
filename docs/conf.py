"""Sphinx configuration of dmgrasp's manual (docs/README.md says how it is built and why).

Everything that can be generated is generated at build time by the local extension
``docs/_ext/dmgrasp_docs.py`` into ``docs/_generated/`` (never committed): the API
reference (one page per module of ``planner``, discovered by walking the package), the
command-line reference (from the CLI's own argparse parser), the figures (the examples
run into ``_generated/examples/``) and the notebooks (copies of ``notebooks/*.ipynb``
executed by nbclient, cached by content).
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))  # the checkout's planner, also without an install

import planner  # noqa: E402

project = "dmgrasp"
author = "dmgrasp developers"
copyright = "2026, dmgrasp developers"
release = planner.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax served from the site itself: math renders offline
    "sphinx.ext.viewcode",
    "myst_nb",  # MyST Markdown (myst-parser) and the notebooks
    "dmgrasp_docs",
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints",
                    "_generated/examples/**"]

# MyST: $…$ math, ::: fences, definition lists; headings get anchors for [](#…) links
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist", "attrs_inline"]
myst_heading_anchors = 3

# notebooks: rendered from the copies the extension executed (outputs included); the build
# itself never runs a kernel (nb_execution_mode "off")
nb_execution_mode = "off"
nb_output_stderr = "remove"
nb_merge_streams = True

# autodoc: the docstrings are free text with Sphinx roles (:class:, :func:, :mod:) and a
# few numpy-style sections ("Parameters", "Attributes"), read by napoleon
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
autoclass_content = "class"
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_ivar = True  # "Attributes" as fields: no second description of a dataclass field
napoleon_use_rtype = False

html_theme = "furo"
html_title = f"dmgrasp {release}"
html_static_path: list[str] = []
# the 3-D view page of example 11, copied there by the build (the folder must exist when
# Sphinx checks this setting, before the extension runs)
(DOCS / "_generated" / "extra").mkdir(parents=True, exist_ok=True)
html_extra_path = ["_generated/extra"]

