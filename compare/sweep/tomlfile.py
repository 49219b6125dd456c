"""A scenario table (as :func:`tomllib.loads` returns it) written back as TOML text.

A sweep generates one scenario per run; its text is stored in the run's row and written next
to the run's own compare report, so that ``crosswbc compare FILE.toml`` repeats the run.
Tables nest as inline tables and arrays of tables as arrays of inline tables, one per line:
``tomllib.loads(dumps(table)) == table`` for every table of strings, numbers (``inf`` and
``nan`` included), booleans, lists and tables.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from typing import Any

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else json.dumps(key, ensure_ascii=False)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # TOML basic strings escape like JSON
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    raise TypeError(f"no TOML value for {type(value).__name__}: {value!r}")


def dumps(table: Mapping[str, Any]) -> str:
    """The TOML text of ``table``: top-level keys one per line, lists of tables one item a
    line."""
    lines = []
    for key, value in table.items():
        if isinstance(value, list) and value and all(isinstance(v, Mapping) for v in value):
            items = ",\n".join(f"  {_value(v)}" for v in value)
            lines.append(f"{_key(key)} = [\n{items},\n]")
        else:
            lines.append(f"{_key(key)} = {_value(value)}")
    return "\n".join(lines) + "\n"
