"""The citations in the code's docstrings: thesis equations and papers.

A *citation* of a thesis equation is a number ``C.N`` (chapter 2–7 or appendix ``A``) that

* follows ``eq.``, ``eqs``, ``equation`` or ``equations`` (``eq. 3.30``, ``eqs 2.21–2.42``), or
* stands as an item of a parenthesized list: right after ``(`` or after ``,``, ``;``, ``/``,
  ``and`` or ``with`` inside the parentheses, and is followed by ``)``, ``,``, ``;``, ``:``,
  ``/``, ``and`` or ``with`` (``(3.30)``, ``(5.6, 5.18–5.21, 3.30)``, ``(3.42, 5.25, the
  thesis's choice)``),

and is not a section, figure or table number (``§5.1``, ``Fig. 5.4``, ``table 3.1``). A range
``C.N–C.M`` (en dash or hyphen; ``C.N–M`` too) cites every equation from ``C.N`` to ``C.M``.
Docstrings of modules, classes, functions and methods count, public or private; comments do
not. A citation of a paper is the paper's registered author names (``Del Prete``,
``Escande``) in a docstring; a year (19xx, 20xx) in a docstring that no registered reference
explains is reported as an unknown citation.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path

# The thesis's equations per chapter (the last number of each; appendix A too).
LAST_EQUATION = {"2": 94, "3": 67, "4": 59, "5": 36, "6": 91, "7": 2, "A": 25}
CHAPTERS = tuple(LAST_EQUATION)

_NUM = r"(?:[2-7]|A)\.\d{1,3}"
_DASH = r"\s*[–—-]\s*"
# An equation or a range: 3.26, 3.26–3.28, 3.26–28.
_ITEM = rf"(?P<first>{_NUM})(?:{_DASH}(?P<last>{_NUM}|\d{{1,3}}))?"
_ITEM_RE = re.compile(rf"(?<![\w.·§])(?:{_ITEM})(?![\w·]|\.\d)")
_AFTER_EQ = re.compile(r"\b(?:eqs?\.?|equations?)\s*\(?\s*$", re.I)
_LIST_SEP = re.compile(r"(?:\(|[,;/]|\band|\bwith)\s*$")
_LIST_END = re.compile(r"^\s*(?:\)|[,;:/]|and\b|with\b|$)")
_NOT_EQUATION = re.compile(
    r"(?:§|figs?\.?|figures?|tables?|ch\.|chapters?|sections?)\s*[\dA§]", re.I
)
_BARE = re.compile(rf"{_NUM}(?:{_DASH}(?:{_NUM}|\d{{1,3}}))?")
_CONTINUES = re.compile(r"\s*(?:[,;/]|and|or)\s*")  # "eq. 3.42/5.25", "eqs 2.1, 2.4"
_YEAR = re.compile(r"\b(?:19[5-9]\d|20[0-4]\d)\b")


@dataclass(frozen=True, order=True)
class Equation:
    """A thesis equation number, ordered as the thesis numbers them (2.1 < 2.10 < 3.1 < A.1)."""

    chapter: int  # 2..7, 8 for the appendix
    number: int

    @classmethod
    def parse(cls, text: str) -> Equation:
        """``"3.30"`` → Equation(3, 30); ``"A.1"`` → Equation(8, 1)."""
        chapter, number = text.strip().split(".")
        return cls(8 if chapter == "A" else int(chapter), int(number))

    def __str__(self) -> str:
        return f"{'A' if self.chapter == 8 else self.chapter}.{self.number}"

    @property
    def exists(self) -> bool:
        """Whether the thesis has this equation."""
        key = "A" if self.chapter == 8 else str(self.chapter)
        return key in LAST_EQUATION and 1 <= self.number <= LAST_EQUATION[key]


def equation_range(text: str) -> tuple[Equation, ...]:
    """The equations of ``"3.30"`` or ``"3.26–3.28"`` (``"3.26–28"``), in order; a range
    across chapters or backwards raises ValueError."""
    parts = [p.strip() for p in re.split(_DASH, text.strip())]
    if len(parts) == 1:
        return (Equation.parse(parts[0]),)
    first = Equation.parse(parts[0])
    last = Equation.parse(parts[1]) if "." in parts[1] else Equation(first.chapter, int(parts[1]))
    if last.chapter != first.chapter or last.number < first.number:
        raise ValueError(f"{text!r} is not a range of equations of one chapter")
    return tuple(Equation(first.chapter, n) for n in range(first.number, last.number + 1))


@dataclass(frozen=True)
class Site:
    """A documented object of the code: ``module`` (dotted), ``qualname`` (``""`` for the
    module itself, ``Class.method`` for a method), the file and the docstring's first line."""

    module: str
    qualname: str
    path: str
    line: int
    kind: str  # "module", "class", "function" or "method"

    @property
    def name(self) -> str:
        """The dotted name, ``analytic.kernels.recursion_kernel``."""
        return f"{self.module}.{self.qualname}" if self.qualname else self.module


