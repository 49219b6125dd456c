"""Self-collision avoidance in the analytic law (:class:`scenarios.self_collision.SelfCollision`;
dissertation §5.1, eq. 5.34–5.36): each pair closer than the item's safety distance is a 1D
repulsion task of the constraint level, above every task (:func:`analytic.constraints.distance_rows`)."""

from __future__ import annotations

from scenarios.self_collision import SelfCollision

from .constraints import Lowering, distance_level_rows, register

register(SelfCollision, Lowering(distance_level_rows))
