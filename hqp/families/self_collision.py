"""Self-collision avoidance (:class:`scenarios.self_collision.SelfCollision`; dissertation
§5.1, eq. 5.34–5.36, as inequalities): one distance row per link pair, kept above the item's
safety distance by the viability bound of :class:`hqp.families.obstacles.DistanceRows`."""

from __future__ import annotations

from scenarios.self_collision import SelfCollision

from .base import Family
from .obstacles import DistanceRows
from .registry import LoweringContext, lowers


@lowers(SelfCollision, rank=4)
def self_collision_families(items, context: LoweringContext) -> list[Family]:
    """One row per pair of every self-collision item (ā: the item's ``deceleration``)."""
    o = context.options
    return [
        DistanceRows(
            items,
            labels=[item.labels for item in items],
            decelerations=[item.deceleration for item in items],
            dt=o.dt,
            position_factor=o.position_factor,
            nv=context.nv,
        )
    ]
