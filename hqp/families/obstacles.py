"""Obstacle distances ``d ≥ safety`` (dissertation §5.1, eq. 5.10–5.13, as inequalities):
one row per watched frame, ``d̈ = J_d q̈ + drift`` bounded below by the discrete-time viability
bound of :func:`hqp.families.joints.joint_acceleration_bounds` applied to the distance (m/s²)."""

from __future__ import annotations

import numpy as np

from .base import INF, Family, StepData
from .joints import FAMILY_NAMES, joint_acceleration_bounds


class ObstacleDistances(Family):
    """The distance rows of the stack's obstacle specifications.

    Args:
        obstacles: The obstacle specifications (``proximities(kin, t)``, ``safety``).
        options: :class:`hqp.HQPOptions` (``dt``, ``obstacle_deceleration``,
            ``position_factor``).
        nv: Number of generalized velocities (the rows act on q̈).
    """

    group = "obstacle"

    def __init__(self, obstacles, options, nv: int) -> None:
        self._obstacles = list(obstacles)
        self._o = options
        self._nv = nv
        self._rows = sum(len(o.frames) for o in self._obstacles)
        self._labels = [f"{o.name}:{frame}" for o in self._obstacles for frame in o.frames]
        self._bound = [0] * self._rows

    @property
    def rows(self) -> int:
        return self._rows

    def fill(self, step: StepData, C, lower, upper) -> None:
        o = self._o
        row = 0
        for task in self._obstacles:
            for p in task.proximities(step.kin, step.t):
                lo, _, fam, _ = joint_acceleration_bounds(
                    np.array([p.distance]),
                    np.array([p.rate]),
                    np.array([task.safety]),
                    np.array([INF]),
                    np.array([INF]),
                    dt=o.dt,
                    max_deceleration=o.obstacle_deceleration,
                    position_factor=o.position_factor,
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
