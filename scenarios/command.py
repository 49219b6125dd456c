"""What a controller returns for one control step (shared by ``analytic`` and ``hqp``)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from .errors import UnknownNameError


@dataclass
class LevelReport:
    """One priority level at one step.

    Attributes:
        priority: Priority of the level (0 for the constraint level of the analytic
            controller's locks and repulsions, then 1, 2...).
        tasks: Names of the tasks in the level (one macro task when several, eq. 3.7).
        a_ref: Stacked reference accelerations of the level's tasks.
        achieved: Predicted task accelerations ``J q̈ + J̇ v`` of the returned command.
        rank: Numerical rank of the level's prioritized Jacobian.
        cond_J: κ(J*_{k|prec(k)}) over its nonzero singular values (eq. 3.41) — inf when the
            rank is zero.
        cond_Lambda_inv: κ(Λ*⁻¹_{k|prec(k)}) (eq. 3.42, 5.25–5.26).
        feasible: False when the level's condition number exceeds the cutoff or it is rank
            deficient.
        active: Active constraints of this level (locked joints, obstacles, bounds).
        status: ``"solved"``, ``"degraded"`` (least-squares part only) or a solver status.
        iterations: Solver iterations (0 for closed-form levels).
        solve_time: Seconds spent on this level.
        residuals: ``{task: ‖J q̈ + J̇ v − a_ref‖}``.
        blocked_by: The inequality rows that keep the level from its unconstrained optimum
            (a level the robust hierarchy relaxed, or a strict level left with a residual).
        note: Human-readable diagnostics.
    """

    priority: int
    tasks: tuple[str, ...]
    a_ref: np.ndarray
    achieved: np.ndarray
    rank: int
    cond_J: float
    cond_Lambda_inv: float
    feasible: bool
    active: tuple[str, ...] = ()
    status: str = "solved"
    iterations: int = 0
    solve_time: float = 0.0
    residuals: dict[str, float] = field(default_factory=dict)
    singular_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rank_threshold: float = 0.0
    blocked_by: tuple[str, ...] = ()
    note: str = ""


# How a hierarchical controller treats a level the inequalities keep from its optimum:
# "robust" accepts a bounded residual there so the levels below keep room (hqp.robust);
# "strict" keeps every level's optimum exactly, whatever it costs the levels below.
HIERARCHIES = ("robust", "strict")

_INDEX = re.compile(r"(\[\d+\])?$")
_SIDE = re.compile(r"_(min|max|lower|upper)$")


def row_family(row: str) -> str:
    """The family of an inequality row's name (``"left_foot:cop_x_min"`` → ``"cop_x"``,
    ``"l_wrist:tau_max"`` → ``"tau"``, ``"left_foot:friction[3]"`` → ``"friction"``): the
    part after the owner, without its index and side."""
    kind = row.rsplit(":", 1)[-1]
    return _SIDE.sub("", _INDEX.sub("", kind)) or kind


@dataclass
class Command:
    """A control step's result.

    Attributes:
        tau: Actuated joint torques (n, N·m), in ``robot.joint_names`` order.
        qdd: Predicted generalized acceleration (nv, pinocchio convention).
        contact_wrenches: ``{frame: [force; torque]}`` (N, N·m), world-aligned at the contact
            frame origin, applied by the environment on the robot.
        levels: Per-level reports, highest priority first.
        active: All active constraints/bounds by name.
        failure: ``None``, or why the command is degraded (e.g. a QP level failed).
        solve_time: Seconds from state to torque.
    """

    tau: np.ndarray
    qdd: np.ndarray
    contact_wrenches: dict[str, np.ndarray]
    levels: list[LevelReport]
    active: tuple[str, ...] = ()
    failure: str | None = None
    solve_time: float = 0.0

    def level(self, task: str) -> LevelReport:
        """The level holding ``task``; raises :class:`UnknownNameError` naming the tasks that
        have a level in this command."""
        for level in self.levels:
            if task in level.tasks:
                return level
        raise UnknownNameError("task", task, [t for lv in self.levels for t in lv.tasks])
