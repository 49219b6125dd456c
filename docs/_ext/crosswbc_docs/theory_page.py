"""The ``{crosswbc-theory}`` directive: the theory-to-code tables of docs/theory.md."""

from __future__ import annotations

from pathlib import Path

from docutils import nodes
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

from .api import documented_names
from .citations import Site
from .tables import joined, py_ref, table
from .theory import build_table

logger = logging.getLogger(__name__)


class TheoryDirective(SphinxDirective):
    """The equations and the references, each with the code that implements it; every
    problem :func:`.theory.build_table` finds is a build warning."""

    def run(self) -> list[nodes.Node]:
        root = Path(self.env.srcdir).parent
        toml = Path(self.env.srcdir) / "theory.toml"
        self.env.note_dependency(str(toml))
        result = build_table(root, toml)
        for problem in result.problems:
            logger.warning(f"theory-to-code: {problem}", location=self.get_location())
        api = documented_names()
        doc = self.env.docname

        def site(s: Site) -> nodes.Node:
            target = api.get(s.name)
            if target:
                return py_ref(target, doc)
            lit = nodes.literal(s.name, s.name)
            where = nodes.inline("", f" ({s.path}:{s.line})", classes=["crosswbc-where"])
            span = nodes.inline()
            span += [lit, where]
            return span

        def also(row) -> list[nodes.Node]:
            parts = []
            for s, text in row.also:
                node = nodes.inline()
                node += site(s)
                if text and text != row.label:
                    node += nodes.Text(f" [{text}]")
                parts.append(node)
            return joined(parts, "; ")

        out: list[nodes.Node] = []
        summary = nodes.paragraph(
            text=f"{len(result.equations)} entries covering {result.mapped} equations of the "
            f"dissertation, {len(result.references)} works beyond it."
        )
        out.append(summary)
        out.append(
            table(
                ["eq.", "what", "implemented by", "also cited in"],
                [
                    [r.label, r.what, joined([site(s) for s in r.code]), also(r)]
                    for r in result.equations
                ],
                [8, 40, 26, 26],
            )
        )
        rubric = nodes.rubric(text="Beyond the dissertation")
        out.append(rubric)
        out.append(
            table(
                ["work", "what", "implemented by", "also cited in"],
                [
                    [
                        [nodes.strong(text=r.label), nodes.Text(f" — {r.cite}")],
                        r.what,
                        joined([site(s) for s in r.code]),
                        also(r),
                    ]
                    for r in result.references
                ],
                [30, 26, 22, 22],
            )
        )
        out.append(nodes.rubric(text="Spans"))
        out.append(
            nodes.paragraph(
                text="Docstrings that cite a run of more than five equations at once (a "
                "module's overview): they must meet an entry above, and are listed here "
                "instead of beside each entry they span."
            )
        )
        out.append(
            table(
                ["equations", "cited in"],
                [[c.text, [site(c.site)]] for c in result.spans],
                [20, 80],
            )
        )
        return out
