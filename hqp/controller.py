"""The hierarchical QP whole-body controller.

Per control step (state → torques):

1. rigid-body quantities at the state (:class:`scenarios.Kinematics`);
2. level 0 — dynamics, contacts and inequalities (:mod:`hqp.constraints`);
3. the stack's priority levels, then the regularization levels (:mod:`hqp.levels`);
4. the lexicographic solve (:mod:`hqp.cascade`), closed form where no inequality binds,
   QP (backend chosen by name, :mod:`hqp.solvers`) where one does;
5. τ from the actuated rows of the dynamics, contact wrenches, per-level reports.

With the default ``regularization="gauss_then_tau"`` and no inequality active, the command
equals Sentis's analytic prioritized controller (dissertation ch. 3) to rounding.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.linalg import _umath_linalg

from scenarios.command import Command, LevelReport
from scenarios.errors import InvalidInput, UnknownFrame
from scenarios.kinematics import Kinematics
from scenarios.robot import Robot
from scenarios.stack import Stack, State
from scenarios.tasks import JointLimitsTask, ObstacleTask

from .cascade import Cascade, CascadeResult
from .constraints import LevelZero, Step
from .errors import LevelInfeasible
from .levels import REGULARIZATIONS, Level, passive_acceleration, regularization_level, task_level
from .relax import ORDER, least_violation
from .solvers import available_solvers, make_backend

_cholesky_lo = _umath_linalg.cholesky_lo


@dataclass
class HQPOptions:
    """Options of :class:`HQPController` (each inequality family can be switched off).

    Attributes:
        mode: ``"strict"`` (lexicographic cascade) or ``"weighted"`` (one QP, levels weighted
            by ``priority_weights``, for comparison with weighting-only controllers).
        priority_weights: ``{priority: weight}`` for the weighted mode; missing priorities get
            ``10^(-2 i)`` for the i-th level (i = 0 highest).
        regularization: The final levels: ``"gauss_then_tau"`` (default; Gauss acceleration
            energy then ‖τ‖² — reproduces the analytic controller), ``"qdd"`` (‖q̈‖² then
            ‖τ‖²), ``"tau_weighted"`` (‖τ/τ_max‖² then ‖q̈‖²) or ``"force"`` (‖f‖² then
            ‖q̈‖²). The non-default ones break the equivalence with the analytic controller:
            they select other accelerations in the tasks' null space than the passive
            dynamics, or other internal forces than the analytic Γ.
        regularization_weight: Weight of the regularization rows in the weighted mode.
        contact_model: ``"wrench"`` (6D wrench per surface contact with friction pyramid on the
            force and CoP rows) or ``"corners"`` (one 3D force per sole corner, each in its
            pyramid; the CoP is inside the sole by construction).
        friction: Friction pyramid rows. ``friction_facets``: its number of facets k ≥ 3
            (inscribed in Coulomb's cone: effective μ cos(π/k)).
        unilateral: ``n·f ≥ f_min`` (``Contact.min_force``; split over corners).
        cop: Centre-of-pressure rows for surface contacts (wrench model).
        cop_scale: The CoP is kept inside the sole rectangle scaled by this about its centre
            (0 < s ≤ 1): a CoP on the very edge lets the foot tip over in simulation.
        torsion: Yaw-moment rows of the contact wrench cone for surface contacts (wrench
            model; the corner model has them by construction).
        torque_limits: ``|τ| ≤`` URDF effort.
        joint_position_limits, joint_velocity_limits, viability: Del Prete 2018 bounds.
        dt: Horizon of the discrete-time bounds (s), normally the control period.
        max_deceleration: ā of the viability bound (rad/s²).
        position_factor: c in ``q⁺ = q + dt v + c dt² q̈`` (1: semi-implicit Euler as in
            MuJoCo; ½: Del Prete's constant-acceleration integration).
        obstacles: Obstacle distance rows (``ObstacleTask`` in the stack).
        obstacle_deceleration: ā for obstacle distances (m/s²).
        fast_path: Solve in closed form first and keep it when every inequality holds.
        rank_tol: Relative singular-value threshold of a projected level.
        qp_regularization: ε of the QP Hessians (see :class:`hqp.cascade.Cascade`).
        feasibility_tol: Relative slack when checking inequalities.
        cond_cutoff: A level whose κ(J*) exceeds this is reported ``feasible=False``.
        fallback_solver: Backend for the levels the chosen one fails on although their
            start point is feasible (degenerate active sets, false infeasibility
            detection); ``None`` to disable. Active-set quadprog is exact there.
        active_set_guess: Before a level's QP, try a few exact active-set iterations from
            the rows its closed-form step violates (accepted only when feasible with
            KKT multipliers of the right sign, i.e. optimal); the QP runs otherwise.
        diagnostics: Fill ``Command.levels`` (per-level reports: achieved values,
            residuals, singular values, active rows) and ``Command.active``. ``False``
            (benchmarks) skips them: τ, q̈, the contact wrenches and ``failure`` are the
            same, ``levels`` is empty and ``active`` is ``()``.
    """

    mode: str = "strict"
    priority_weights: Mapping[int, float] | None = None
    regularization: str = "gauss_then_tau"
    regularization_weight: float = 1e-6
    contact_model: str = "wrench"
    friction: bool = True
    friction_facets: int = 4
    unilateral: bool = True
    cop: bool = True
    cop_scale: float = 0.8
    torsion: bool = True
    torque_limits: bool = True
    joint_position_limits: bool = True
    joint_velocity_limits: bool = True
    viability: bool = True
    dt: float = 0.002
    max_deceleration: float = 20.0
    position_factor: float = 1.0
    obstacles: bool = True
    obstacle_deceleration: float = 5.0
    fast_path: bool = True
    rank_tol: float = 1e-9
    qp_regularization: float = 1e-6
    feasibility_tol: float = 1e-9
    cond_cutoff: float = 1e6
    fallback_solver: str | None = "quadprog"
    active_set_guess: bool = True
    diagnostics: bool = True

    def __post_init__(self) -> None:
        choices = {
            "mode": ("strict", "weighted"),
            "regularization": tuple(REGULARIZATIONS),
            "contact_model": ("wrench", "corners"),
        }
        for key, valid in choices.items():
            if getattr(self, key) not in valid:
                raise InvalidInput(
                    f"HQPOptions.{key} must be one of {valid}, got {getattr(self, key)!r}"
                )
        if not 0 < self.cop_scale <= 1:
            raise InvalidInput(f"cop_scale must be in (0, 1], got {self.cop_scale}")
        if self.friction_facets < 3:
            raise InvalidInput(f"friction_facets must be >= 3, got {self.friction_facets}")
        for key in ("dt", "max_deceleration", "position_factor", "obstacle_deceleration"):
            value = getattr(self, key)
            if not np.isfinite(value) or value <= 0:
                raise InvalidInput(f"HQPOptions.{key} must be a finite number > 0, got {value}")
        for key in ("rank_tol", "qp_regularization", "feasibility_tol", "regularization_weight"):
            value = getattr(self, key)
            if not np.isfinite(value) or value < 0:
                raise InvalidInput(f"HQPOptions.{key} must be finite and >= 0, got {value}")

    def without_inequalities(self) -> HQPOptions:
        """The same options with every inequality family off (pure equality cascade)."""
        return replace(
            self,
            friction=False,
            unilateral=False,
            cop=False,
            torsion=False,
            torque_limits=False,
            joint_position_limits=False,
            joint_velocity_limits=False,
            obstacles=False,
        )


@dataclass
class _Prepared:
    levels: list[Level]
    step: Step


class HQPController:
    """Hierarchical QP whole-body torque controller.

    Args:
        robot: The robot twin.
        solver: QP backend name (:func:`hqp.available_solvers`); ``"proxqp"`` is the direct
            ProxSuite path with warm-started per-level QP objects.
        options: :class:`HQPOptions`.
        on_failure: ``"keep_higher"`` (return the last solved level's command and set
            ``Command.failure``; an infeasible level 0 is relaxed by its least violation,
            :mod:`hqp.relax`) or ``"raise"`` (:class:`hqp.LevelInfeasible`, also for
            level 0).
        solver_settings: Passed to the backend (validated; unknown keys raise InvalidInput).

    Raises:
        SolverNotFound: unknown backend name (the message lists the installed ones).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        solver: str = "proxqp",
        options: HQPOptions | None = None,
        on_failure: str = "keep_higher",
        solver_settings: Mapping[str, Any] | None = None,
    ) -> None:
        if on_failure not in ("keep_higher", "raise"):
            raise InvalidInput(f"on_failure must be 'keep_higher' or 'raise', got {on_failure!r}")
        self.robot = robot
        self.options = options or HQPOptions()
        self.on_failure = on_failure
        self.solver = solver
        self.backend = make_backend(solver, solver_settings)
        self.kin = Kinematics(robot)
        self.level0 = LevelZero(robot, self.options)
        o = self.options
        fallback = None
        if (
            o.fallback_solver
            and o.fallback_solver != solver
            and o.fallback_solver in available_solvers()
        ):
            fallback = make_backend(o.fallback_solver)
        self.cascade = Cascade(
            self.backend,
            fallback=fallback,
            active_set_guess=o.active_set_guess,
            rank_tol=o.rank_tol,
            qp_regularization=o.qp_regularization,
            feasibility_tol=o.feasibility_tol,
        )
        self._tau_max = np.where(
            np.isfinite(robot.effort_limit) & (robot.effort_limit > 0), robot.effort_limit, np.inf
        )
        self.last: CascadeResult | None = None
        self._min_norm: dict = {}

    # -- validation -----------------------------------------------------------------------------
    def _check(self, state: State, stack: Stack) -> None:
        robot = self.robot
        state.check(robot)
        for contact in stack.contacts:
            if contact.frame not in robot._frame_ids:
                raise UnknownFrame(contact.frame, robot.frame_names)
        if stack.robot is not robot and (
            stack.robot.name != robot.name or stack.robot.nv != robot.nv
        ):
            raise InvalidInput(
                f"the stack was built for robot {stack.robot.name!r}, this controller drives "
                f"{robot.name!r}; build the stack with the same robot"
            )
        if not stack.levels:
            raise InvalidInput(
                "the stack has no motion task (only contacts/constraints); add at least one "
                "task, e.g. PostureTask('posture') to hold the current posture"
            )

    # -- one control step -------------------------------------------------------------------------
    def compute(self, state: State, stack: Stack) -> Command:
        """Torques for one control step.

        Args:
            state: Robot state (pinocchio convention).
            stack: Tasks, contacts and constraint tasks.

        Returns:
            The :class:`scenarios.Command` (τ in N·m, q̈, contact wrenches, per-level reports).

        Raises:
            InvalidInput: NaN/inf in the state or in a task's reference; an empty stack.
            UnknownFrame: a contact frame that is not on the robot.
            LevelInfeasible: a level could not be solved and ``on_failure="raise"``.
        """
        t_start = time.perf_counter()
        self._check(state, stack)
        kin = self.kin
        kin.update(state.q, state.v)
        prep = self._prepare(kin, stack, state.t)
        step = prep.step
        use_ineq = step.ineq if step.ineq.size else None
        res = self.cascade.solve(
            step.E, step.e, prep.levels, use_ineq, fast_path=self.options.fast_path
        )
        failure = None
        if res.failed_level is not None:
            lvl = prep.levels[res.failed_level] if res.failed_level >= 0 else None
            priority = lvl.priority if lvl is not None else 0
            tasks = lvl.tasks if lvl is not None else tuple(t.name for t in stack.constraints)
            if self.on_failure == "raise":
                raise LevelInfeasible(priority, tasks, res.failure_status)
            if res.failed_level < 0:
                res, prep.step, failure = self._level0_infeasible(step, prep, res)
            else:
                failure = (
                    f"level {priority} ({', '.join(tasks)}) not solved ({res.failure_status}); "
                    "returning the solution of the levels above"
                )
        self.last = res
        return self._command(kin, stack, prep, res, failure, t_start)

    def _level0_infeasible(self, step: Step, prep: _Prepared, res: CascadeResult):
        """Level 0 has no solution: relax its families in order (:mod:`hqp.relax`) and rerun
        the cascade on the relaxed rows; when no relaxation is found (the slack QPs failed)
        or it does not hold, run it without inequalities (τ clipped)."""
        status = res.failure_status
        relax = None
        # The exact active-set fallback first: the slack QPs are degenerate (many rows at
        # zero slack), where it is more reliable than the iterative backends.
        for backend in (self.cascade.fallback, self.backend):
            if relax is None and backend is not None:
                relax = least_violation(
                    step.E, step.e, step.ineq, backend, rank_tol=self.options.rank_tol
                )
        again = None
        if relax is not None:
            again = self.cascade.solve(step.E, step.e, prep.levels, relax.ineq, fast_path=False)
        if again is not None and again.failed_level != -1:  # the relaxed level 0 held
            failure = (
                f"level 0 infeasible ({status}): least violation in the order "
                f"{' > '.join(ORDER)}; relaxed {relax.summary()}"
            )
            if again.failed_level is not None:  # a task level: keep the levels above it
                level = prep.levels[again.failed_level]
                failure += (
                    f"; then level {level.priority} ({', '.join(level.tasks)}) not solved "
                    f"({again.failure_status}), returning the solution of the levels above"
                )
            again.failed_level, again.failure_status = -1, f"relaxed: {relax.summary()}"
            return again, replace(step, ineq=relax.ineq), failure
        fallback = self.cascade.solve(step.E, step.e, prep.levels, None)
        fallback.path, fallback.failed_level, fallback.failure_status = "fallback", -1, status
        failure = (
            f"level 0 infeasible ({status}): inequalities ignored, torques clipped to their limits"
        )
        return fallback, step, failure

    def _prepare(self, kin: Kinematics, stack: Stack, t: float) -> _Prepared:
        o = self.options
        obstacles = [c for c in stack.constraints if isinstance(c, ObstacleTask)]
        step = self.level0.build(kin, stack.contacts, obstacles, t)
        nx, nv = step.nx, self.robot.nv
        levels: list[Level] = []
        weighted = o.mode == "weighted"
        pw = dict(o.priority_weights or {})
        last_priority = 0
        for i, (priority, tasks) in enumerate(stack.levels):
            last_priority = priority
            terms, weights = [], []
            for task in tasks:
                term = task.evaluate(kin, t)
                if not (
                    np.isfinite(term.a_ref).all()
                    and np.isfinite(term.J).all()
                    and np.isfinite(term.drift).all()
                ):
                    _check_term(task.name, term, t)
                terms.append(term)
                weights.append(task.weight)
            scale = pw.get(priority, 10.0 ** (-2 * i)) if weighted else 1.0
            levels.append(task_level(priority, terms, weights, nx, scale))
        # Regularization levels.
        M = kin.M
        with np.errstate(invalid="ignore"):
            L = _cholesky_lo(M, signature="d->d")  # np.linalg.cholesky's kernel, NaN if not PD
        if not np.isfinite(L[-1, -1]):
            L = np.linalg.cholesky(M)  # raises LinAlgError as before
        kinds = REGULARIZATIONS[o.regularization]
        qdd_p = passive_acceleration(M, kin.h, step.Jc, step.dc) if "gauss" in kinds else None
        reg_scale = o.regularization_weight if weighted else 1.0
        regs = [
            regularization_level(
                kind,
                last_priority + 1 + j,
                nv,
                nx,
                L=L,
                qdd_passive=qdd_p,
                T=step.T,
                t0=step.t0,
                tau_max=self._tau_max,
                scale=reg_scale,
            )
            for j, kind in enumerate(kinds)
        ]
        if weighted:
            merged = Level(
                levels[0].priority if levels else 1,
                tuple(name for lv in levels + regs for name in lv.tasks),
                np.vstack([lv.A for lv in levels + regs]),
                np.concatenate([lv.b for lv in levels + regs]),
                kind="weighted",
            )
            merged.extra["parts"] = levels + regs
            levels = [merged]
        else:
            levels.extend(regs)
        key = (last_priority + 1 + len(kinds), nv, nx, 1e-6 if weighted else 1.0)
        min_norm = self._min_norm.get(key)
        if min_norm is None:  # constant rows: built once, read-only
            min_norm = regularization_level("min_norm", key[0], nv, nx, scale=key[3])
            min_norm.A.setflags(write=False)
            min_norm.b.setflags(write=False)
            self._min_norm[key] = min_norm
        levels.append(min_norm)
        return _Prepared(levels, step)

    # -- outputs --------------------------------------------------------------------------------
    def _command(self, kin, stack, prep, res: CascadeResult, failure, t_start) -> Command:
        step = prep.step
        nv = self.robot.nv
        x = res.x
        qdd = x[:nv].copy()
        tau = step.T @ x + step.t0
        if self.options.torque_limits or (failure is not None and res.path == "fallback"):
            # The QP bounds are relaxed by ~1e-7 relative: clip that residue (and, after a
            # level-0 failure, whatever the equality-only fallback asks beyond the limits).
            tau = np.clip(tau, -self._tau_max, self._tau_max)
        if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(qdd))):
            failure = (failure + "; " if failure else "") + "non-finite solution replaced by zero"
            tau = np.zeros(self.robot.n)
            qdd = np.zeros(nv)
            x = np.zeros_like(x)
        wrenches = {frame: W @ x for frame, W in step.wrench_maps}
        if not self.options.diagnostics:
            return Command(
                tau=tau,
                qdd=qdd,
                contact_wrenches=wrenches,
                levels=[],
                active=(),
                failure=failure,
                solve_time=time.perf_counter() - t_start,
            )
        ineq = step.ineq
        active = ineq.active(x) if ineq.size else ()
        reports: list[LevelReport] = []
        # Level 0: contacts, dynamics, constraint tasks.
        reports.append(
            LevelReport(
                priority=0,
                tasks=tuple(t.name for t in stack.constraints)
                + tuple(f"contact:{c.frame}" for c in stack.contacts),
                a_ref=np.zeros(0),
                achieved=np.zeros(0),
                rank=res.level0_rank,
                cond_J=float("nan"),
                cond_Lambda_inv=float("nan"),
                feasible=res.failed_level != -1,
                active=active,
                status="solved" if res.failed_level != -1 else res.failure_status,
                residuals={"equalities": res.level0_residual},
                note=_level0_note(stack),
            )
        )
        levels = prep.levels
        solved = res.levels + [None] * (len(levels) - len(res.levels))
        if levels[0].kind == "weighted":
            shown = [(lv, solved[0]) for lv in levels[0].extra["parts"]]
        else:
            shown = list(zip(levels, solved, strict=True))
        for level, lr in shown:
            if level.kind == "min_norm":
                continue
            reports.append(self._report(level, lr, x, ineq, failure))
        return Command(
            tau=tau,
            qdd=qdd,
            contact_wrenches=wrenches,
            levels=reports,
            active=active,
            failure=failure,
            solve_time=time.perf_counter() - t_start,
        )

    def _report(self, level: Level, lr, x, ineq, failure) -> LevelReport:
        residuals: dict[str, float] = {}
        if level.terms:
            nv = self.robot.nv
            qdd = x[:nv]
            parts = [t.J @ qdd + t.drift for t in level.terms]
            achieved = np.concatenate(parts) if len(parts) > 1 else parts[0]
            a_ref = (
                np.concatenate([t.a_ref for t in level.terms])
                if len(parts) > 1
                else level.terms[0].a_ref
            )
            for term, ach in zip(level.terms, parts, strict=True):
                residuals[term.name] = float(np.linalg.norm(ach - term.a_ref))
        else:
            achieved_all = level.A @ x
            achieved, a_ref = achieved_all, level.b
            residuals[level.tasks[0]] = float(np.linalg.norm(achieved_all - level.b))
        if lr is None:
            return LevelReport(
                level.priority,
                level.tasks,
                a_ref,
                achieved,
                0,
                float("inf"),
                float("inf"),
                False,
                (),
                "not solved",
                residuals=residuals,
                note=failure or "",
            )
        S = lr.singular_values
        rank = lr.rank
        cond = float(S[0] / S[rank - 1]) if rank > 0 else float("inf")
        dim = level.A.shape[0]
        feasible = rank == dim and cond <= self.options.cond_cutoff
        # Active rows at this level's point (QP levels only: a closed-form level moved
        # strictly inside the feasible set, or the whole cascade took the fast path).
        at = (
            ineq.active(lr.x)
            if (ineq.size and lr.x is not None and lr.method != "closed_form")
            else ()
        )
        note = (
            ""
            if rank == dim
            else f"rank deficient: rank {rank} < {dim} rows in the null space above"
        )
        return LevelReport(
            priority=level.priority,
            tasks=level.tasks,
            a_ref=a_ref,
            achieved=achieved,
            rank=rank,
            cond_J=cond,
            cond_Lambda_inv=cond * cond,
            feasible=feasible,
            active=at,
            status=f"{lr.status} ({lr.method})",
            iterations=lr.iterations,
            solve_time=lr.time,
            residuals=residuals,
            singular_values=S,
            rank_threshold=lr.threshold,
            note=note,
        )


def _check_term(name: str, term, t: float) -> None:
    """InvalidInput naming the first non-finite array of a task term (as before)."""
    for what, arr in (("a_ref", term.a_ref), ("J", term.J), ("drift", term.drift)):
        if not np.all(np.isfinite(arr)):
            raise InvalidInput(
                f"task {name}: {what} holds NaN or inf at t={t} (check the "
                "state, the target and the gains)"
            )


def _level0_note(stack: Stack) -> str:
    notes = []
    for task in stack.constraints:
        if isinstance(task, JointLimitsTask):
            notes.append(
                f"{task.name}: joint limits are enforced as Del Prete bounds on all joints "
                "(HQPOptions.joint_*_limits), not by locking"
            )
    return "; ".join(notes)
