"""Inequality tasks at their priority level: the rows of the stack's bound tasks.

A bound task (:class:`scenarios.goals.Bound`) keeps its coordinates ``x`` inside
``[lower, upper]`` (task units) — an inequality task at any level of the hierarchy (Escande,
Mansard, Wieber, "Hierarchical quadratic programming", IJRR 2014). At the acceleration level
each bounded coordinate gives one row

    ``a_lo ≤ J q̈ + J̇v ≤ a_hi``    (task units/s²)

where ``(a_lo, a_hi)`` is the discrete-time viability bound of the interval (Del Prete, IEEE
RA-L 2018: :func:`hqp.families.joints.joint_acceleration_bounds` applied to ``x``, ``ẋ`` with
``ā = HQPOptions.bound_deceleration`` and no velocity limit): after one control period the
coordinate is inside its interval and can still stop before either end. A coordinate already
*outside* its interval is asked back at the rate of the task's own PD gains instead
(``a ≥ kp (lower − x) − kv ẋ`` below, mirrored above): the one-period bound would ask
``(lower − x − dt ẋ)/(c dt²)`` — 2.5·10³ units/s² for a 1 cm excess at 500 Hz — and a soft
preference that starts outside would then take the torque limits and every level below. As the task's
equality rows would be, the rows are multiplied by ``√weight`` (and by the priority weight in
the weighted mode). They are *soft*: their level minimizes their squared violation together
with the squared residual of its equality rows, and the levels below keep what it achieved
(:mod:`hqp.hierarchy`).

A coordinate whose interval is open on both sides gives no row. Row names are
``task:axis_lower`` / ``task:axis_upper`` (axis ``x``, ``y``, ``z`` or a joint name; ``""``
for an open side), as :attr:`scenarios.Command.active` lists them.

The registry (:mod:`hqp.families.registry`) lowers the bound tasks of each motion level to
one :class:`BoundTask` family each, at that level: the family fills its rows like any other.
"""

from __future__ import annotations

import numpy as np

from scenarios.goals import Bound
from scenarios.tasks import Task

from .base import StepData, TaskFamily
from .joints import joint_acceleration_bounds
from .registry import LoweringContext, lowers


class BoundTask(TaskFamily):
    """The rows of one bound task: one per coordinate with a finite side.

    Args:
        task: The bound task (bound to the robot: its limits are known).
        level: Its task level (index in the stack's motion levels): where its term is.
        index: Its place inside that level.
        level_weight: The factor of the level's weights (the weighted mode's priority
            weight, else 1).
        nv: Number of generalized velocities (the rows act on q̈).
        options: :class:`hqp.HQPOptions` (``dt``, ``bound_deceleration``,
            ``position_factor``).

    Attributes:
        axes: The coordinates that have a row.
        accelerations: This step's acceleration interval of its rows ``(lo, up)`` (task
            units/s², unweighted; after :meth:`fill`).
    """

    group = "bound"

    def __init__(
        self, task: Task, *, level: int, index: int, level_weight: float, nv: int, options
    ) -> None:
        self.task = task.name
        self.level, self.index, self.nv, self.options = level, index, nv, options
        lower, upper = task.limits()
        self.axes = np.flatnonzero(np.isfinite(lower) | np.isfinite(upper))
        names = task.coordinate_names
        self._names = (
            [f"{task.name}:{names[a]}_lower" if np.isfinite(lower[a]) else "" for a in self.axes],
            [f"{task.name}:{names[a]}_upper" if np.isfinite(upper[a]) else "" for a in self.axes],
        )
        self.kp, self.kv = task.gains.kp, task.gains.damping
        self.sqrt_weight = float(np.sqrt(task.weight * level_weight))
        self.accelerations = (np.zeros(self.axes.size), np.zeros(self.axes.size))

    @property
    def rows(self) -> int:
        return self.axes.size

    def names(self) -> tuple[list[str], list[str]]:
        return self._names

    def fill(self, step: StepData, C, lower, upper) -> None:
        o, axes = self.options, self.axes
        term = step.terms[self.level][self.index]
        lo, up, _, _ = joint_acceleration_bounds(
            term.x[axes],
            term.velocity[axes],
            term.lower[axes],
            term.upper[axes],
            np.full(axes.size, np.inf),
            dt=o.dt,
            max_deceleration=o.bound_deceleration,
            position_factor=o.position_factor,
            velocity=False,
        )
        self._return_from_outside(term, lo, up)
        self.accelerations = (lo, up)
        sw = self.sqrt_weight
        drift = term.drift[axes]
        C[:, : self.nv] = sw * term.J[axes]
        lower[:] = sw * (lo - drift)
        upper[:] = sw * (up - drift)

    def reference(self, achieved: np.ndarray) -> np.ndarray:
        """The nearest point of this step's acceleration interval to ``achieved`` (the task's
        coordinates without a row are left as they are)."""
        ref = achieved.copy()
        lower, upper = self.accelerations
        ref[self.axes] = np.clip(achieved[self.axes], lower, upper)
        return ref

    def _return_from_outside(self, term, lo: np.ndarray, up: np.ndarray) -> None:
        """Where a coordinate is outside its interval, its bound becomes the PD return
        ``kp (bound − x) − kv ẋ`` (in place; see the module doc)."""
        x, v = term.x[self.axes], term.velocity[self.axes]
        lower, upper = term.lower[self.axes], term.upper[self.axes]
        below, above = x < lower, x > upper
        if below.any():
            pd = self.kp * (lower - x) - self.kv * v
            lo[below] = np.minimum(lo, pd)[below]
            up[below] = np.maximum(up, lo)[below]
        if above.any():
            pd = self.kp * (upper - x) - self.kv * v
            up[above] = np.maximum(up, pd)[above]
            lo[above] = np.minimum(lo, up)[above]


@lowers(Bound, rank=0)
def bound_families(items, context: LoweringContext) -> list[TaskFamily]:
    """One family per bound task of the context's motion level (``context.level ≥ 1``)."""
    level = context.level - 1
    _, tasks = context.levels[level]
    return [
        BoundTask(
            task,
            level=level,
            index=next(j for j, t in enumerate(tasks) if t is task),
            level_weight=context.level_weight,
            nv=context.nv,
            options=context.options,
        )
        for task in items
    ]
