"""Mutated scenario files for the fuzz tests: each one a library scenario with one change of
the kinds users make (a key dropped, a value of another type, a huge or non-finite number, an
unknown name, an empty list, a task kind swapped), written back as TOML
(:func:`scenarios.toml_writer.dumps`).

Seeded: the same seed gives the same files, so a failure names a file that can be rebuilt.
"""

from __future__ import annotations

import json
import math
import random
import tomllib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import scenarios.library
from scenarios.task_reader import TASK_KINDS
from scenarios.toml_writer import dumps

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


# -- mutations ---------------------------------------------------------------------------------
def value_paths(node: Any, prefix: tuple = ()) -> Iterator[tuple]:
    """Every path to a value inside ``node`` (tables and arrays both)."""
    items = node.items() if isinstance(node, dict) else enumerate(node)
    for k, v in items:
        yield (*prefix, k)
        if isinstance(v, dict | list):
            yield from value_paths(v, (*prefix, k))


def parent_of(document: Any, path: tuple) -> Any:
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
    paths = list(value_paths(doc))
    if mutation == "swap_kind":
        paths = [p for p in paths if p[-1] == "kind" and p[0] == "tasks"]
    elif mutation == "unknown_name":
        paths = [p for p in paths if isinstance(parent_of(doc, p)[p[-1]], str)]
    elif mutation == "empty_list":
        paths = [p for p in paths if isinstance(parent_of(doc, p)[p[-1]], list)]
    elif mutation == "huge":
        paths = [
            p
            for p in paths
            if isinstance(v := parent_of(doc, p)[p[-1]], int | float) and not isinstance(v, bool)
        ]
    if not paths:
        return None
    path = rng.choice(paths)
    parent, last = parent_of(doc, path), path[-1]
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
