"""The robust hierarchy: a level the inequalities block gives way by a bounded amount.

In the strict lexicographic hierarchy a level that the inequalities keep from its optimum (a
COG acceleration the CoP or friction limits cannot deliver) holds the levels below it to its
single optimal task value: whatever that value costs them — an upper body bent to buy the last
fraction of a COG acceleration — they pay.

The robust hierarchy relaxes the optimum of the *highest blocked* level ``k`` by a tolerance,
the hierarchical optimization method with tolerances of Waltz ("An engineering approach:
hierarchical optimization criteria", IEEE T-AC 12(2), 1967; the lexicographic method with
relaxation in Miettinen, *Nonlinear Multiobjective Optimization*, Kluwer 1999, §4.3): at the
strict solution ``x_s`` the level's task error is ``e_s = A_k x_s − b_k`` (its task units,
e.g. m/s²); the levels below it are then solved with

    |A_k x − A_k x_s| ≤ w  (every row),   w = relaxation · ‖e_s‖ / √m_k

instead of ``A_k x = A_k x_s`` — hard inequality rows at level 0 in place of the level's
objective rows, the levels below reduced again without the level (:func:`relaxed_hierarchy`), so
that they can use its directions. The levels above ``k`` are met (that is why ``k`` is the
highest blocked one) and stay exact. Bounds, from the box:

* the blocked level's error grows by at most ``‖w‖₂ = relaxation·‖e_s‖``: ``‖e‖ ≤
  (1 + relaxation)‖e_s‖``;
* the first level below it does at least as well as in the strict hierarchy (``x_s`` lies
  in the box), and the levels after it in the lexicographic order;
* a level blocked by a hair (``‖e_s‖`` → 0) stays (almost) strict: the box shrinks with the
  residual, so the mode is continuous in the demand.

The strict solution the box is read from and the relaxed hierarchy's solution are both made
exact (:meth:`hqp.strict.StrictSolver.finish`: the one-call solver's point polished on its
active set and certified, :mod:`hqp.certificate`, else the cascade): the one-call solver meets its levels only to
``O(rho_soft)``, and a box centred on a biased point, or a blocking test read there, would
give another command than an exact solver on the same hierarchy.

Detection: a level is blocked when, at the strict solution, its whole residual
(:meth:`hqp.hierarchy.Reduced.level_cost`: its reduced residual ``‖R_k δ‖`` — the part of its
error the levels above leave free, zero at its unconstrained optimum — and the violation of
its soft rows, its bound tasks) exceeds ``robust_tol·(1 + ‖b_k‖)``. When no level is blocked
the strict solution is returned as it is: the two modes are then identical. Only a level with
equality rows beyond that tolerance and a task level below it that has rows in the relaxed
hierarchy is relaxed (the last task level keeps its optimum: the regularization levels would
only spend the room against it); a level blocked through its bound rows alone is reported but
stays strict (its rows are already as close to their intervals as the levels above allow).

A step that follows a relaxed one is expected to be blocked too
(:func:`solve_expected_blocked`): its closed-form pass then covers the screened levels only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from scenarios.logs import get_logger

from .certificate import Certificate
from .hierarchy import Reduced, reduce_above, reduce_without
from .inequalities import Inequalities
from .layout import Step
from .results import SolverResult
from .strict import StrictSolver

_LOG = get_logger("hqp")


@dataclass(frozen=True)
class Blocked:
    """The levels a strict solve found blocked and the relaxation they got.

    Attributes:
        levels: Indices of the blocked task levels (in the step's level order) among those
            solved strictly (the last task level is not, when the others were screened).
        residuals: Their whole residuals at the strict solution (task units).
        relaxed: Level index → the half-width ``w`` of its box (task units) in the robust
            solve; empty when the strict solution was returned.
        scales: ``‖b_k‖`` of each, the magnitude of what the level asks.
        equality: The reduced residual of each (its equality rows).
        strict_x: The strict solution ``x_s`` where the relaxed level was blocked (the
            rows that block it are read there: the relaxed point sits inside its box).
        screen: The certificate of the strict solution blocking was read from
            (:mod:`hqp.certificate`; None when it was not taken).
    """

    levels: tuple[int, ...] = ()
    residuals: tuple[float, ...] = ()
    relaxed: Mapping[int, float] = field(default_factory=dict)
    scales: tuple[float, ...] = ()
    equality: tuple[float, ...] = ()
    strict_x: np.ndarray | None = None
    screen: Certificate | None = None


def beyond(residual: float, scale: float, tol: float) -> bool:
    """Whether a level's residual exceeds ``tol·(1 + ‖b_k‖)`` (``scale``: ``‖b_k‖``, what
    the level asks; ``tol``: ``robust_tol``, relative): the level is blocked."""
    return residual > tol * (1.0 + scale)


def blocked_levels(red: Reduced, delta: np.ndarray, kinds: Sequence[str], *, tol: float) -> Blocked:
    """The task levels whose whole residual at ``delta`` (equality and bound rows) exceeds
    ``tol·(1 + ‖b_k‖)`` (``‖b_k‖``: :attr:`Reduced.scales`)."""
    levels, residuals, scales, equality = [], [], [], []
    for k, kind in enumerate(kinds):
        if kind != "task" or not red.has_rows(k):
            continue
        eq = red.residual(k, delta)
        res = red.level_cost(k, delta) if red.soft[k].size else eq
        scale = float(red.scales[k])
        if beyond(res, scale, tol):
            levels.append(k)
            residuals.append(res)
            scales.append(scale)
            equality.append(eq)
    return Blocked(tuple(levels), tuple(residuals), scales=tuple(scales), equality=tuple(equality))


def level_to_relax(found: Blocked, kinds: Sequence[str], *, tol: float) -> int | None:
    """The highest blocked level whose reduced (equality) residual alone exceeds
    ``tol·(1 + ‖b_k‖)`` and that a task level follows, or None. Whether that task level has
    rows to use the room is read from the relaxed hierarchy (:func:`relax_blocked`): without
    them the room would only go to the regularization levels, which would spend it against
    the level itself (an effort descent given up for less Gauss energy)."""
    for k, res, scale in zip(found.levels, found.equality, found.scales, strict=True):
        if beyond(res, scale, tol):
            return k if any(kind == "task" for kind in kinds[k + 1 :]) else None
    return None


def last_task_level(kinds: Sequence[str]) -> int:
    """Index of the last task level (0 without one)."""
    return max((k for k, kind in enumerate(kinds) if kind == "task"), default=0)


def relaxed_hierarchy(
    red: Reduced, step: Step, k: int, x: np.ndarray, *, relaxation: float, rank_tol: float
) -> tuple[Reduced, float]:
    """``(red', w)``: the step's hierarchy with level k's objective rows replaced by the hard
    rows ``|A_k x' − A_k x| ≤ w`` (named ``task:relaxed[i]``), ``w = relaxation·‖A_k x −
    b_k‖/√m_k`` (see the module docstring), the levels reduced again without level k on
    ``red``'s elimination of level 0 (:func:`hqp.hierarchy.reduce_without`). The step's
    arrays are not changed."""
    rows = slice(step.offsets[k], step.offsets[k + 1])
    A_k = step.A[rows]
    y = A_k @ x
    e = y - step.b[rows]
    width = relaxation * math.sqrt(float(e @ e)) / math.sqrt(A_k.shape[0])
    label = "+".join(step.levels[k].tasks)

    def names(m: int = A_k.shape[0]) -> tuple[list[str], list[str]]:
        side = [f"{label}:relaxed[{i}]" for i in range(m)]
        return side, side

    box = Inequalities(A_k, y - width, y + width, names)
    return reduce_without(red, step, k, box, rank_tol=rank_tol), width


@dataclass(frozen=True)
class RobustResult:
    """The robust hierarchy's answer.

    Attributes:
        result: The exact solve (the strict hierarchy's, or the relaxed one's).
        reduced: The reduced hierarchy its δ lives in (the step's own, or the relaxed one).
        blocked: What was found blocked, and the relaxation it got.
    """

    result: SolverResult
    reduced: Reduced
    blocked: Blocked


def relax_blocked(
    red: Reduced,
    screened: Reduced,
    step: Step,
    strict: SolverResult,
    solver: StrictSolver,
    *,
    relaxation: float,
    tol: float,
    rank_tol: float,
) -> tuple[Blocked, SolverResult, RobustResult | None]:
    """``(found, strict, relaxed)``: what the strict solve ``strict`` of ``screened`` found
    blocked, ``strict`` made exact (:meth:`hqp.strict.StrictSolver.finish`), and the relaxed hierarchy's
    exact solve when a level is to be relaxed (None otherwise: nothing blocked, blocked
    through bound rows alone, no task level below with rows in the relaxed hierarchy, or the
    relaxed solve failed). ``red``: a reduced hierarchy of the step with the step's
    elimination of level 0 (:func:`hqp.hierarchy.reduce_without`)."""
    kinds = solver.kinds
    strict = solver.finish(strict, screened)
    found = replace(
        blocked_levels(screened, strict.delta, kinds, tol=tol), screen=strict.certificate
    )
    k = level_to_relax(found, kinds, tol=tol) if found.levels else None
    if k is None:
        return found, strict, None
    x_strict = screened.x(strict.delta)
    red_relaxed, width = relaxed_hierarchy(
        red, step, k, x_strict, relaxation=relaxation, rank_tol=rank_tol
    )
    below = range(k + 1, len(kinds))
    if not any(kinds[j] == "task" and red_relaxed.has_rows(j) for j in below):
        return found, strict, None
    robust = solver.solve(red_relaxed)
    if not robust.ok:
        _LOG.debug("level %d blocked, its relaxed hierarchy not solved: kept strict", k)
        return found, strict, None
    robust = solver.finish(robust, red_relaxed)
    found = replace(found, relaxed={k: width}, strict_x=x_strict)
    return found, strict, RobustResult(robust, red_relaxed, found)


def solve_robust(
    red: Reduced,
    step: Step,
    solver: StrictSolver,
    *,
    relaxation: float,
    tol: float,
    rank_tol: float,
) -> RobustResult:
    """The robust hierarchy of one step (see the module docstring), solved exactly.

    The first strict solve covers the task levels above the last one only (the *screen*,
    :meth:`hqp.strict.StrictSolver.screen`; none with a single task level or without a one-call
    solver): the last task level is never relaxed (:func:`level_to_relax`), and the blocked
    level and its box depend only on the levels down to it. Where the screen fails, or
    nothing is blocked, the whole hierarchy is solved.

    Args:
        red: The step's reduced hierarchy.
        step: The step (its rows, for the relaxed hierarchy).
        solver: The step's strict solves; only its ``"task"`` levels are relaxed.
        relaxation: ``robust_relaxation`` (dimensionless).
        tol: ``robust_tol`` (relative).
        rank_tol: As the closed-form pass (:func:`hqp.hierarchy.reduce`).

    Returns:
        The relaxed hierarchy's exact solve, or the strict one when nothing is blocked or
        the relaxed solve fails.
    """
    last = last_task_level(solver.kinds)
    screened = red.above(last)
    strict = solver.screen(screened) if last else None
    whole = strict is None or not strict.ok
    if whole:
        strict, screened = solver.solve(red), red
        if not strict.ok:
            return RobustResult(strict, red, Blocked())
    found, strict, relaxed = relax_blocked(
        red,
        screened,
        step,
        strict,
        solver,
        relaxation=relaxation,
        tol=tol,
        rank_tol=rank_tol,
    )
    if relaxed is not None:
        return relaxed
    # The strict hierarchy, exact (the whole of it when only the screen ran).
    if not whole:
        strict = solver.finish(solver.solve(red), red)
    return RobustResult(strict, red, found)


def solve_expected_blocked(
    step: Step,
    solver: StrictSolver,
    *,
    relaxation: float,
    tol: float,
    rank_tol: float,
) -> RobustResult | None:
    """The robust hierarchy of a step that is expected to be blocked (the last one was
    relaxed), without the step's closed form below the screened levels.

    The screen needs only the levels above the last task level (:func:`solve_robust`), and
    the relaxed hierarchy only the step's elimination of level 0: so the closed-form pass
    runs on the screened levels alone (:func:`hqp.hierarchy.reduce_above`), and the pass of
    the levels below (the posture, the Gauss level with the factorization of M it needs,
    the torque level) is done once, in the relaxed hierarchy. The box is the same: it
    depends only on ``A_k x_s`` and ``‖e_s‖``, which are unique on the strict optimal set of
    the levels down to ``k`` (the residual is strictly convex in ``A_k x``), while the
    closed-form point the screen starts from moves within that set only by the one-call
    solver's bias.

    Returns:
        The relaxed answer, or None when the step is not to be relaxed after all (nothing
        blocked, the screen failed...): the caller then solves it with :func:`solve_robust`,
        as a step not expected blocked.
    """
    last = last_task_level(solver.kinds)
    if not last:
        return None
    top = reduce_above(step, last, rank_tol=rank_tol)
    strict = solver.screen(top)
    if strict is None or not strict.ok:
        return None
    _, _, relaxed = relax_blocked(
        top, top, step, strict, solver, relaxation=relaxation, tol=tol, rank_tol=rank_tol
    )
    return relaxed
