"""Inline code in the pages that names a file or a Python name of the project must name one
that exists: ``hqp/robust.py``, ``scenarios/library/*.toml``, ``scenarios.balance_tasks()``,
``hqp.HQPOptions``. A file moved or a function renamed leaves a warning (an error with
``-W``) on the page that still names it. Names without a package (``HQPOptions``), code
blocks, and the API pages' own signatures are not checked.
"""

from __future__ import annotations

import re
from pathlib import Path

from docutils import nodes
from sphinx import addnodes
from sphinx.util import logging

from .resolve import _MISSING, lookup

logger = logging.getLogger(__name__)
PATH = re.compile(
    r"(?:(?:scenarios|analytic|hqp|compare|tests|docs|\.ci)/[\w./*-]*|"
    r"README\.md|pyproject\.toml|constraints\.txt)"
)
NAME = re.compile(r"((?:scenarios|analytic|hqp|compare)(?:\.[A-Za-z_]\w*)+)(\(.*\))?")


def problem(text: str, root: Path) -> str | None:
    """Why ``text`` (the content of inline code) names nothing, or None."""
    if PATH.fullmatch(text):
        path = text.rstrip("/")
        found = list(root.glob(path)) if "*" in path else [root / path]
        if not found or not all(p.exists() for p in found):
            return f"inline code names the file {text}, which does not exist"
        return None
    match = NAME.fullmatch(text)
    if match and lookup(match.group(1)) is _MISSING:
        return f"inline code names {match.group(1)}, which does not exist"
    return None


def check_literals(app, doctree: nodes.document) -> None:
    """``doctree-read``: warn for each inline literal that names something missing."""
    root = Path(app.srcdir).parent
    for node in doctree.findall(nodes.literal):
        if any(isinstance(a, addnodes.desc | addnodes.pending_xref) for a in _ancestors(node)):
            continue
        why = problem(node.astext(), root)
        if why:
            logger.warning(why, location=node)


def _ancestors(node: nodes.Node):
    parent = node.parent
    while parent is not None:
        yield parent
        parent = parent.parent
