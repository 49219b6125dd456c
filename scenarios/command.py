"""What a controller returns for one control step (shared by ``analytic`` and ``hqp``)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from .errors import UnknownNameError


class LevelStatus(StrEnum):
    """What became of a priority level at one step, in both controllers' reports.

    The first three come from the level's structure (:mod:`scenarios.feasibility`), the
    others from the solve, which overrides them:

    - ``SOLVED``: every row of the level is controllable (rank = rows) and the command
      meets its reference there (a regularization level: its optimum on the room left).
    - ``RANK_DEFICIENT``: fewer directions than rows by construction — the supports and the
      levels above leave it ``available < rows`` directions and it has all of them (a
      whole-body posture); met in those directions, least squares in the others.
    - ``INFEASIBLE``: the thesis's infeasible level (3.41–3.42, 5.25–5.26): it lost a
      direction it should have (its own Jacobian is singular, or it conflicts with the
      supports or the levels above), or its κ exceeds the cutoff.
    - ``BLOCKED``: inequalities keep it from its unconstrained optimum and the strict
      hierarchy leaves it the residual (``LevelReport.blocked_by`` names the rows).
    - ``RELAXED``: the same, and the robust hierarchy relaxed it (a bounded residual, so
      that the levels below keep room); for level 0, its inequalities were relaxed.
    - ``FAILED``: its solver failed; the command is that of the levels above (or, for
      level 0, of the equalities alone).
    """

    SOLVED = "solved"
    RANK_DEFICIENT = "rank_deficient"
    INFEASIBLE = "infeasible"
    BLOCKED = "blocked"
    RELAXED = "relaxed"
    FAILED = "failed"


@dataclass
class LevelReport:
    """One priority level at one step.

    Attributes:
        priority: Priority of the level (0 for the constraint level of the analytic
            controller's locks and repulsions, and for hqp's equalities and inequalities;
            then 1, 2...).
        tasks: Names of the tasks in the level (one macro task when several, eq. 3.7).
        a_ref: Stacked reference accelerations of the level's tasks.
        achieved: Predicted task accelerations ``J q̈ + J̇ v`` of the returned command.
        rank: Numerical rank of the level's prioritized Jacobian.
        cond_J: κ(D J*_{k|prec(k)}) over its kept singular values (eq. 3.41) with the rows
            scaled per unit block (D, :func:`scenarios.feasibility.unit_scaling`) — inf when
            the rank is zero, NaN where undefined (no equality rows, regularization levels).
        cond_Lambda_inv: κ(D Λ*⁻¹_{k|prec(k)} D) over its kept eigenvalues (eq. 3.42,
            5.25–5.26), the same scaling.
        feasible: False when the level is infeasible in the thesis's sense
            (:class:`LevelStatus` ``INFEASIBLE``: a lost direction, or κ beyond the cutoff);
            always True for a regularization level.
        active: Active constraints of this level (locked joints, obstacles, bounds).
        status: A :class:`LevelStatus` (a string naming one is converted).
        solver: What solved the level: ``"closed_form"``, ``"active_set_guess"``, a QP
            backend's name (``"proxqp"``, ``"quadprog"``...), ``"hidaqp"``; ``""`` when
            nothing did (a failed level).
        iterations: Solver iterations (0 for closed-form levels).
        solve_time: Seconds spent on this level.
        residuals: ``{task: ‖J q̈ + J̇ v − a_ref‖}``.
        singular_values: The spectrum the controller's rank decision reads (its own metric).
        rank_threshold: The threshold that rank decision compares with.
        blocked_by: The inequality rows that keep the level from its unconstrained optimum
            (a level the robust hierarchy relaxed, or a strict level left with a residual).
        available: Directions the supports and the levels above leave to this level
            (rank Φ* − Σ ranks above); −1 where not computed (level 0, peers).
        regularization: Whether the level is a regularization (hqp's Gauss energy and
            torque levels), not a task: never flagged infeasible.
        note: Human-readable diagnostics.
        exactness: Why the level's point is not a well-determined optimum, in a word code
            can test: hqp's certificate's reason (``hqp.certificate.REASONS``: not optimal,
            infeasible, ill-conditioned, degenerate) or warning (``WARNINGS``: near a rank
            change, weakly active rows); empty when it is one (or nobody
            checked). The levels below such a level may differ between exact solvers.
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
    status: LevelStatus = LevelStatus.SOLVED
    solver: str = "closed_form"
    iterations: int = 0
    solve_time: float = 0.0
    residuals: dict[str, float] = field(default_factory=dict)
    singular_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    rank_threshold: float = 0.0
    blocked_by: tuple[str, ...] = ()
    available: int = -1
    regularization: bool = False
    note: str = ""
    exactness: str = ""

    def __post_init__(self) -> None:
        self.status = LevelStatus(self.status)  # ValueError names an unknown status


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
