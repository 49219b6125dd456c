"""Sphinx configuration of crosswbc's documentation site.

Build (warnings are errors; the suite does the same into a temporary folder)::

    .venv/bin/python -m sphinx -W --keep-going -b html docs docs/_build/html

Everything generated from the code — the API reference, the theory-to-code table, the
experiments table — is generated during the build by the local extension
``docs/_ext/crosswbc_docs``, which also fails the build on drift. No network is used.
"""

from __future__ import annotations

import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path[:0] = [str(ROOT), str(DOCS / "_ext")]

project = "crosswbc"
author = "the crosswbc developers"
copyright = "the crosswbc developers"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "crosswbc_docs",
]

source_suffix = {".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_gallery/**/*.md", "README.md"]
templates_path: list[str] = []

# MyST: heading anchors for links such as [x](equivalence.md#where-they-differ).
myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence", "deflist"]

# Every reference must resolve; names outside the project (numpy, MuJoCo, …) are not
# documented here, and no inventory is fetched (no network at build time).
nitpicky = True
nitpick_ignore_regex = [
    (
        r"py:.*",
        r"(np|numpy|npt|numpy\.typing|mujoco|pinocchio|pin|scipy|proxsuite|daqp|placo)(\..*)?",
    ),
    (
        r"py:.*",
        r"(collections\.abc|typing|types|pathlib|argparse|logging|contextlib|dataclasses|enum|os)\..*",
    ),
    (
        r"py:.*",
        r"(NDArray|ArrayLike|Path|Iterable|Iterator|Sequence|Mapping|Callable|Any|ModuleType)",
    ),
]

autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = True
autodoc_mock_imports: list[str] = []
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False

html_theme = "furo"
html_title = "crosswbc"
html_static_path: list[str] = []
html_extra_path: list[str] = []
html_show_sourcelink = False
# The extension says which toctree a page is missing from instead (crosswbc_docs.coverage).
suppress_warnings = ["toc.not_included"]
