"""Mutated scenario files for the fuzz tests: each one a library scenario with one change of
the kinds users make (a key dropped, a value of another type, a huge or non-finite number, an
unknown name, an empty list, a task kind swapped), written back as TOML.

Seeded: the same seed gives the same files, so a failure names a file that can be rebuilt.
"""

from __future__ import annotations

import json
import math
import random
import re
import tomllib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import scenarios.library
from scenarios.scenario import TASK_KINDS

LIBRARY = Path(scenarios.library.__file__).parent
# Values of every TOML type, for "a value of another type".
OTHER_VALUES: tuple[Any, ...] = (
    0,
    -3,
    2.5,
    True,
    "text",
    "",
    [1, 2],
    ["a", "b"],
    [[1.0, 2.0], [3.0]],
    [],
    {"x": 1},
    {},
    [{"kind": "com"}],
)
HUGE: tuple[Any, ...] = (1e300, -1e300, math.inf, -math.inf, math.nan, 2**62, -(2**62), 1e-300)
MUTATIONS = ("drop", "retype", "huge", "unknown_name", "empty_list", "swap_kind")


@dataclass(frozen=True)
class Mutant:
    """One mutated file: where it came from and what was changed."""

    source: str  # the library scenario
    mutation: str  # one of MUTATIONS
    path: tuple[str | int, ...]  # the key changed, as a path into the TOML document
    value: Any  # the new value (None for a dropped key)
    text: str  # the TOML text

    @property
    def where(self) -> str:
        return (
            "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in self.path)[1:] or "<root>"
        )

    def describe(self) -> str:
        shown = "" if self.mutation == "drop" else f" = {self.value!r}"
        return f"{self.source}: {self.mutation} {self.where}{shown}"


# -- a small TOML writer (every table inline: valid TOML 1.0 for any nesting) -------------------
_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _key(k: str) -> str:
    return k if _BARE.fullmatch(k) else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON string escapes are TOML basic-string escapes
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"no TOML form for {type(v).__name__}")


def dumps(document: dict[str, Any]) -> str:
    """TOML text of ``document`` (top-level keys one per line, nested tables inline)."""
    return "".join(f"{_key(k)} = {_value(v)}\n" for k, v in document.items())


# -- mutations ---------------------------------------------------------------------------------
def _paths(node: Any, prefix: tuple = ()) -> Iterator[tuple]:
    """Every path to a value inside ``node`` (tables and arrays both)."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in items:
        yield (*prefix, k)
        if isinstance(v, dict | list):
            yield from _paths(v, (*prefix, k))


def _parent(document: Any, path: tuple) -> Any:
    node = document
    for p in path[:-1]:
        node = node[p]
    return node


def _copy(value: Any) -> Any:
    return json.loads(json.dumps(value, allow_nan=True))


def _misspelt(rng: random.Random, name: str) -> str:
    if len(name) > 2 and rng.random() < 0.6:
        i = rng.randrange(len(name))
        return name[:i] + name[i + 1 :]  # one letter dropped: a near miss
    return rng.choice(("nosuch_name", "left_foot", "Stand", "x_axis", name + "_2"))


def mutate(rng: random.Random, source: str, document: dict[str, Any]) -> Mutant | None:
    """One random mutation of ``document`` (a copy), or None when the drawn kind does not
    apply to this file."""
    doc = _copy(document)
    mutation = rng.choice(MUTATIONS)
    paths = list(_paths(doc))
    if mutation == "swap_kind":
        paths = [p for p in paths if p[-1] == "kind" and p[0] == "tasks"]
    elif mutation == "unknown_name":
        paths = [p for p in paths if isinstance(_parent(doc, p)[p[-1]], str)]
    elif mutation == "empty_list":
        paths = [p for p in paths if isinstance(_parent(doc, p)[p[-1]], list)]
    elif mutation == "huge":
        paths = [
            p
            for p in paths
            if isinstance(v := _parent(doc, p)[p[-1]], int | float) and not isinstance(v, bool)
        ]
    if not paths:
        return None
    path = rng.choice(paths)
    parent, last = _parent(doc, path), path[-1]
    value: Any = None
    if mutation == "drop":
        del parent[last]
    else:
        old = parent[last]
        if mutation == "retype":
            value = rng.choice([v for v in OTHER_VALUES if type(v) is not type(old)])
        elif mutation == "huge":
            value = rng.choice(HUGE)
        elif mutation == "unknown_name":
            value = _misspelt(rng, old)
        elif mutation == "empty_list":
            value = []
        else:
            value = rng.choice([k for k in TASK_KINDS if k != old])
        parent[last] = value
    return Mutant(source, mutation, path, value, dumps(doc))


def mutants(count: int, *, seed: int, sources: Sequence[Path] = ()) -> list[Mutant]:
    """``count`` mutated files, drawn from each of ``sources`` (default: every library
    scenario) in turn."""
    rng = random.Random(seed)
    sources = sorted(sources or LIBRARY.glob("*.toml"))
    documents = {p.stem: tomllib.loads(p.read_text()) for p in sources}
    out: list[Mutant] = []
    while len(out) < count:
        name = sources[len(out) % len(sources)].stem
        mutant = mutate(rng, name, documents[name])
        if mutant is not None:
            out.append(mutant)
    return out
