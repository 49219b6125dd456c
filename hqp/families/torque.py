"""Actuator torque limits ``|τ| ≤ τ_max`` (URDF effort, N·m) on ``τ = T x + t0``."""

from __future__ import annotations

import numpy as np

from scenarios.limits import TorqueLimits as TorqueLimitsItem

from .base import Family, StepData
from .registry import LoweringContext, lowers


class TorqueLimits(Family):
    """One two-sided row per actuated joint with a finite positive effort limit."""

    group = "torque"

    def __init__(self, joint_names, effort) -> None:
        effort = np.asarray(effort, float)
        self._rows = np.flatnonzero(np.isfinite(effort) & (effort > 0))
        self._limit = effort[self._rows]
        self._names = [joint_names[j] for j in self._rows]

    @property
    def rows(self) -> int:
        return self._rows.size

    def names(self):
        return [f"{j}:tau_min" for j in self._names], [f"{j}:tau_max" for j in self._names]

    def fill(self, step: StepData, C, lower, upper) -> None:
        r = self._rows
        C[:] = step.T[r]
        t0 = step.t0[r]
        lower[:] = -self._limit - t0
        upper[:] = self._limit - t0


@lowers(TorqueLimitsItem, rank=1)
def torque_families(items, context: LoweringContext) -> list[Family]:
    """The torque rows of the robot's effort limits (one family whatever the item count)."""
    return [TorqueLimits(context.robot.joint_names, context.robot.effort_limit)]
