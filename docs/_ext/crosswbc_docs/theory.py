"""The theory-to-code table: docs/theory.toml's entries checked against the docstrings.

:func:`build_table` reads the docstrings of the code (:mod:`.citations`), the curated list
of implemented equations and references (``docs/theory.toml``), and returns the table's rows
with every problem found: an equation cited that no entry lists, an entry no docstring
cites, a name in an entry's ``code`` that does not exist or does not cite the entry, a year
in a docstring that no reference explains.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .citations import (
    Citation,
    Equation,
    Site,
    citations,
    docstrings,
    equation_range,
    parse,
    years,
)

PACKAGES = ("analytic", "hqp", "scenarios")
# A citation of more equations than this is a span (a module's overview, "eqs 3.5–3.42"): it
# must meet some entry but is listed once, apart, instead of beside every entry it spans.
SPAN = 5


@dataclass
class Row:
    """One entry of the table: what it states, the objects it names (``code``) and the
    other docstrings that cite it."""

    label: str  # "3.30", "3.26–3.28" or a reference's key
    what: str
    code: list[Site]
    also: list[tuple[Site, str]] = field(default_factory=list)  # (site, citation as written)
    equations: tuple[Equation, ...] = ()
    cite: str = ""


@dataclass
class Table:
    """The rows of both tables, the span citations and the problems found."""

    equations: list[Row]
    references: list[Row]
    spans: list[Citation]
    problems: list[str]

    @property
    def mapped(self) -> int:
        """How many distinct equations the entries cover."""
        return len({e for row in self.equations for e in row.equations})


def _normalized(text: str) -> str:
    return re.sub(r"\s+", " ", text)


def build_table(root: Path, toml_path: Path, packages: Sequence[str] = PACKAGES) -> Table:
    """The table from the sources under ``root`` and the curated list ``toml_path``."""
    docs = list(docstrings(root, packages))
    problems: list[str] = []
    try:
        cited = citations(docs)
    except ValueError as err:
        return Table([], [], [], [str(err)])
    curated = tomllib.loads(toml_path.read_text(encoding="utf-8"))
    by_name = {d.site.name: d for d in docs}
    sites = all_sites(root, packages)
    where = toml_path.name

    rows: list[Row] = []
    for i, entry in enumerate(curated.get("equation", [])):
        label = entry["eq"]
        try:
            eqs = equation_range(label)
        except ValueError as err:
            problems.append(f"{where}: equation[{i}]: {err}")
            continue
        absent = [e for e in eqs if not e.exists]
        if absent:
            problems.append(f"{where}: equation {label}: the thesis has no equation {absent[0]}")
        row = Row(label, entry["what"], [], equations=eqs)
        for name in entry.get("code", []):
            site = sites.get(name)
            if site is None:
                problems.append(
                    f"{where}: equation {label} names {name}, which no longer exists"
                    + _now_cited_by(eqs, cited)
                )
                continue
            doc = by_name.get(name)
            own = [c for c in cited if c.site.name == name and set(c.equations) & set(eqs)]
            if doc is None or not own:
                problems.append(
                    f"{where}: equation {label} names {name}, whose docstring does not cite it"
                    + _now_cited_by(eqs, cited)
                )
                continue
            row.code.append(doc.site)
        if not entry.get("code"):
            problems.append(f"{where}: equation {label} names no code")
        rows.append(row)

    spans, seen = [], set()
    for c in cited:
        hits = [r for r in rows if set(r.equations) & set(c.equations)]
        uncovered = [e for e in c.equations if not any(e in r.equations for r in rows)]
        if len(c.equations) > SPAN:
            spans.append(c)
            if not hits:
                problems.append(
                    f"{c.site.path}:{c.site.line}: {c.site.name} cites ({c.text}), which meets"
                    f" no entry of {where}"
                )
            continue
        if uncovered:
            problems.append(
                f"{c.site.path}:{c.site.line}: {c.site.name} cites ({c.text}): equation "
                f"{uncovered[0]} has no entry in {where} (add one: what it is, which code)"
            )
        for r in hits:
            key = (r.label, c.site.name)
            if c.site.name not in {s.name for s in r.code} and key not in seen:
                seen.add(key)
                r.also.append((c.site, c.text))
    for r in rows:
        if (
            not r.code
            and not r.also
            and not any(set(s.equations) & set(r.equations) for s in spans)
        ):
            problems.append(f"{where}: equation {r.label} is cited by no docstring")

    refs = _references(curated.get("reference", []), docs, sites, by_name, problems, where)
    rows.sort(key=lambda r: r.equations[0] if r.equations else Equation(9, 0))
    return Table(rows, refs, spans, problems)


def _references(entries, docs, sites, by_name, problems, where) -> list[Row]:
    rows = []
    patterns = []
    for entry in entries:
        key, match = entry["key"], entry["match"]
        row = Row(key, entry["what"], [], cite=entry["cite"])
        for name in entry.get("code", []):
            site = sites.get(name)
            doc = by_name.get(name)
            if site is None:
                problems.append(f"{where}: reference {key} names {name}, which no longer exists")
            elif doc is None or not any(m in _normalized(doc.text) for m in match):
                problems.append(
                    f"{where}: reference {key} names {name}, whose docstring does not cite it"
                )
            else:
                row.code.append(doc.site)
        for doc in docs:
            if doc.site.name not in {s.name for s in row.code} and any(
                m in _normalized(doc.text) for m in match
            ):
                row.also.append((doc.site, ""))
        if not row.code and not row.also:
            problems.append(f"{where}: reference {key} is cited by no docstring")
        rows.append(row)
        patterns.append((entry.get("year"), match))
    for doc in docs:
        text = _normalized(doc.text)
        for year, before in years(text):
            if not any(y == year and any(m in before for m in match) for y, match in patterns):
                problems.append(
                    f"{doc.site.path}:{doc.site.line}: {doc.site.name} cites a work of {year} "
                    f"that {where} does not list (…{before[-80:]})"
                )
    return rows


def _now_cited_by(eqs: tuple[Equation, ...], cited: list[Citation]) -> str:
    names = sorted(
        {c.site.name for c in cited if set(c.equations) & set(eqs) and len(c.equations) <= SPAN}
    )
    return f"; cited now by {', '.join(names)}" if names else ""


def all_sites(root: Path, packages: Sequence[str]) -> dict[str, Site]:
    """Every module, class, function and method of the sources, documented or not."""
    import ast

    out: dict[str, Site] = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            rel = path.relative_to(root)
            parts = list(rel.with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            module = ".".join(parts)
            out[module] = Site(module, "", rel.as_posix(), 1, "module")
            tree = parse(path)
            stack: list[tuple[ast.AST, str, str]] = [(tree, "", "module")]
            while stack:
                node, prefix, kind = stack.pop()
                for child in getattr(node, "body", []):
                    if isinstance(child, ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
                        q = f"{prefix}.{child.name}" if prefix else child.name
                        sub = (
                            "class"
                            if isinstance(child, ast.ClassDef)
                            else ("method" if kind == "class" else "function")
                        )
                        out[f"{module}.{q}"] = Site(module, q, rel.as_posix(), child.lineno, sub)
                        if sub == "class":
                            stack.append((child, q, "class"))
    return out
