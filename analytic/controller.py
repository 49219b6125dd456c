"""The analytic whole-body controller: support-consistent prioritized control (Sentis 2007).

Γ = Γ_constraints|p(0) + Σ_k Γ_k|prec(k)   (5.6, 5.18–5.21, 3.30)

computed in closed form at each step from the shared ``scenarios`` vocabulary.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence

import numpy as np

from scenarios import compiled
from scenarios.command import Command, LevelReport, LevelStatus
from scenarios.contacts import Contact, contact_wrench
from scenarios.enforcement import Enforcement
from scenarios.errors import InvalidInput, is_number
from scenarios.feasibility import assess
from scenarios.kinematics import Kinematics
from scenarios.logs import Episodes, get_logger, level_conditions
from scenarios.robot import Robot, check_robot
from scenarios.stack import Stack, State, check_step_inputs

from . import kernels
from .constraints import LockBook, constraint_level, enforcement, prepare_constraints
from .hybrid import force_rows, force_task_torques
from .layout import StepLayout, structure_key
from .prioritized import LevelSpec, PrioritizedSolution, StackedLevels, prioritized_torques
from .support import Support, support_jacobian

_FEASIBILITY = ("lambda", "jacobian")
_LOG = get_logger("analytic")


class NullSpaceController:
    """Sentis's support-consistent prioritized whole-body torque controller.

    Args:
        robot: The robot twin (``scenarios.load_robot``).
        cond_cutoff: A full-rank level whose condition number exceeds this is flagged
            infeasible (thesis: 20 on κ(Λ*⁻¹), §5.1, Fig. 5.4), κ with the rows scaled per
            unit block and rank losses classified as :mod:`scenarios.feasibility` defines.
        rank_tol: Relative rank threshold of every pseudo-inverse (eigenvalues of Λ*⁻¹_k at or
            below ``rank_tol·‖J_k A⁻¹ J_kᵀ‖₂`` are dropped; likewise for Λs⁻¹ and Φ*).
        feasibility: Which condition number the cutoff applies to: ``"lambda"`` for
            κ(Λ*⁻¹_{k|prec(k)}) (3.42, 5.25, the thesis's choice) or ``"jacobian"`` for
            κ(J*_{k|prec(k)}) (3.41).
        release_locks: Release a joint lock when the unlocked solution moves the joint back
            out of its zone (hysteresis, §5.1.2); when False, locks last while in the zone.
        keep_null_spaces: Keep N*_{k|prec(k)} per level in :attr:`last_solution` (checks).
        hierarchy: ``"prioritized"`` (3.30, default) or ``"macro"``: all motion levels stacked
            as one non-prioritized macro task (2.71); constraints stay on top.
        diagnostics: Build the per-level reports with every level's spectrum (κ(Λ*⁻¹), κ(J*),
            eigenvalues and exact rank threshold, as the comparison harness needs). When False
            (benchmarks), Γ, q̈, the contact wrenches and ``active`` are the same to round-off
            but ``Command.levels`` is empty (as for ``hqp`` without diagnostics);
            :attr:`last_solution` still has every level's rank, with NaN condition numbers.

    Attributes:
        last_support: :class:`~analytic.support.Support` of the last step.
        last_solution: :class:`~analytic.prioritized.PrioritizedSolution` of the last step
            (its level specs and the support Jacobian are views of the step's fixed layout,
            overwritten by the next :meth:`compute`).
        locks: The joint-lock memory (:class:`~analytic.constraints.LockBook`).

    The stacked arrays of a step (level Jacobians, drifts, references, Js) are allocated once
    per stack structure (:class:`~analytic.layout.StepLayout`) and only refilled; everything
    after the task evaluation runs in compiled kernels (:mod:`analytic.kernels`): the first
    controller of a process compiles them (an empty numba cache) or loads them from the cache,
    so that no control step does (:func:`scenarios.compiled.warm_up`).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        cond_cutoff: float = 20.0,
        rank_tol: float = 1e-10,
        feasibility: str = "lambda",
        release_locks: bool = True,
        keep_null_spaces: bool = False,
        hierarchy: str = "prioritized",
        diagnostics: bool = True,
    ) -> None:
        check_robot(robot, "NullSpaceController")
        if not is_number(cond_cutoff) or not cond_cutoff > 1.0:
            raise InvalidInput(f"cond_cutoff must be a number > 1, got {cond_cutoff!r}")
        if not is_number(rank_tol) or not 0.0 < rank_tol < 1.0:
            raise InvalidInput(f"rank_tol must be a number in (0, 1), got {rank_tol!r}")
        if feasibility not in _FEASIBILITY:
            raise InvalidInput(f"feasibility must be one of {_FEASIBILITY}, got {feasibility!r}")
        if hierarchy not in ("prioritized", "macro"):
            raise InvalidInput(f"hierarchy must be 'prioritized' or 'macro', got {hierarchy!r}")
        self.hierarchy = hierarchy
        self.robot = robot
        self.cond_cutoff = float(cond_cutoff)
        self.rank_tol = float(rank_tol)
        self.feasibility = feasibility
        self.release_locks = release_locks
        self.keep_null_spaces = keep_null_spaces
        self.diagnostics = bool(diagnostics)
        self.kin = Kinematics(robot)
        self.locks = LockBook()
        self.last_support: Support | None = None
        self.last_solution: PrioritizedSolution | None = None
        self._layout: StepLayout | None = None
        self._layout_of: tuple = (None, None)  # (levels, contacts) objects it was keyed for
        self._events = Episodes(_LOG)
        compiled.warm_up(
            "analytic",
            kernels.warm_up,
            about_s=kernels.COMPILE_SECONDS,
            kernel=kernels.support_kernel,
        )

    def reset(self) -> None:
        """Forget what carries over from one step to the next (call when a new run starts):
        the joint-lock hysteresis state, the last step's support and solution, and the step
        layout. A run after ``reset()`` gives the same torques, bit for bit, as a new
        controller's; the stack's tasks keep their own anchored goals (a new run needs a new
        stack, or :meth:`scenarios.Stack.start`)."""
        self.locks.clear()
        self.last_support = None
        self.last_solution = None
        self._layout = None
        self._layout_of = (None, None)
        self._events.reset()

    # -----------------------------------------------------------------------------------------
    def support(self, contacts: Sequence[Contact]) -> Support:
        """Support quantities (ch. 2) at the state last passed to :meth:`compute` /
        ``self.kin.update``."""
        kin = self.kin
        Js, drift = support_jacobian(kin, contacts)
        return Support(
            kin.M,
            kin.h,
            kin.v,
            Js,
            drift,
            self.robot.n,
            self.rank_tol,
            spectrum=self.diagnostics,
        )

    def task_levels(self, stack: Stack, t: float) -> list[LevelSpec]:
        """Evaluate the stack's equality tasks into levels (equal priorities stacked, 3.7;
        bound tasks have no counterpart in this law: :attr:`Stack.equality_levels`);
        an ``EffortTask`` is a criteria-based posture like any other (4.25–4.33, 4.44).
        The levels own new arrays."""
        layout = StepLayout(stack, self.kin.model.nv)
        layout.fill(self.kin, stack, t)
        return list(layout.levels.specs)

    def layout(self, stack: Stack) -> StepLayout:
        """The step's fixed layout for ``stack``'s structure (reused while the structure — the
        levels' task names and dimensions, the contact frames — stays the same)."""
        key = (stack.equality_levels, stack.contacts)
        layout = self._layout
        if layout is not None and key[0] is self._layout_of[0] and key[1] is self._layout_of[1]:
            return layout
        if layout is None or layout.key != structure_key(stack):
            layout = self._layout = StepLayout(stack, self.kin.model.nv)
        self._layout_of = key
        return layout

    def enforcement(self, stack: Stack) -> Enforcement:
        """Which of the stack's constraint items this controller enforces (as the constraint
        level above every task, chapter 5) and why it does not enforce the others."""
        return enforcement(stack.constraints)

    def compute(self, state: State, stack: Stack) -> Command:
        """One control step: torques, predicted accelerations, contact wrenches, diagnostics.

        Args:
            state: Robot state (pinocchio convention) and time.
            stack: Tasks, constraints and contacts, bound to this controller's robot.

        Returns:
            A ``scenarios.Command``; ``levels`` starts with the constraint level (priority 0)
            when a joint lock or obstacle repulsion is active. A stack without motion tasks
            (and no active constraint) gives the passive command Γ = 0 (eq. 3.30 summed over
            no level), with q̈ the constrained acceleration under gravity alone.

        Raises:
            InvalidInput: ``state``/``stack`` are not a State/Stack, or the state is not
                usable (NaN, a non-unit base quaternion).
            ShapeError: The state does not fit the robot.
            StackMismatch: The stack belongs to another robot.
            NumericalFailure: A quantity of the control law is not finite.
        """
        t0 = time.perf_counter()
        check_step_inputs(self.robot, state, stack)
        kin = self.kin
        kin.update(state.q, state.v)
        layout = self.layout(stack)
        layout.fill(kin, stack, state.t)
        sup = self._support(layout)
        levels = layout.macro if self.hierarchy == "macro" else layout.levels

        prepare_constraints(kin, stack.constraints, self.locks)
        if self.release_locks and self.locks.locks:
            self._release_locks(sup, kin, stack, levels, state.t)
        top = constraint_level(kin, stack.constraints, self.locks, state.t)
        if top is not None:
            levels = levels.with_top(top)
        sol = prioritized_torques(
            sup,
            levels,
            rank_tol=self.rank_tol,
            keep_null_spaces=self.keep_null_spaces,
            diagnostics=self.diagnostics,
        )
        tau, qdd = sol.Gamma, sol.qdd  # finite: prioritized_torques checked them
        forces = self._force_levels(stack, state.t)
        kept: list[int] = []
        if forces:
            internal, kept = force_task_torques(
                sup, tau, [f[1:4] for f in forces], cutoff=self.cond_cutoff
            )
            tau = tau + internal
        Fr = sup.contact_force(tau)
        wrenches = _contact_wrenches(stack.contacts, Fr, self.kin)
        reports = self._reports(sup, levels, sol) if self.diagnostics else []
        if self.diagnostics:
            reports += [_force_report(f, Fr, k) for f, k in zip(forces, kept, strict=True)]
        self.last_support, self.last_solution = sup, sol
        if self.diagnostics and _LOG.isEnabledFor(logging.INFO):  # the rank-deficient levels...
            tasks = [task.name for _, level in stack.equality_levels for task in level]
            self._events.update(state.t, level_conditions(reports, tasks))
        active = top.active if top is not None else ()
        return Command(
            tau=tau,
            qdd=qdd,
            contact_wrenches=wrenches,
            levels=reports,
            active=active,
            failure=None,
            solve_time=time.perf_counter() - t0,
        )

    def _force_levels(self, stack: Stack, t: float) -> list[tuple]:
        """Per force level of the stack (:attr:`Stack.force_levels`), ``(priority, R, goal,
        weights, tasks, live)``: its rows on the stacked contact wrenches, goals (N), row
        weights and task names, and which rows have their contacts in force."""
        out = []
        for priority, tasks in stack.force_levels:
            terms = [task.evaluate(self.kin, t) for task in tasks]
            R, goal, live = force_rows(terms, stack.contacts, self.kin)
            weights = np.concatenate(
                [np.full(term.dim, task.weight) for task, term in zip(tasks, terms, strict=True)]
            )
            weights[~live] = 0.0
            out.append((priority, R, goal, weights, terms, live))
        return out

    def _support(self, layout: StepLayout) -> Support:
        """The step's support-consistent quantities (Λs, Ns, Φ*: dissertation ch. 2, eq.
        2.13–2.24; ch. 6 in free flight) from the kinematics' M (A there), h, v and the layout's
        support Jacobian and drift; spectra only with diagnostics."""
        kin = self.kin
        return Support(
            kin.M,
            kin.h,
            kin.v,
            layout.Js,
            layout.Js_drift,
            self.robot.n,
            self.rank_tol,
            spectrum=self.diagnostics,
        )

    def _reports(
        self, sup: Support, levels: StackedLevels, sol: PrioritizedSolution
    ) -> list[LevelReport]:
        """One report per solved level, top first: each level is offered the directions the
        supports (rank Φ*) and the levels above it leave (:meth:`_report`)."""
        reports = []
        off = levels.offsets
        left, above = sup.Phi_inv.rank, 0  # directions left to each level, ranks above
        removed = self.robot.n - left
        for k, ls in enumerate(sol.levels):
            achieved = sol.achieved[off[k] : off[k + 1]]
            reports.append(self._report(ls, achieved, available=left, above=above, removed=removed))
            left, above = left - ls.rank, above + ls.rank
        return reports

    # -----------------------------------------------------------------------------------------
    def _release_locks(self, sup, kin, stack, levels: StackedLevels, t) -> None:
        """Hysteresis release (§5.1.2): solve without the locks; a locked joint whose unlocked
        acceleration points away from its limit (and which is not moving toward it) is freed."""
        top = constraint_level(kin, stack.constraints, self.locks, t, include_locks=False)
        # Only Γ of the trial is used: no spectra needed.
        trial = prioritized_torques(
            sup,
            levels.with_top(top) if top is not None else levels,
            rank_tol=self.rank_tol,
            diagnostics=False,
        )
        qdd = trial.qdd
        nv_base = kin.model.nv - self.robot.n
        free = []
        for key, lock in self.locks.locks.items():
            j = nv_base + lock.joint
            if lock.side * qdd[j] < 0.0 and lock.side * kin.v[j] <= 0.0:
                free.append(key)
        self.locks.release(free)

    def _report(
        self, ls, achieved: np.ndarray, *, available: int, above: int, removed: int
    ) -> LevelReport:
        """The level's report; ``achieved`` is its J q̈ + J̇v, ``available`` the directions
        the supports and the levels above leave it, ``above`` the sum of their ranks,
        ``removed`` the directions the supports take from the actuated space (n − rank Φ*;
        :func:`scenarios.feasibility.assess`)."""
        spec = ls.spec
        err = achieved - spec.a_ref
        residuals = {}
        row = 0
        for label, m in spec.rows:
            e = err[row : row + m]
            residuals[label] = math.sqrt(float(e @ e))
            row += m
        lam = self.feasibility == "lambda"
        verdict = assess(
            rows=spec.dim,
            rank=ls.rank,
            available=available,
            kappa=ls.cond_Lambda_inv if lam else ls.cond_J,
            cutoff=self.cond_cutoff,
            kappa_name="Λ*⁻¹" if lam else "J*",
            supports_remove=removed,
            above=above,
            operational=spec.operational,
        )
        return LevelReport(
            priority=spec.priority,
            tasks=spec.tasks,
            a_ref=spec.a_ref.copy(),
            achieved=achieved,
            rank=ls.rank,
            cond_J=ls.cond_J,
            cond_Lambda_inv=ls.cond_Lambda_inv,
            feasible=verdict.feasible,
            active=spec.active,
            status=verdict.status,
            solver="closed_form",
            residuals=residuals,
            singular_values=ls.Lambda.eigenvalues.copy(),
            rank_threshold=ls.Lambda.threshold,
            available=available,
            note=verdict.note,
        )


