"""Docstrings as the code writes them, read as reStructuredText.

The code's docstrings write math in plain text: ``|τ| ≤ τ_max``, ``|f_t|/(μ f_n)``, a name
ending in ``_``. In reStructuredText ``|x|`` is a substitution and ``name_`` a link, so
:func:`escape_math` escapes them outside inline literals and literal blocks before napoleon
reads the docstring. A property's docstring starts a description, never a ``type: text``
pair, whatever colon its first line holds (:func:`no_property_type`).
"""

from __future__ import annotations

import functools
import re

_LITERAL = re.compile(r"(``.+?``|`[^`]+`(?:_)?|:\w+:`[^`]+`)")
_PIPE = re.compile(r"(?<!\\)\|")
_TRAILING_UNDERSCORE = re.compile(r"(?<=\w)_(?=$|[\s,.;:)\]/])")


def _escape(text: str) -> str:
    parts = _LITERAL.split(text)
    for i in range(0, len(parts), 2):  # the parts outside literals and roles
        parts[i] = _TRAILING_UNDERSCORE.sub(r"\\_", _PIPE.sub(r"\\|", parts[i]))
    return "".join(parts)


def escape_math(app, what, name, obj, options, lines: list[str]) -> None:
    """``autodoc-process-docstring``: escape ``|`` and a word's trailing ``_`` outside
    literals; literal blocks (after a line ending in ``::``, indented) are left alone."""
    block_indent = None
    for i, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if block_indent is not None:
            if not line.strip() or indent > block_indent:
                continue
            block_indent = None
        lines[i] = _escape(line)
        if line.rstrip().endswith("::"):
            block_indent = indent


def no_property_type(app, what, name, obj, options, lines: list[str]) -> None:
    """``autodoc-process-docstring``, before napoleon: a property's docstring is all
    description (its type is its return annotation). Napoleon reads a first line
    ``type: text`` as a type; a first line with a colon inside is broken after it (the
    paragraph reads the same), so that napoleon sees none."""
    if what != "property" or not lines:
        return
    first = next((i for i, line in enumerate(lines) if line.strip()), None)
    if first is None:
        return
    line, offset = lines[first], 0
    for k, part in enumerate(_LITERAL.split(line)):
        if k % 2 == 0 and ":" in part.rstrip(":").rstrip():
            cut = offset + part.index(":") + 1
            if line[cut:].strip():
                indent = " " * (len(line) - len(line.lstrip()))
                lines[first : first + 1] = [line[:cut], indent + line[cut:].lstrip()]
            return
        offset += len(part)


_ATTRIBUTE = re.compile(r"^\s+(\w+)(?: \(.*\))?:")
_described: set[int] = set()


def note_described_properties(app, what, name, obj, options, lines: list[str]) -> None:
    """``autodoc-process-docstring`` of a class: remember the properties its
    ``Attributes:`` section describes, which :func:`skip_described` then leaves out of the
    members (documented twice, they would be duplicate targets)."""
    if what not in ("class", "exception"):
        return
    inside = False
    for line in lines:
        if line.strip() == "Attributes:":
            inside = True
            continue
        if inside and line.strip() and not line.startswith(" "):
            inside = False
        match = _ATTRIBUTE.match(line) if inside else None
        if match and isinstance(
            vars(obj).get(match.group(1)), property | functools.cached_property
        ):
            _described.add(id(vars(obj)[match.group(1)]))


def skip_described(app, what, name, obj, skip, options):
    """``autodoc-skip-member``: see :func:`note_described_properties`."""
    return True if id(obj) in _described else None
