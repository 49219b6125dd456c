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
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from scenarios.tasks import Task, TaskTerm

from .families.joints import joint_acceleration_bounds
from .inequalities import Inequalities


@dataclass(frozen=True)
class BoundRows:
    """Where one bound task's rows sit.

    Attributes:
        task: The task's name.
        level: Its task level (index in the stack's levels).
        index: Its place inside that level.
        rows: Its rows among the step's bound rows.
        axes: The coordinates that have a row (at least one finite side).
        weight: The task's weight inside its level.
        lower_names, upper_names: The rows' names.
        kp, kv: The task's gains (s⁻², s⁻¹): the return rate from outside the interval.
    """

    task: str
    level: int
    index: int
    rows: slice
    axes: np.ndarray
    weight: float
    lower_names: tuple[str, ...]
    upper_names: tuple[str, ...]
    kp: float = 0.0
    kv: float = 0.0


class TaskBounds:
    """The bound rows of a stack structure, grouped by objective level.

    Args:
        levels: ``[(priority, tasks)]`` of the stack (every motion task).
        level_of: The objective level (index in the layout's levels) of task level i.
        n_levels: Number of objective levels (task and regularization levels).
        nv, nx: Sizes of q̈ and of the decision variables (the rows act on q̈).
        options: :class:`hqp.HQPOptions` (``dt``, ``bound_deceleration``, ``position_factor``).
    """

    def __init__(
        self,
        levels: Sequence[tuple[int, Sequence[Task]]],
        *,
        level_of: Callable[[int], int],
        n_levels: int,
        nv: int,
        nx: int,
        options,
    ) -> None:
        self.nv = nv
        self.options = options
        entries: list[BoundRows] = []
        per_level = np.zeros(n_levels, dtype=np.int64)
        row = 0
        for i, (_, tasks) in enumerate(levels):
            for j, task in enumerate(tasks):
                if not task.is_bound:
                    continue
                lower, upper = task.limits()
                axes = np.flatnonzero(np.isfinite(lower) | np.isfinite(upper))
                if not axes.size:
                    continue
                names = task.coordinate_names
                entries.append(
                    BoundRows(
                        task.name,
                        i,
                        j,
                        slice(row, row + axes.size),
                        axes,
                        task.weight,
                        tuple(
                            f"{task.name}:{names[a]}_lower" if np.isfinite(lower[a]) else ""
                            for a in axes
                        ),
                        tuple(
                            f"{task.name}:{names[a]}_upper" if np.isfinite(upper[a]) else ""
                            for a in axes
                        ),
                        task.gains.kp,
                        task.gains.damping,
                    )
                )
                per_level[level_of(i)] += axes.size
                row += axes.size
        self.entries = entries
        self.by_task = {e.task: e for e in entries}
        self.offsets = np.concatenate([[0], np.cumsum(per_level)]).astype(np.int64)
        self.C = np.zeros((row, nx))
        self.lower = np.full(row, -np.inf)
        self.upper = np.full(row, np.inf)
        # Per task, this step's acceleration interval of its rows (task units/s², unweighted).
        self.accelerations: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.ineq = Inequalities(
            self.C, self.lower, self.upper, self.names, {"bound": slice(0, row)}
        )

    @property
    def rows(self) -> int:
        return self.C.shape[0]

    def names(self) -> tuple[list[str], list[str]]:
        """``(lower, upper)`` names of every row."""
        lower, upper = [], []
        for e in self.entries:
            lower += e.lower_names
            upper += e.upper_names
        return lower, upper

    def fill(self, terms: Sequence[Sequence[TaskTerm]], scales: Sequence[float]) -> None:
        """This step's rows from the evaluated tasks (``terms[i][j]``: task j of level i);
        ``scales[i]`` multiplies the weights of level i (the weighted mode's priority
        weight, else 1)."""
        o, nv = self.options, self.nv
        for e in self.entries:
            term = terms[e.level][e.index]
            axes = e.axes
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
            _return_from_outside(e, term, lo, up)
            self.accelerations[e.task] = (lo, up)
            sw = float(np.sqrt(e.weight * scales[e.level]))
            drift = term.drift[axes]
            self.C[e.rows, :nv] = sw * term.J[axes]
            self.lower[e.rows] = sw * (lo - drift)
            self.upper[e.rows] = sw * (up - drift)


def _return_from_outside(e: BoundRows, term: TaskTerm, lo: np.ndarray, up: np.ndarray) -> None:
    """Where a coordinate is outside its interval, its bound becomes the PD return
    ``kp (bound − x) − kv ẋ`` (in place; see the module doc)."""
    x, v = term.x[e.axes], term.velocity[e.axes]
    lower, upper = term.lower[e.axes], term.upper[e.axes]
    below, above = x < lower, x > upper
    if below.any():
        pd = e.kp * (lower - x) - e.kv * v
        lo[below] = np.minimum(lo, pd)[below]
        up[below] = np.maximum(up, lo)[below]
    if above.any():
        pd = e.kp * (upper - x) - e.kv * v
        up[above] = np.maximum(up, pd)[above]
        lo[above] = np.minimum(lo, up)[above]