def _force_report(level: tuple, Fr: np.ndarray, kept: int) -> LevelReport:
    """The report of a force level: its goals (N) against the wrenches of the command, the
    directions it was given (``kept``: rank); the rows of a task whose contact is not in force
    count as met. Live rows beyond the directions kept make it infeasible (κ beyond the
    cutoff, :func:`analytic.hybrid.force_task_torques`)."""
    priority, R, goal, _, terms, live = level
    achieved = np.where(live, R @ Fr, goal)
    residuals, row = {}, 0
    for term in terms:
        e = achieved[row : row + term.dim] - goal[row : row + term.dim]
        residuals[term.name] = math.sqrt(float(e @ e))
        row += term.dim
    return LevelReport(
        priority=priority,
        tasks=tuple(term.name for term in terms),
        a_ref=goal.copy(),
        achieved=achieved,
        rank=kept,
        cond_J=math.nan,
        cond_Lambda_inv=math.nan,
        feasible=kept >= int(live.sum()),
        status=LevelStatus.SOLVED if kept >= int(live.sum()) else LevelStatus.INFEASIBLE,
        solver="closed_form",
        residuals=residuals,
        note="force tasks through the internal forces (2.86)"
        + (
            ""
            if kept >= int(live.sum())
            else f"; {int(live.sum()) - kept} direction(s) beyond the κ cutoff left out"
        ),
    )


def _contact_wrenches(
    contacts: Sequence[Contact], forces: np.ndarray, kin: Kinematics
) -> dict[str, np.ndarray]:
    """Per contact frame its 6D wrench from the contact forces stacked as the rows of Js
    (:meth:`Support.contact_force`, eq. 2.21), in the contacts' order."""
    wrenches = {}
    row = 0
    for c in contacts:
        wrenches[c.frame] = contact_wrench(c, forces[row : row + c.dim], c.rotation(kin))
        row += c.dim
    return wrenches
