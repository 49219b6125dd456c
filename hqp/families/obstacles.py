"""Distances kept above a safety margin, as inequalities (dissertation §5.1): obstacle
distances (eq. 5.10–5.13, :class:`scenarios.constraints.ObstacleTask`) here, self-collision pairs
(eq. 5.34–5.36) in :mod:`hqp.families.self_collision`. One row per distance,
``d̈ = J_d q̈ + drift`` bounded below by the discrete-time viability bound of
:func:`hqp.families.joints.joint_acceleration_bounds` applied to the distance (m/s²)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from scenarios.constraints import ObstacleTask

from .base import INF, Family, StepData
from .joints import FAMILY_NAMES, joint_acceleration_bounds
from .registry import LoweringContext, lowers


class DistanceRows(Family):
    """The distance rows of constraint items that give ``proximities(kin, t)`` (a list of
    :class:`scenarios.constraints.Proximity`, one per watched distance) and a ``safety`` (m).

    Args:
        items: The constraint items.
        labels: Per item, the labels of its distances (row names ``item:label:bound``).
        decelerations: Per item, ā of its viability bound (m/s²).
        dt, position_factor: The integrator (``d⁺ = d + dt ḋ + c dt² d̈``, s).
        nv: Number of generalized velocities (the rows act on q̈).
    """

    group = "obstacle"

    def __init__(
        self,
        items: Sequence,
        *,
        labels: Sequence[Sequence[str]],
        decelerations: Sequence[float],
        dt: float,
        position_factor: float,
        nv: int,
    ) -> None:
        self._items = list(items)
        self._decelerations = list(decelerations)
        self._dt, self._c = dt, position_factor
        self._nv = nv
        self._labels = [f"{o.name}:{x}" for o, own in zip(items, labels, strict=True) for x in own]
        self._rows = len(self._labels)
        self._bound = [0] * self._rows

    @property
    def rows(self) -> int:
        return self._rows

    def fill(self, step: StepData, C, lower, upper) -> None:
        row = 0
        for item, a_bar in zip(self._items, self._decelerations, strict=True):
            for p in item.proximities(step.kin, step.t):
                lo, _, fam, _ = joint_acceleration_bounds(
                    np.array([p.distance]),
                    np.array([p.rate]),
                    np.array([item.safety]),
                    np.array([INF]),
                    np.array([INF]),
                    dt=self._dt,
                    max_deceleration=a_bar,
                    position_factor=self._c,
                    velocity=False,
                )
                C[row, : self._nv] = p.J[0]
                lower[row] = lo[0] - p.drift
                self._bound[row] = int(fam[0])
                row += 1

    def names(self):
        lower = [
            f"{label}:{FAMILY_NAMES[f]}" for label, f in zip(self._labels, self._bound, strict=True)
        ]
        return lower, [""] * self._rows


def distance_families(items, labels, context: LoweringContext) -> list[Family]:
    """One :class:`DistanceRows` family over ``items`` (each with its ``labels`` and its own
    ``deceleration``), on the context's integrator."""
    o = context.options
    return [
        DistanceRows(
            items,
            labels=labels,
            decelerations=[item.deceleration for item in items],
            dt=o.dt,
            position_factor=o.position_factor,
            nv=context.nv,
        )
    ]


@lowers(ObstacleTask, rank=3)
def obstacle_families(items, context: LoweringContext) -> list[Family]:
    """One row per watched frame of every obstacle item."""
    return distance_families(items, [item.frames for item in items], context)
