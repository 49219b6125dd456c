"""Self-collision avoidance (:class:`scenarios.self_collision.SelfCollision`; dissertation
§5.1, eq. 5.34–5.36, as inequalities): one distance row per link pair, kept above the item's
safety distance by the viability bound of :class:`hqp.families.obstacles.DistanceRows`."""

from __future__ import annotations

from scenarios.self_collision import SelfCollision

from .base import Family
from .obstacles import distance_families
from .registry import LoweringContext, lowers


@lowers(SelfCollision, rank=4)
def self_collision_families(items, context: LoweringContext) -> list[Family]:
    """One row per pair of every self-collision item."""
    return distance_families(items, [item.labels for item in items], context)
