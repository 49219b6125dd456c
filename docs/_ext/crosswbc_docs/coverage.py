"""What the site must cover, checked once every page is read: each page is in a toctree, each
module of ``compare`` is in the API reference or declared internal.

A page added without a toctree entry (another branch's ``docs/support.md``) or a module
added to ``compare`` without an API entry is a build warning (an error with ``-W``) that
says where to add it. Sphinx's own "document isn't included in any toctree" is replaced by
:func:`check_toctrees`'s, which names the fix (conf.py suppresses ``toc.not_included``).
"""

from __future__ import annotations

import importlib
import pkgutil
import re
from collections.abc import Iterable, Mapping
from pathlib import Path

from sphinx.util import logging

from .api import API_MODULES

logger = logging.getLogger(__name__)

# Modules of compare that are implementation, not API: the report's rendering helpers, the
# progress line, the interactive viewer, the peers' benchmark scripts and the sweep's
# internals (``compare.sweep`` itself is documented).
INTERNAL = (
    "compare.__main__",
    "compare.progress",
    "compare.render",
    "compare.video",
    "compare.viewer",
    "compare.peers",
    "compare.sweep.",
)


def unreachable(
    root: str, docs: Iterable[str], includes: Mapping[str, list[str]], orphans: set[str]
) -> list[str]:
    """The documents no toctree reaches from ``root``, except those marked ``orphan``."""
    seen, todo = {root}, [root]
    while todo:
        for child in includes.get(todo.pop(), []):
            if child not in seen:
                seen.add(child)
                todo.append(child)
    return sorted(set(docs) - seen - orphans)


def check_toctrees(app, env) -> None:
    """``env-check-consistency``: a warning per page in no toctree, with the fix."""
    orphans = {d for d in env.found_docs if "orphan" in env.metadata.get(d, {})}
    for doc in unreachable(app.config.root_doc, env.found_docs, env.toctree_includes, orphans):
        parent = doc.rsplit("/", 1)[0] + "/index" if "/" in doc else app.config.root_doc
        logger.warning(
            f"this page is in no toctree: add '{doc.rsplit('/', 1)[-1]}' to a toctree of "
            f"docs/{parent}.md (or mark the page orphan)",
            location=doc,
            type="crosswbc",
            subtype="toctree",
        )


def undocumented_modules(package: str = "compare") -> list[str]:
    """Modules of ``package`` neither in the API reference nor declared internal."""
    root = importlib.import_module(package)
    names = [m.name for m in pkgutil.walk_packages(root.__path__, f"{package}.")]
    return sorted(
        n
        for n in names
        if n not in API_MODULES
        and not any(n == i or n.startswith(i if i.endswith(".") else i + ".") for i in INTERNAL)
    )


def api_pages_modules(srcdir: Path) -> set[str]:
    """The modules the pages of ``docs/api/`` document (their ``{crosswbc-api}`` blocks)."""
    found = re.compile(r"^```\{crosswbc-api\}\s+(\S+)", re.MULTILINE)
    return {m for page in (srcdir / "api").glob("*.md") for m in found.findall(page.read_text())}


def check_api_modules(app, env) -> None:
    """``env-check-consistency``: a warning per module of compare the reference misses,
    and per module of API_MODULES no page of docs/api/ shows."""
    for name in sorted(set(API_MODULES) - api_pages_modules(Path(app.srcdir))):
        logger.warning(
            f"module {name} is in API_MODULES but no page of docs/api/ documents it: add a "
            f"crosswbc-api block for it (docs/api/compare.md)",
            type="crosswbc",
            subtype="api",
        )
    for name in undocumented_modules():
        logger.warning(
            f"module {name} is not in the API reference: add it to API_MODULES "
            f"(docs/_ext/crosswbc_docs/api.py) and docs/api/compare.md, or to INTERNAL "
            f"(docs/_ext/crosswbc_docs/coverage.py)",
            type="crosswbc",
            subtype="api",
        )
