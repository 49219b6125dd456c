"""hqp's registry of constraint types: how the items of a stack become inequality families.

A family module registers the type it lowers with :func:`lowers` (a function of the stack's
items of that type and a :class:`LoweringContext`, returning families), or declines a type
with :func:`declines` and the reason. The type is a constraint item's, lowered at level 0, or
an inequality task's goal (:class:`scenarios.goals.Bound`), lowered at the task's own motion
level. :func:`lower` builds the families of one level from whatever the stack holds there,
and :func:`enforcement` says which constraint items are enforced and why the others are not;
a type neither registered nor declined is reported unenforced, never ignored silently. Adding
a constraint type adds a module that registers it, not a flag or a branch here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from scenarios.enforcement import Enforcement, enforcement_of

if TYPE_CHECKING:
    from scenarios.constraints import ConstraintSpec
    from scenarios.robot import Robot

    from .base import ContactBlock, Family


@dataclass(frozen=True)
class LoweringContext:
    """What a lowering may read: the structure of the step it builds rows for.

    Attributes:
        robot: The robot twin.
        blocks: Where each contact's variables sit in x (:class:`hqp.families.base.ContactBlock`).
        levels: ``[(priority, tasks)]`` of the stack's motion levels.
        constraints: Every constraint item of the stack (a lowering may read another's
            parameters, e.g. the support region those of the contact limits).
        options: :class:`hqp.HQPOptions` (``dt``, ``position_factor``: the integrator).
        level: The level the rows are lowered for: 0 the constraint level (the constraint
            items), i ≥ 1 the stack's i-th motion level (its inequality tasks).
        level_weight: The factor of that motion level's task weights (the weighted mode's
            priority weight, else 1).
    """

    robot: Robot
    blocks: Sequence[ContactBlock]
    levels: Sequence[tuple[int, tuple[Any, ...]]]
    constraints: Sequence[ConstraintSpec]
    options: Any
    level: int = 0
    level_weight: float = 1.0

    @property
    def nv(self) -> int:
        """Number of generalized velocities (rows on q̈ use the first ``nv`` columns)."""
        return self.robot.nv

    def item(self, kind: type) -> ConstraintSpec | None:
        """The stack's first item of type ``kind``, or None."""
        return next((c for c in self.constraints if type(c) is kind), None)

    def items(self) -> list[tuple[type, Any]]:
        """``(type, item)`` of what is lowered at the context's level: the constraint items
        at level 0, else the level's inequality tasks by the type of their goal."""
        if self.level == 0:
            return [(type(c), c) for c in self.constraints]
        _, tasks = self.levels[self.level - 1]
        return [(type(t.bound), t) for t in tasks if t.is_bound]


Lower = Callable[[Sequence[Any], LoweringContext], list["Family"]]


@dataclass(frozen=True)
class Lowering:
    """A registered type: ``rank`` orders the families' rows in their level (lower first),
    ``build`` makes them from the stack's items of the type."""

    rank: int
    build: Lower


LOWERINGS: dict[type, Lowering] = {}
DECLINED: dict[type, str] = {}


def lowers(kind: type, *, rank: int) -> Callable[[Lower], Lower]:
    """Register ``build(items, context)`` as hqp's lowering of the type ``kind`` (a constraint
    item's, or an inequality task's goal: the items are then the tasks)."""

    def register(build: Lower) -> Lower:
        LOWERINGS[kind] = Lowering(rank, build)
        return build

    return register


def declines(kind: type, reason: str) -> None:
    """Record that hqp does not enforce the constraint type ``kind``, and why."""
    DECLINED[kind] = reason


def lower(context: LoweringContext) -> list[Family]:
    """The families of the context's level (:meth:`LoweringContext.items`), by rank; families
    without rows (e.g. the CoP of a stance with no sole) are left out."""
    by_kind: dict[type, list[Any]] = {}
    for kind, item in context.items():
        if kind in LOWERINGS:
            by_kind.setdefault(kind, []).append(item)
    families: list[Family] = []
    for kind in sorted(by_kind, key=lambda k: LOWERINGS[k].rank):
        families.extend(LOWERINGS[kind].build(by_kind[kind], context))
    return [f for f in families if f.rows]


def enforcement(constraints: Sequence[ConstraintSpec]) -> Enforcement:
    """Which of ``constraints`` hqp enforces, and why it does not enforce the others."""
    return enforcement_of(constraints, LOWERINGS, DECLINED, controller="hqp")
