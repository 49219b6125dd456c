"""The hierarchical QP whole-body controller.

Per control step (state → torques):

1. rigid-body quantities at the state (:class:`scenarios.Kinematics`) and the stack's task
   terms;
2. the step's rows written in place into the layout of its structure (:mod:`hqp.layout`):
   level 0 (dynamics, contacts, the inequality families of :mod:`hqp.families`), the stack's
   priority levels (a bound task's rows are soft inequalities at its level, :mod:`hqp.families.bounds`),
   the regularization levels (:mod:`hqp.levels`);
3. the equality hierarchy in closed form (:mod:`hqp.hierarchy`, compiled kernels): when its
   solution satisfies every inequality, bound rows included, it is the answer (the *fast
   path*; a bound task is then inactive and the command is the hierarchy without it);
4. otherwise the hierarchy with its inequalities — in one call (``solver="hidaqp"``,
   :mod:`hqp.hidaqp`) or level by level (:mod:`hqp.cascade`, any per-level QP backend) —
   strict, or robust (:mod:`hqp.robust`: a level the inequalities block gives way by a
   bounded tolerance instead of taking every degree of freedom from the levels below);
5. τ from the actuated rows of the dynamics, contact wrenches, per-level reports.

With the default ``regularization="gauss_then_tau"`` and no inequality active, the command
equals Sentis's analytic prioritized controller (dissertation ch. 3) to rounding, in both
hierarchy modes.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from scenarios import compiled
from scenarios.command import HIERARCHIES, Command
from scenarios.enforcement import Enforcement
from scenarios.errors import InvalidInput, is_number
from scenarios.kinematics import Kinematics
from scenarios.logs import Episodes, get_logger, level_conditions
from scenarios.robot import Robot, check_robot
from scenarios.stack import Stack, State, check_step_inputs

from . import kernels, reduced_rows, step_rows
from .active_set import warm_up as active_set_warm_up
from .cascade import Cascade
from .certificate import Certificate, certify
from .certificate import warm_up as certificate_warm_up
from .errors import LevelInfeasible
from .families import enforcement
from .families.joints import warm_up as joint_bounds_warm_up
from .families.support import warm_up as support_warm_up
from .hidaqp import HierarchicalDaqp
from .hierarchy import Reduced, closed_form, closed_violation, reduce
from .inequalities import Inequalities
from .layout import Step, StepLayout
from .levels import REGULARIZATIONS
from .relax import ORDER, least_violation
from .reports import ReportInputs, level_reports
from .results import LevelResult, SolverResult
from .robust import Blocked, solve_expected_blocked, solve_robust
from .solvers import HIERARCHICAL, make_backend
from .strict import StrictSolver

_LOG = get_logger("hqp")


@dataclass
class HQPOptions:
    """Options of :class:`HQPController`: how the hierarchy is solved. Which inequalities it
    holds is the stack's: its constraint items (:mod:`scenarios.limits`), lowered by
    :mod:`hqp.families`.

    Attributes:
        hierarchy: ``"robust"`` (default: the optimum of the highest level the inequalities
            block is relaxed by a tolerance, so that the levels below keep room,
            :mod:`hqp.robust`; identical to strict when no level is blocked) or ``"strict"``
            (the lexicographic optimum, level after level).
        robust_relaxation: How far a blocked level may give way (:mod:`hqp.robust`): its
            task error may grow by this fraction of its strict error, ``‖e‖ ≤ (1 +
            robust_relaxation)‖e_s‖`` (dimensionless, > 0; Waltz's tolerances, IEEE T-AC
            1967). docs/equivalence.md gives the closed-loop effect of the default.
        robust_tol: A level is blocked when its reduced residual exceeds
            ``robust_tol·(1 + ‖b_k‖)`` (relative; above the one-call solver's own bias, so
            that blocking is read before the point is polished).
        mode: ``"strict"`` (a hierarchy) or ``"weighted"`` (one level, levels weighted by
            ``priority_weights``, for comparison with weighting-only controllers).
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
        dt: Horizon of the discrete-time bounds (s), normally the control period.
        position_factor: c in ``q⁺ = q + dt v + c dt² q̈`` (1: semi-implicit Euler as in
            MuJoCo; ½: Del Prete's constant-acceleration integration).
        bound_deceleration: ā of the viability bound of a bound task's interval
            (:mod:`hqp.families.bounds`; task units/s²: m/s² for ``com`` and ``position``, rad/s² for
            ``posture``). 5.0 lets a hand at 0.5 m/s stop 2.5 cm above a table plane.
        fast_path: Keep the closed-form solution when every inequality holds (it is then
            the optimum); ``False`` runs the solver on every step.
        rank_tol: Relative singular-value threshold of a projected level.
        qp_regularization: ε of the cascade's QP Hessians (see :class:`hqp.cascade.Cascade`).
        feasibility_tol: Relative slack when checking inequalities.
        cond_cutoff: A task level with every row whose κ(Λ*⁻¹) exceeds this is reported
            ``feasible=False`` (dissertation §5.1: 20; κ and the classification as the
            analytic controller's, :mod:`scenarios.feasibility`).
        exact_fallback: With ``solver="hidaqp"``: when the one-call solve, polished on its
            active set, is not certified the lexicographic optimum (:mod:`hqp.certificate`:
            a level's KKT conditions fail, or a hard row is violated), solve the step again
            with the cascade, its exact active sets started from that point (default).
            ``False`` keeps the polished point; the level reports then say which level is
            not certified and why.
        fallback_solver: Per-level backend for the cascade's levels the chosen one fails on
            although their start point is feasible (degenerate active sets); ``None`` to
            disable. Active-set quadprog is exact there.
        active_set_guess: Where the cascade's exact active-set method fails on a level, try a
            few active-set iterations from the rows its closed-form step violates and the rows
            active at the previous step before its QP (accepted only when feasible with KKT
            multipliers of the right sign).
        diagnostics: Fill ``Command.levels`` (per-level reports: achieved values,
            residuals, singular values, active rows) and ``Command.active``. ``False``
            (benchmarks) skips them: τ, q̈, the contact wrenches and ``failure`` are the
            same, ``levels`` is empty and ``active`` is ``()``.
    """

    hierarchy: str = "robust"
    robust_relaxation: float = 0.3
    robust_tol: float = 1e-3
    mode: str = "strict"
    priority_weights: Mapping[int, float] | None = None
    regularization: str = "gauss_then_tau"
    regularization_weight: float = 1e-6
    contact_model: str = "wrench"
    dt: float = 0.002
    position_factor: float = 1.0
    bound_deceleration: float = 5.0
    fast_path: bool = True
    rank_tol: float = 1e-9
    qp_regularization: float = 1e-6
    feasibility_tol: float = 1e-9
    cond_cutoff: float = 20.0
    exact_fallback: bool = True
    fallback_solver: str | None = "quadprog"
    active_set_guess: bool = True
    diagnostics: bool = True

    def __post_init__(self) -> None:
        choices = {
            "hierarchy": HIERARCHIES,
            "mode": ("strict", "weighted"),
            "regularization": tuple(REGULARIZATIONS),
            "contact_model": ("wrench", "corners"),
        }
        for key, valid in choices.items():
            if getattr(self, key) not in valid:
                raise InvalidInput(
                    f"HQPOptions.{key} must be one of {valid}, got {getattr(self, key)!r}"
                )
        for f in fields(self):
            value = getattr(self, f.name)
            if f.type == "bool" and not isinstance(value, bool | np.bool_):
                raise InvalidInput(f"HQPOptions.{f.name} must be True or False, got {value!r}")
            if f.type in ("float", "int") and not is_number(value):
                raise InvalidInput(f"HQPOptions.{f.name} must be a number, got {value!r}")
        weights = self.priority_weights
        if weights is not None and (
            not isinstance(weights, Mapping)
            or not all(is_number(w) and np.isfinite(w) and w > 0 for w in weights.values())
        ):
            raise InvalidInput(
                f"HQPOptions.priority_weights must be {{priority: weight > 0}} or None, got "
                f"{weights!r}"
            )
        if self.fallback_solver is not None and not isinstance(self.fallback_solver, str):
            raise InvalidInput(
                f"HQPOptions.fallback_solver must be a solver name or None, got "
                f"{self.fallback_solver!r}"
            )
        for key in (
            "dt",
            "position_factor",
            "bound_deceleration",
            "robust_relaxation",
            "robust_tol",
        ):
            value = getattr(self, key)
            if not np.isfinite(value) or value <= 0:
                raise InvalidInput(f"HQPOptions.{key} must be a finite number > 0, got {value}")
        for key in ("rank_tol", "qp_regularization", "feasibility_tol", "regularization_weight"):
            value = getattr(self, key)
            if not np.isfinite(value) or value < 0:
                raise InvalidInput(f"HQPOptions.{key} must be finite and >= 0, got {value}")
        if not self.cond_cutoff > 1:
            raise InvalidInput(f"HQPOptions.cond_cutoff must be > 1, got {self.cond_cutoff}")


@dataclass
class StepResult:
    """How the last step was solved (``HQPController.last``).

    Attributes:
        path: ``"fast"`` (closed form), the hierarchical solver's name, ``"cascade"``, or
            ``"fallback"`` (level 0 had no solution even relaxed: inequalities ignored).
        x: The solution ``[q̈; y]``.
        levels: The cascade's per-level results (empty for the fast path and one-call
            solvers).
        failed_level: Index of the level not solved (-1: level 0), None when all were.
        failure_status: Why.
        blocked: The levels the robust hierarchy found blocked, and the one it relaxed.
        iterations: Solver iterations.
        note: The failure message of a level-0 failure.
        ineq: The level-0 inequalities the solution satisfies (relaxed ones after a
            level-0 failure; None: the step's own).
        certificate: Whether the solution is the lexicographic optimum, level by level
            (:mod:`hqp.certificate`; None on the fast path, exact by construction, and after
            a level-0 failure).
        fallback: Why the one-call solver's answer was replaced by the cascade's (empty
            when it was not).
        reduced: The reduced hierarchy the solution solves (the relaxed one where the
            robust hierarchy relaxed a level; None on the fast path).
    """

    path: str
    x: np.ndarray
    levels: tuple[LevelResult, ...] = ()
    failed_level: int | None = None
    failure_status: str = ""
    blocked: Blocked = field(default_factory=Blocked)
    iterations: int = 0
    note: str = ""
    ineq: Inequalities | None = None
    certificate: Certificate | None = None
    fallback: str = ""
    reduced: Reduced | None = None


class HQPController:
    """Hierarchical QP whole-body torque controller.

    Args:
        robot: The robot twin.
        solver: ``"hidaqp"`` (default: the whole hierarchy in one DAQP call, the cascade
            with ProxSuite as its fallback) or a per-level QP backend for the cascade
            (:func:`hqp.available_solvers`; ``"proxqp"`` is the direct ProxSuite path with
            warm-started per-level QP objects).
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
        solver: str = "hidaqp",
        options: HQPOptions | None = None,
        on_failure: str = "keep_higher",
        solver_settings: Mapping[str, Any] | None = None,
    ) -> None:
        if on_failure not in ("keep_higher", "raise"):
            raise InvalidInput(f"on_failure must be 'keep_higher' or 'raise', got {on_failure!r}")
        if options is not None and not isinstance(options, HQPOptions):
            raise InvalidInput(f"options must be an HQPOptions, got {type(options).__name__}")
        self.robot = check_robot(robot, "HQPController")
        self.options = o = options or HQPOptions()
        self.on_failure = on_failure
        self.solver = solver
        self.hierarchical: HierarchicalDaqp | None = None
        if solver in HIERARCHICAL:
            self.hierarchical = HIERARCHICAL[solver](solver_settings)
            # The cascade it falls back to: an exact active-set QP for the first binding
            # level (the levels below are the exact active-set method's whatever the backend).
            self.backend = make_backend("quadprog")
        else:
            self.backend = make_backend(solver, solver_settings)
        self.kin = Kinematics(robot)
        fallback = None
        if o.fallback_solver and o.fallback_solver != solver:
            fallback = make_backend(o.fallback_solver)  # an unknown name: SolverNotFound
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
        self._tau_min = -self._tau_max
        self.last: StepResult | None = None
        self._layouts: dict = {}
        self._bound: tuple[Stack, StepLayout] | None = None
        self._events = Episodes(_LOG)
        # This step's INFO events found while solving (None: INFO is not logged).
        self._notes: dict[str, tuple[int, str]] | None = None
        _warm_up()

    def reset(self) -> None:
        """Forget what carries over from one step to the next (call when a new run starts):
        the last step (:attr:`last`, which picks the next step's path), the cascade's
        per-level warm starts and active sets, the backends' warm-started QP objects and
        DAQP models, and the step layouts. A run after ``reset()`` gives the same torques,
        bit for bit, as a new controller's. The stack's tasks keep their own anchored goals:
        a new run needs a new stack (or :meth:`scenarios.Stack.start`)."""
        self.last = None
        self._layouts.clear()
        self._bound = None
        self.cascade.reset()
        for backend in (self.backend, self.cascade.fallback, self.hierarchical):
            if backend is not None:
                backend.reset()
        self._events.reset()

    # -- validation -----------------------------------------------------------------------------
    def _check(self, state: State, stack: Stack) -> None:
        check_step_inputs(self.robot, state, stack)  # types, StackMismatch, the state

    def enforcement(self, stack: Stack) -> Enforcement:
        """Which of the stack's constraint items this controller enforces (lowered to level
        0's inequalities by :mod:`hqp.families`) and why it does not enforce the others."""
        return enforcement(stack.constraints)

    # -- one control step -------------------------------------------------------------------------
    def compute(self, state: State, stack: Stack) -> Command:
        """Torques for one control step.

        Args:
            state: Robot state (pinocchio convention).
            stack: Tasks, contacts and constraint specifications.

        Returns:
            The :class:`scenarios.Command` (τ in N·m, q̈, contact wrenches, per-level reports).

        Raises:
            InvalidInput: NaN/inf in the state or in a task's reference.
            StackMismatch: the stack was built for another robot.
            LevelInfeasible: a level could not be solved and ``on_failure="raise"``.
        """
        t_start = time.perf_counter()
        self._check(state, stack)
        self._notes = {} if _LOG.isEnabledFor(logging.INFO) else None
        kin = self.kin
        kin.update(state.q, state.v)
        layout = self._layout(stack)
        terms = self._terms(stack, state.t)
        step = layout.fill(kin, terms, state.t)
        if not layout.objectives_finite():  # which task: InvalidInput names it
            for (_, tasks), level in zip(stack.levels, terms, strict=True):
                for task, term in zip(tasks, level, strict=True):
                    _check_term(task.name, term, state.t)
        o = self.options
        red = closed = result = None
        if self._expects_blocked():
            result = self._solve_expected_blocked(step)
        if result is None:
            # The reduced rows only serve the solvers: computed with the closed form when the
            # last step needed them (the path changes rarely), else only if this one does.
            qp_last = self.last is not None and self.last.path != "fast"
            closed = closed_form(step, rank_tol=o.rank_tol, reduced=qp_last)
            if o.fast_path and closed_violation(step, closed.x) <= o.feasibility_tol:
                result = StepResult("fast", closed.x)
            else:
                red = reduce(step, rank_tol=o.rank_tol, closed=closed)
                result = self._solve(red, step)
        failure = self._failure(result, step, stack)
        self.last = result
        command = self._command(layout, step, red, closed, result, failure, stack, t_start)
        # Nothing to gather unless INFO is logged, or a failure (WARNING) or an open event
        # (that may end now) is there to log.
        if (
            self._notes is not None or command.failure is not None or self._events.open
        ) and _LOG.isEnabledFor(logging.WARNING):
            self._log_step(state.t, step, result, command, stack)
        return command

    def _log_step(
        self, t: float, step: Step, result: StepResult, cmd: Command, stack: Stack
    ) -> None:
        """The step's events for the ``crosswbc.hqp`` logger (:class:`scenarios.logs.Episodes`:
        logged when they begin and end): a failure (WARNING), and with INFO the robust
        relaxations, fallbacks and rank-deficient or ill-conditioned levels."""
        now = self._notes if self._notes is not None else {}
        if cmd.failure is not None:
            k = result.failed_level
            if k is None:
                what = "non-finite solution"
            elif k < 0:
                what = "level 0 infeasible"
            else:
                what = f"{_level_name(step, k)} not solved"
            now[what] = (logging.WARNING, cmd.failure)
        if self._notes is None:
            self._events.update(t, now)
            return
        for k, width in result.blocked.relaxed.items():
            name = _level_name(step, k)
            rows = [
                r for lv in cmd.levels if lv.tasks == step.levels[k].tasks for r in lv.blocked_by
            ]
            by = f" by {', '.join(rows[:4])}{' ...' if len(rows) > 4 else ''}" if rows else ""
            now[f"{name} relaxed"] = (
                logging.INFO,
                f"{name} blocked{by}: relaxed by ±{width:.3g} per row (robust hierarchy)",
            )
        for k, level in enumerate(result.levels[: len(step.levels)]):
            if "fallback" in level.method or str(level.status).startswith("degraded"):
                name = _level_name(step, k)
                now[f"{name}: {level.method}"] = (
                    logging.INFO,
                    f"{name}: {level.method} ({level.status})",
                )
        tasks = [task.name for _, level in stack.levels for task in level]
        now.update(level_conditions(cmd.levels, tasks))
        self._events.update(t, now)

    def _terms(self, stack: Stack, t: float):
        """The stack's task terms per level; a bound task's are checked here, the others
        once for all in their objective rows (:meth:`StepLayout.objectives_finite`)."""
        terms = []
        for _, tasks in stack.levels:
            level = []
            for task in tasks:
                term = task.evaluate(self.kin, t)
                if term.is_bound:
                    _check_term(task.name, term, t)
                level.append(term)
            terms.append(tuple(level))
        return terms

    def _layout(self, stack: Stack) -> StepLayout:
        """The layout of the stack's structure (built once per structure)."""
        if self._bound is not None and self._bound[0] is stack:
            return self._bound[1]
        key = (
            stack.contacts,
            tuple(
                (p, tuple((t.name, t.kind, t.dim, t.weight, t.bound) for t in tasks))
                for p, tasks in stack.levels
            ),
            tuple(id(c) for c in stack.constraints),
        )
        layout = self._layouts.get(key)
        if layout is None:
            layout = StepLayout(
                self.robot, stack.contacts, stack.levels, stack.constraints, self.options
            )
            if len(self._layouts) > 32:  # phases cycle through a few structures
                self._layouts.clear()
            self._layouts[key] = layout
        self._bound = (stack, layout)
        return layout

    # -- the hierarchy with its inequalities ----------------------------------------------------
    def _robust(self) -> bool:
        """Whether the robust hierarchy applies (:mod:`hqp.robust`; strict mode only)."""
        return self.options.hierarchy == "robust" and self.options.mode == "strict"

    def _strict(self, step: Step) -> StrictSolver:
        """The strict solves of this step's hierarchies (:class:`hqp.strict.StrictSolver`)."""
        o = self.options
        return StrictSolver(
            self.hierarchical,
            self.cascade,
            [s.kind for s in step.levels],
            o.rank_tol,
            o.feasibility_tol,
            o.exact_fallback,
            self._notes,
        )

    def _expects_blocked(self) -> bool:
        """Whether this step is expected to be blocked: the last one was relaxed (robust
        hierarchy, one-call solver)."""
        last = self.last
        return (
            last is not None
            and bool(last.blocked.relaxed)
            and self.hierarchical is not None
            and self._robust()
        )

    def _solve_expected_blocked(self, step: Step) -> StepResult | None:
        """The relaxed solve of a step expected to be blocked, without the closed form of
        the levels below the screen (:func:`hqp.robust.solve_expected_blocked`), or None
        when it is not relaxed after all (then solved as any other step)."""
        strict = self._strict(step)
        o = self.options
        answer = solve_expected_blocked(
            step,
            strict,
            relaxation=o.robust_relaxation,
            tol=o.robust_tol,
            rank_tol=o.rank_tol,
        )
        if answer is None:
            return None
        return self._solved(answer.result, answer.reduced, answer.blocked)

    def _solve(self, red: Reduced, step: Step) -> StepResult:
        strict = self._strict(step)
        blocked = Blocked()
        if self._robust():
            o = self.options
            answer = solve_robust(
                red,
                step,
                strict,
                relaxation=o.robust_relaxation,
                tol=o.robust_tol,
                rank_tol=o.rank_tol,
            )
            res, red, blocked = answer.result, answer.reduced, answer.blocked
        else:
            res = strict.finish(strict.solve(red), red)
        if not res.ok and res.failed_level == -1:
            return self._level0_infeasible(red, step, strict.kinds, res)
        return self._solved(res, red, blocked)

    def _solved(self, res: SolverResult, red: Reduced, blocked: Blocked) -> StepResult:
        """The :class:`StepResult` of a solve of ``red`` (the cascade's path when it has
        per-level results); when a task level failed, the point of the levels above."""
        path = "cascade" if res.levels or self.hierarchical is None else self.hierarchical.name
        failed, status = (None, "") if res.ok else (res.failed_level, res.failure_status)
        x = red.x(res.delta)
        certificate = res.certificate
        if res.ok and certificate is None:  # the cascade's: each level exact, or why not
            certificate = certify(red, res.delta, feasibility_tol=self.options.feasibility_tol)
        if blocked.screen is not None and not blocked.screen.ok:
            # Which level is blocked, and the box, were read from a point not certified:
            # that is what is not exact about this step.
            certificate = blocked.screen
        return StepResult(
            path,
            x,
            res.levels,
            failed,
            status,
            blocked,
            res.iterations,
            certificate=certificate,
            fallback=res.fallback,
            reduced=red,
        )

    def _level0_infeasible(self, red: Reduced, step: Step, kinds, res) -> StepResult:
        """Level 0 has no solution: relax its families in order (:mod:`hqp.relax`) and solve
        again on the relaxed rows; when no relaxation is found (the slack QPs failed) or it
        does not hold, solve without inequalities (τ clipped)."""
        status = res.failure_status
        relax = None
        # The exact active-set fallback first: the slack QPs are degenerate (many rows at
        # zero slack), where it is more reliable than the iterative backends.
        for backend in (self.cascade.fallback, self.backend):
            if relax is None and backend is not None:
                relax = least_violation(
                    step.E, step.e, step.ineq, backend, rank_tol=self.options.rank_tol
                )
        if relax is not None:
            relaxed = red.with_inequalities(relax.ineq)
            again = self.cascade.solve(relaxed, kinds)
            if again.failed_level != -1:  # the relaxed level 0 held
                note = (
                    f"level 0 infeasible ({status}): least violation in the order "
                    f"{' > '.join(ORDER)}; relaxed {relax.summary()}"
                )
                if again.failed_level is not None:
                    level = step.levels[again.failed_level]
                    note += (
                        f"; then level {level.priority} ({', '.join(level.tasks)}) not solved "
                        f"({again.failure_status}), returning the solution of the levels above"
                    )
                return StepResult(
                    "relaxed",
                    relaxed.x(again.delta),
                    again.levels,
                    -1,
                    f"relaxed: {relax.summary()}",
                    iterations=again.iterations,
                    note=note,
                    ineq=relax.ineq,
                )
        note = (
            f"level 0 infeasible ({status}): inequalities ignored, torques clipped to their limits"
        )
        return StepResult("fallback", red.x_closed, (), -1, status, note=note)

    def _failure(self, result: StepResult, step: Step, stack: Stack) -> str | None:
        """``Command.failure`` of the step (raises with ``on_failure="raise"``)."""
        if result.failed_level is None:
            return None
        k = result.failed_level
        shape = step.levels[k] if k >= 0 else None
        priority = shape.priority if shape is not None else 0
        tasks = shape.tasks if shape is not None else tuple(t.name for t in stack.constraints)
        if self.on_failure == "raise":
            raise LevelInfeasible(priority, tasks, result.failure_status)
        if k >= 0:
            return (
                f"level {priority} ({', '.join(tasks)}) not solved ({result.failure_status}); "
                "returning the solution of the levels above"
            )
        return result.note

    # -- outputs --------------------------------------------------------------------------------
    def _command(self, layout, step, red, closed, result, failure, stack, t_start) -> Command:
        nv = self.robot.nv
        x = result.x
        qdd = x[:nv].copy()
        tau = step.T @ x + step.t0
        if layout.torque_limited or result.path == "fallback":
            # The bounds hold to the solvers' tolerances: clip that residue (and, after a
            # level-0 failure, whatever the equality-only fallback asks beyond the limits).
            np.minimum(np.maximum(tau, self._tau_min, out=tau), self._tau_max, out=tau)
        if not (math.isfinite(tau.sum() + qdd.sum()) or _finite(tau, qdd)):  # sum: one test
            failure = (failure + "; " if failure else "") + "non-finite solution replaced by zero"
            tau = np.zeros(self.robot.n)
            qdd = np.zeros(nv)
            x = np.zeros_like(x)
        wrenches = step.wrenches(x)
        solve_time = time.perf_counter() - t_start  # state to torque: the reports come after
        if not self.options.diagnostics:
            return Command(tau, qdd, wrenches, [], (), failure, solve_time)
        solved, cert = result.reduced, result.certificate
        if solved is not None and cert is not None and cert is not result.blocked.screen:
            # Whether each level's optimum is well-determined, for the reports (after the
            # solve time: a few SVDs per level).
            delta = solved.B0.T @ (x - solved.x_closed)
            tol = self.options.feasibility_tol
            result.certificate = certify(solved, delta, feasibility_tol=tol, conditioning=True)
        if red is None:  # the fast path: the reports read the reduced hierarchy
            red = reduce(step, rank_tol=self.options.rank_tol, closed=closed)
        o = self.options
        inputs = ReportInputs(
            self.kin.M, nv, o.rank_tol, o.robust_tol, o.cond_cutoff, self.cascade.backend.name
        )
        reports, active = level_reports(inputs, step, red, result, x, failure, stack)
        return Command(tau, qdd, wrenches, reports, active, failure, solve_time)


def _warm_up() -> None:
    """The compiled kernels, compiled or loaded once per process before the first control
    step (:func:`scenarios.compiled.warm_up`)."""
    compiled.warm_up(
        "hqp", _call_kernels, about_s=kernels.COMPILE_SECONDS, kernel=kernels.closed_form
    )


def _call_kernels() -> None:
    kernels.warm_up()
    step_rows.warm_up()
    reduced_rows.warm_up()
    joint_bounds_warm_up()
    certificate_warm_up()
    active_set_warm_up()
    support_warm_up()


def _level_name(step: Step, k: int) -> str:
    """``"level 2 (hand)"``: a level of the step by its priority and tasks."""
    shape = step.levels[k]
    return f"level {shape.priority} ({', '.join(shape.tasks)})"


def _finite(*arrays: np.ndarray) -> bool:
    """Whether every entry is finite (a sum overflowing to inf is no proof of the contrary)."""
    return all(np.isfinite(a).all() for a in arrays)


def _check_term(name: str, term, t: float) -> None:
    """InvalidInput naming the first non-finite array of a task term."""
    for what, arr in (("a_ref", term.a_ref), ("J", term.J), ("drift", term.drift)):
        if not np.all(np.isfinite(arr)):
            raise InvalidInput(
                f"task {name}: {what} holds NaN or inf at t={t} (check the "
                "state, the target and the gains)"
            )
