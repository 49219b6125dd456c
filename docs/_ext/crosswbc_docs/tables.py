"""Docutils tables and cross-references for the generated pages."""

from __future__ import annotations

from collections.abc import Sequence

from docutils import nodes
from sphinx import addnodes

Cell = Sequence[nodes.Node] | str


def table(
    headers: Sequence[str], rows: Sequence[Sequence[Cell]], widths: Sequence[int]
) -> nodes.table:
    """A table of ``headers`` and ``rows`` (a cell is text or a list of inline nodes)."""
    tab = nodes.table(classes=["crosswbc-generated"])
    group = nodes.tgroup(cols=len(headers))
    tab += group
    for w in widths:
        group += nodes.colspec(colwidth=w)
    head = nodes.thead()
    head += _row(headers)
    group += head
    body = nodes.tbody()
    for r in rows:
        body += _row(r)
    group += body
    return tab


def _row(cells: Sequence[Cell]) -> nodes.row:
    row = nodes.row()
    for cell in cells:
        entry = nodes.entry()
        if not isinstance(cell, str) and cell and all(isinstance(n, nodes.Body) for n in cell):
            for node in cell:  # paragraphs, lists: block content
                entry += node
        else:
            para = nodes.paragraph()
            if isinstance(cell, str):
                para += nodes.Text(cell)
            else:
                for node in cell:
                    para += node
            entry += para
        row += entry
    return row


def py_ref(target: str, docname: str, text: str | None = None) -> addnodes.pending_xref:
    """A reference to a documented Python object (a warning, so an error, if it is not)."""
    ref = addnodes.pending_xref(
        "",
        refdomain="py",
        reftype="obj",
        reftarget=target,
        refexplicit=text is not None,
        refwarn=True,
        refdoc=docname,
    )
    ref += nodes.literal(text or target, text or target, classes=["xref", "py", "py-obj"])
    return ref


def doc_ref(docname: str, target: str, text: str) -> addnodes.pending_xref:
    """A reference to another page of the site (``target`` without suffix)."""
    ref = addnodes.pending_xref(
        "",
        refdomain="std",
        reftype="doc",
        reftarget=target,
        refexplicit=True,
        refwarn=True,
        refdoc=docname,
    )
    ref += nodes.inline(text, text)
    return ref


def joined(parts: Sequence[nodes.Node], sep: str = ", ") -> list[nodes.Node]:
    """``parts`` with ``sep`` between them."""
    out: list[nodes.Node] = []
    for i, p in enumerate(parts):
        if i:
            out.append(nodes.Text(sep))
        out.append(p)
    return out
