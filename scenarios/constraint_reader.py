"""The ``[[constraints]]`` of a scenario file, and the table an item is written back as.

One table per constraint kind (:data:`KINDS`) says which constructor it builds and which keys
it takes; each key is read, and written, as the constructor's argument of the same name. A
file's items are the default ones (:func:`scenarios.limits.default_constraints`) with an item
of a default kind in place of that default, ``enabled = false`` to leave a default kind out,
and the items of other kinds after them::

    [[constraints]]
    kind = "self_collision"
    name = "hands"
    pairs = [{ a = "left_rubber_hand", b = "right_rubber_hand", radius_a = 0.06, radius_b = 0.06 }]

    [[constraints]]
    kind = "support_region"
    enabled = false

The dissertation's constraint tasks (``joint_limits``, ``obstacle``) take the keys they take
in ``[[tasks]]``; in ``[[constraints]]`` they hold in every phase.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

from .constraints import ConstraintSpec
from .errors import ScenarioError
from .limits import ContactLimits, JointBounds, SupportRegion, TorqueLimits, default_constraints
from .policies import Gains
from .self_collision import CollisionPair, SelfCollision
from .task_reader import KINDS as TASK_TABLES
from .task_reader import TaskKind, parse_item
from .toml_table import TableReader, keyed, table_kind
from .toml_writer import task_table

Read = Callable[[TableReader, str], Any]
Table = dict[str, Any]


class Key(NamedTuple):
    """A key of a kind: how it is read (``read(reader, key)``) and written (``write(value)``,
    the item's attribute of the same name)."""

    key: str
    read: Read
    write: Callable[[Any], Any] = lambda value: value


def _flag(default: bool) -> Read:
    return lambda r, key: r.get(key, bool, "true or false", default)


def _number(default: float) -> Read:
    return lambda r, key: r.number(key, default)


def _integer(default: int) -> Read:
    return lambda r, key: r.integer(key, default)


def _pairs(r: TableReader, key: str) -> tuple[CollisionPair, ...]:
    raw = r.get(key, list, "a list of tables { a, b, radius_a, radius_b }")
    pairs = []
    for j, item in enumerate(raw):
        pr = TableReader(r.file, item, f"{r.key(key)}[{j}]", {"a", "b", "radius_a", "radius_b"})
        with pr.keyed():
            pairs.append(
                CollisionPair(
                    pr.get("a", str, "a frame name"),
                    pr.get("b", str, "a frame name"),
                    radius_a=pr.number("radius_a", 0.05),
                    radius_b=pr.number("radius_b", 0.05),
                )
            )
    return tuple(pairs)


def _pair_tables(pairs: tuple[CollisionPair, ...]) -> list[Table]:
    return [
        {"a": p.frame_a, "b": p.frame_b, "radius_a": p.radius_a, "radius_b": p.radius_b}
        for p in pairs
    ]


@dataclass(frozen=True)
class ConstraintKind:
    """How a ``[[constraints]]`` item of one kind becomes its object: the constructor, its
    keys, and whether it takes the gains of a constraint policy (``kp``, ``kv``, ``vmax``,
    ``amax``; default ``kp`` 400 s⁻²)."""

    cls: type[ConstraintSpec]
    own: tuple[Key, ...] = ()
    gains: bool = False

    @property
    def keys(self) -> set[str]:
        """Every key an item of this kind may have."""
        gains = {"kp", "kv", "vmax", "amax"} if self.gains else set()
        return {"name", "kind", "enabled"} | gains | {k.key for k in self.own}


# Every kind a file's [[constraints]] may take, in the order error messages list them.
KINDS: dict[str, ConstraintKind] = {
    "contact_limits": ConstraintKind(
        ContactLimits,
        (
            Key("friction", _flag(True)),
            Key("unilateral", _flag(True)),
            Key("cop", _flag(True)),
            Key("torsion", _flag(True)),
            Key("facets", _integer(4)),
            Key("cop_scale", _number(0.8)),
        ),
    ),
    "torque_limits": ConstraintKind(TorqueLimits),
    "joint_bounds": ConstraintKind(
        JointBounds,
        (
            Key("position", _flag(True)),
            Key("velocity", _flag(True)),
            Key("viability", _flag(True)),
            Key("max_deceleration", _number(20.0)),
        ),
    ),
    "support_region": ConstraintKind(SupportRegion, (Key("scale", _number(0.95)),)),
    "self_collision": ConstraintKind(
        SelfCollision,
        (
            Key("pairs", _pairs, _pair_tables),
            Key("safety", _number(0.05)),
            Key("deceleration", _number(5.0)),
        ),
        gains=True,
    ),
}
# The dissertation's constraint tasks, read (and written) as in [[tasks]] (task_reader).
TASK_FORMS: dict[str, TaskKind] = {
    kind: spec for kind, spec in TASK_TABLES.items() if spec.role == "constraint"
}
ALL_KINDS: dict[str, object] = {**KINDS, **TASK_FORMS}
_KIND_OF = {spec.cls: kind for kind, spec in ALL_KINDS.items()}


def _gains(r: TableReader) -> Gains:
    with r.keyed():
        return Gains(
            kp=r.number("kp", 400.0),
            kv=r.number("kv", None),
            vmax=r.number("vmax", None),
            amax=r.number("amax", None),
        )


def _parse_item(file: str, raw: Any, i: int) -> tuple[str, bool, Callable[[], ConstraintSpec]]:
    """``(kind, enabled, builder)`` of the file's ``constraints[i]``, validated now."""
    prefix = f"constraints[{i}]"
    kind = table_kind(file, prefix, raw, ALL_KINDS)
    enabled = raw.get("enabled", True)
    if not isinstance(enabled, bool):
        raise ScenarioError(file, f"{prefix}.enabled", "true or false", enabled)
    if kind in TASK_FORMS:
        table = {"name": kind} | {k: v for k, v in raw.items() if k != "enabled"}
        return kind, enabled, parse_item(file, table, prefix, TASK_FORMS[kind])
    spec = KINDS[kind]
    r = TableReader(file, raw, prefix, spec.keys)
    args: dict[str, Any] = {"name": r.get("name", str, "a constraint name", kind)}
    if spec.gains:
        args["gains"] = _gains(r)
    for key in spec.own:
        args[key.key] = key.read(r, key.key)

    def build() -> ConstraintSpec:
        with keyed(file, prefix):
            return spec.cls(**args)

    build()  # validate now, not at run time
    return kind, enabled, build


def parse_constraints(file: str, raw: list) -> Callable[[], tuple[ConstraintSpec, ...]]:
    """A builder of the file's constraint items (fresh objects per run): the defaults with
    the file's items of their kinds in their place (or left out: ``enabled = false``), then
    the file's items of other kinds, in file order."""
    parsed = [_parse_item(file, item, i) for i, item in enumerate(raw)]
    kinds = [kind for kind, _, _ in parsed]
    for i, kind in enumerate(kinds):
        if kind in kinds[:i] and kind in KINDS and kind != "self_collision":
            raise ScenarioError(file, f"constraints[{i}].kind", "a kind not given twice", kind)
    defaults = [_KIND_OF[type(item)] for item in default_constraints()]
    given = {kind: (enabled, build) for kind, enabled, build in parsed}

    def build() -> tuple[ConstraintSpec, ...]:
        items = [
            given[kind][1]() if kind in given else item
            for kind, item in zip(defaults, default_constraints(), strict=True)
            if given.get(kind, (True,))[0]
        ]
        items += [b() for kind, enabled, b in parsed if kind not in defaults and enabled]
        names = [c.name for c in items]
        for i, name in enumerate(names):
            if name in names[:i]:
                raise ScenarioError(file, "constraints", "names not used twice", name)
        return tuple(items)

    build()
    return build


def constraint_table(item: ConstraintSpec) -> Table:
    """An item as its ``[[constraints]]`` table (every key written)."""
    kind = _KIND_OF.get(type(item))
    if kind is None:
        raise ScenarioError(
            "<stack>", "constraints", "an item of a kind files know: " + ", ".join(ALL_KINDS), item
        )
    if kind in TASK_FORMS:
        return task_table(item)
    spec = KINDS[kind]
    table: Table = {"kind": kind, "name": item.name}
    table.update({k.key: k.write(getattr(item, k.key)) for k in spec.own})
    if spec.gains:
        g = item.gains
        table.update(
            {
                k: v
                for k, v in (("kp", g.kp), ("kv", g.kv), ("vmax", g.vmax), ("amax", g.amax))
                if v is not None
            }
        )
    return table


def constraint_tables(items: tuple[ConstraintSpec, ...]) -> list[Table]:
    """The ``[[constraints]]`` that :func:`parse_constraints` reads back as ``items``: the
    items that differ from their kind's default, ``enabled = false`` for a default kind left
    out, and the others."""
    out: list[Table] = []
    present = {_KIND_OF.get(type(c)) for c in items}
    for default in default_constraints():
        kind = _KIND_OF[type(default)]
        if kind not in present:
            out.append({"kind": kind, "enabled": False})
    for item in items:
        table = constraint_table(item)
        kind = table["kind"]
        defaults = [d for d in default_constraints() if _KIND_OF[type(d)] == kind]
        if not defaults or table != constraint_table(defaults[0]):
            out.append(table)
    return out
