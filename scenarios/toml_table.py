"""Typed reading of a scenario file's tables, with errors at their dotted keys.

:class:`TableReader` checks a table's keys and the TOML types and finiteness of its values;
:func:`keyed` turns the errors a constructor or a name lookup raises (their
:attr:`~scenarios.errors.CrossWBCError.key` names the argument) into
:class:`~scenarios.errors.ScenarioError` at the file's dotted key.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator, Mapping
from typing import Any

from .errors import (
    CrossWBCError,
    InvalidParameter,
    ScenarioError,
    UnknownNameError,
    closest_names,
    is_number,
)


def table_kind(
    file: str,
    prefix: str,
    raw: Any,
    kinds: Mapping[str, Any],
    *,
    key: str = "kind",
    expected: str = "one of ",
) -> str:
    """The ``key`` (``kind``, or e.g. a transition's ``event``) of the array item ``raw`` at
    ``prefix``: one of ``kinds`` (an unknown one is an error, ``expected`` followed by the
    list, with the closest as a hint)."""
    if not isinstance(raw, Mapping):
        raise ScenarioError(file, prefix, "a table", raw)
    kind = raw.get(key)
    if not isinstance(kind, str) or kind not in kinds:
        close = closest_names(kind, kinds, n=3) if isinstance(kind, str) else []
        raise ScenarioError(
            file,
            f"{prefix}.{key}",
            expected + ", ".join(kinds),
            kind,
            hint=f"did you mean {' or '.join(repr(c) for c in close)}?" if close else "",
        )
    return kind


@contextlib.contextmanager
def keyed(file: str, prefix: str, robot: str = "the robot") -> Iterator[None]:
    """Turn the errors of a constructor or a name lookup into :class:`ScenarioError` at
    ``prefix`` + the argument they name."""
    try:
        yield
    except ScenarioError:
        raise
    except UnknownNameError as err:
        key = join_key(prefix, err.key)
        raise ScenarioError(
            file, key, f"a {err.kind} of {robot}", err.name, hint=err.suggestion
        ) from None
    except InvalidParameter as err:
        raise ScenarioError(file, join_key(prefix, err.key), err.expected, err.got) from None
    except CrossWBCError as err:  # its message says what is wrong: whole, as the hint
        raise ScenarioError(
            file, join_key(prefix, err.key), "a valid value", hint=str(err)
        ) from None


def join_key(prefix: str, key: str | None) -> str:
    if not key or prefix.endswith(f".{key}"):
        return prefix
    return f"{prefix}.{key}" if prefix else key


class TableReader:
    """Typed access to a TOML table that reports errors with file and dotted key."""

    def __init__(self, file: str, table: Any, prefix: str, allowed: set[str]):
        self.file, self.table, self.prefix = file, table, prefix
        if not isinstance(table, Mapping):
            raise ScenarioError(file, prefix or "<root>", "a table", table)
        unknown = sorted(set(table) - allowed)
        if unknown:
            close = closest_names(unknown[0], allowed, n=3)
            raise ScenarioError(
                file,
                self.key(unknown[0]),
                "one of the keys " + ", ".join(sorted(allowed)),
                unknown[0],
                hint=f"did you mean {' or '.join(repr(c) for c in close)}?" if close else "",
            )

    def key(self, k: str) -> str:
        return f"{self.prefix}.{k}" if self.prefix else k

    def fail(self, k: str, expected: str, got: object = None) -> ScenarioError:
        return ScenarioError(self.file, self.key(k), expected, got)

    def keyed(self, prefix: str = "") -> contextlib.AbstractContextManager[None]:
        """Constructor errors reported under this table's key (+ ``prefix``)."""
        return keyed(self.file, join_key(self.prefix, prefix))

    def get(self, k: str, kind: type | tuple[type, ...], expected: str, default: Any = ...):
        if k not in self.table:
            if default is ...:
                raise self.fail(k, expected + " (required)")
            return default
        value = self.table[k]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if isinstance(value, bool) and bool not in kinds:
            raise self.fail(k, expected, value)
        if not isinstance(value, kind):
            raise self.fail(k, expected, value)
        return value

    def number(self, k: str, default: Any = ..., *, expected: str = "a finite number"):
        """A finite number (ranges are the constructors' to check)."""
        if k not in self.table and default is not ...:
            return default
        value = self.get(k, (int, float), expected)
        if not math.isfinite(value):
            raise self.fail(k, expected, value)
        return float(value)

    def integer(self, k: str, default: Any = ..., *, expected: str = "an integer"):
        return self.get(k, int, expected, default)

    def names(
        self, k: str, default: Any = ..., *, what: str = "names", empty: bool = False
    ) -> tuple[str, ...] | None:
        """A list of strings, each listed once (a repeated joint is a repeated task row, a
        repeated contact frame a support counted twice), and not empty unless ``empty`` (a
        phase without contacts is free flight; a task over no joints or frames is nothing)."""
        value = self.get(k, list, f"a list of {what}", default)
        if value is None or value is default:
            return value
        if not all(isinstance(x, str) for x in value):
            raise self.fail(k, f"a list of {what}", value)
        if not value and not empty:
            raise self.fail(k, f"a non-empty list of {what}", value)
        repeated = [x for i, x in enumerate(value) if x in value[:i]]
        if repeated:
            raise ScenarioError(
                self.file,
                self.key(k),
                f"a list of {what}, each listed once",
                value,
                hint=f"{repeated[0]!r} is listed twice",
            )
        return tuple(value)

    def vector(self, k: str, length: int | None = None, default: Any = ...):
        """A list of finite numbers (of ``length`` when given)."""
        if k not in self.table and default is not ...:
            return default
        return read_vector(self.file, self.key(k), self.get(k, list, vector_kind(length)), length)


def vector_kind(length: int | None) -> str:
    return f"a list of {length} finite numbers" if length else "a list of finite numbers"


def read_vector(file: str, key: str, value: Any, length: int | None = None) -> tuple[float, ...]:
    if (
        not isinstance(value, list)
        or (length is not None and len(value) != length)
        or not all(is_number(x) and math.isfinite(x) for x in value)
    ):
        raise ScenarioError(file, key, vector_kind(length), value)
    return tuple(float(x) for x in value)