@dataclass(frozen=True)
class Citation:
    """A citation of thesis equations in a docstring: the text as written (``3.26–3.28``)."""

    site: Site
    text: str
    equations: tuple[Equation, ...]


@dataclass(frozen=True)
class Docstring:
    """One docstring of the code and where it is."""

    site: Site
    text: str


@cache
def _parse(path: Path, mtime: float) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def parse(path: Path) -> ast.Module:
    """The module's syntax tree, parsed once per version of the file."""
    return _parse(path, path.stat().st_mtime)


def docstrings(root: Path, packages: Sequence[str]) -> Iterator[Docstring]:
    """Every docstring of modules, classes, functions and methods (nested classes too, not
    functions nested in functions) under ``root/package`` for each package."""
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            rel = path.relative_to(root)
            parts = list(rel.with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            module = ".".join(parts)
            tree = parse(path)
            yield from _walk(tree, module, rel.as_posix(), "", "module")


def _walk(node: ast.AST, module: str, path: str, prefix: str, kind: str) -> Iterator[Docstring]:
    doc = ast.get_docstring(node, clean=True)  # type: ignore[arg-type]
    line = node.body[0].lineno if doc and hasattr(node, "body") else getattr(node, "lineno", 1)
    if doc:
        yield Docstring(Site(module, prefix, path, line, kind), doc)
    for child in getattr(node, "body", []):
        if isinstance(child, ast.ClassDef):
            yield from _walk(child, module, path, _join(prefix, child.name), "class")
        elif isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef) and kind in (
            "module",
            "class",
        ):
            sub = "method" if kind == "class" else "function"
            yield from _walk(child, module, path, _join(prefix, child.name), sub)


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def find_equations(text: str) -> Iterator[str]:
    """The citations of thesis equations in ``text`` (see the module docstring), as written."""
    last_end = -1
    for m in _ITEM_RE.finditer(text):
        before, after = text[: m.start()], text[m.end() :]
        if _AFTER_EQ.search(before[-40:]) or (
            last_end >= 0 and _CONTINUES.fullmatch(text[last_end : m.start()])
        ):
            last_end = m.end()
            yield m.group(0)
            continue
        opening = _opening_paren(before)
        if opening < 0 or not _LIST_SEP.search(before[-40:]) or not _LIST_END.match(after):
            continue
        if _continues_non_equations(before[opening + 1 :]):
            continue
        last_end = m.end()
        yield m.group(0)


def _opening_paren(before: str) -> int:
    """The index of the ``(`` still open at the end of ``before`` (−1: none)."""
    depth = 0
    for i in range(len(before) - 1, -1, -1):
        if before[i] == ")":
            depth += 1
        elif before[i] == "(":
            if depth == 0:
                return i
            depth -= 1
    return -1


def _continues_non_equations(inside: str) -> bool:
    """Whether the list items before this one (``inside`` the parentheses) end in a run of
    bare numbers that a figure, section or table reference began (``fig. 5.7, 5.8``)."""
    for item in reversed(re.split(r"[,;/]|\band\b|\bwith\b", inside)[:-1]):
        item = item.strip()
        if _BARE.fullmatch(item):
            continue
        return bool(_NOT_EQUATION.match(item))
    return False


def citations(docs: Iterable[Docstring]) -> list[Citation]:
    """The equation citations of the docstrings. A number that is not one of the thesis's
    equations, or a malformed range, raises ValueError naming the docstring."""
    out = []
    for doc in docs:
        for text in find_equations(doc.text):
            try:
                equations = equation_range(text)
            except ValueError as err:
                raise ValueError(
                    f"{doc.site.path}:{doc.site.line} ({doc.site.name}): {err}"
                ) from None
            missing = [e for e in equations if not e.exists]
            if missing:
                raise ValueError(
                    f"{doc.site.path}:{doc.site.line} ({doc.site.name}) cites ({text}): the "
                    f"thesis has no equation {missing[0]}"
                )
            out.append(Citation(doc.site, text, equations))
    return out


def years(text: str) -> Iterator[tuple[int, str]]:
    """Each year in ``text`` with the 160 characters before it (the citation it ends)."""
    for m in _YEAR.finditer(text):
        yield int(m.group(0)), text[max(0, m.start() - 160) : m.end()]
