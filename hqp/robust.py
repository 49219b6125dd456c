"""The robust hierarchy: a level the inequalities block gives way by a bounded amount.

In the strict lexicographic hierarchy a level that the inequalities keep from its optimum (a
COG acceleration the friction cones cannot deliver) spends every remaining degree of freedom
on the last fraction of its residual — more normal force through a vertical COM acceleration,
more COG acceleration by spinning the upper body — and the levels below lose everything.

The robust hierarchy solves such a *blocked* level as damped least squares, the adaptive
regularization of Pfeiffer, Escande, Kheddar ("Singularity resolution in equality and
inequality constrained hierarchical task-space control by adaptive nonlinear least squares",
IEEE RA-L 2018) applied to infeasibility: levels that are met are solved exactly, and only the
highest blocked level ``k`` minimizes ``‖R_k δ‖² + λ_k²‖δ‖²`` (Chiaverini's damped least
squares, IEEE T-RA 1997) over the optimal set of the levels above, where ``δ`` is the departure
from the unconstrained hierarchical solution ``x_c`` (:mod:`hqp.hierarchy`). Its achieved task
values are then fixed for the levels below, which are solved strictly. The residual it accepts
is bounded: ``‖R_k δ_d‖² ≤ ‖R_k δ_s‖² + λ_k²‖δ_s‖²`` for the strict point ``δ_s``.

A level that the contacts cannot serve is only *blocked* when nothing else can serve it: a COG
task on x and y alone is met exactly by bouncing the COM (more normal force, more friction) or
spinning the upper body, which is not a residual this mode sees. The balance level of
:func:`scenarios.tasks.balance_tasks` (COG x, y, z and angular-momentum damping at one
priority) closes both ways, and then an unreachable COG acceleration shows as a blocked level.

Detection: a level is blocked when, at the strict solution, its whole residual
(:meth:`hqp.hierarchy.Reduced.level_cost`: its reduced residual ``‖R_k δ‖`` — the part of its
error the levels above leave free, zero at its unconstrained optimum — and the violation of
its soft rows, its bound tasks) exceeds ``robust_tol·(1 + ‖b_k‖)``. When no level is blocked
the strict solution is returned as it is: the two modes are then identical. Only equality rows
are damped: the damped level is the highest blocked level whose reduced residual alone exceeds
that tolerance; a level blocked through its bound rows alone is reported but stays strict
(there is nothing to trade: its rows are already as close to their intervals as the levels
above allow), and the damped level's own bound rows keep their strict place just before its
damped rows.

``λ_k = robust_damping · σ̄_k · min(1, r_k/‖b_k‖)`` with ``σ̄_k = ‖R_k‖_F/√rank_k`` (the level's
RMS singular value) and ``r_k/‖b_k‖`` the fraction of what the level asks that the strict
solution leaves undone: the damping adapts to how infeasible the level is, as Pfeiffer's does
to its singularity — a level blocked by a hair stays (almost) strict, one that asks twice what
the contacts give trades a unit move in x for ``robust_damping`` times its own gain.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .hierarchy import Reduced


@dataclass
class Blocked:
    """The levels a strict solve found blocked and the damping they got.

    Attributes:
        levels: Indices of the blocked task levels (in the step's level order).
        residuals: Their reduced residuals at the strict solution (task units).
        damping: Level index → λ² used in the robust solve.
        scales: ``‖b_k‖`` of each, the magnitude of what the level asks.
    """

    levels: tuple[int, ...] = ()
    residuals: tuple[float, ...] = ()
    damping: dict[int, float] = field(default_factory=dict)
    scales: tuple[float, ...] = ()
    equality: tuple[float, ...] = ()  # the reduced residual of each (its equality rows)


def blocked_levels(
    red: Reduced,
    delta: np.ndarray,
    kinds: Sequence[str],
    b: np.ndarray,
    *,
    tol: float,
) -> Blocked:
    """The task levels whose whole residual at ``delta`` (equality and bound rows) exceeds
    ``tol·(1 + ‖b_k‖)``."""
    levels, residuals, scales, equality = [], [], [], []
    for k, kind in enumerate(kinds):
        if kind != "task" or not red.has_rows(k):
            continue
        eq = red.residual(k, delta)
        res = red.level_cost(k, delta) if red.bound_counts[k] else eq
        scale = float(np.linalg.norm(b[red.offsets[k] : red.offsets[k + 1]]))
        if res > tol * (1.0 + scale):
            levels.append(k)
            residuals.append(res)
            scales.append(scale)
            equality.append(eq)
    return Blocked(tuple(levels), tuple(residuals), scales=tuple(scales), equality=tuple(equality))


def damping_weights(
    red: Reduced, found: Blocked, damping: float, *, tol: float, count: int = 1
) -> dict[int, float]:
    """λ_k² of the first ``count`` blocked levels whose reduced residual alone exceeds
    ``tol·(1 + ‖b_k‖)`` (see the module docstring)."""
    out = {}
    for k, res, scale in zip(found.levels, found.equality, found.scales, strict=True):
        if len(out) == count:
            break
        if res <= tol * (1.0 + scale):
            continue
        R = red.level_rows(k)
        rms = float(np.linalg.norm(R)) / math.sqrt(max(R.shape[0], 1))
        out[k] = (damping * rms * min(1.0, res / max(scale, 1e-12))) ** 2
    return out


def solve_robust(
    red: Reduced,
    kinds: Sequence[str],
    b: np.ndarray,
    solve: Callable[..., object],
    *,
    damping: float,
    tol: float,
    finish: Callable[[object], object] = lambda result: result,
):
    """The robust hierarchy of one step.

    Args:
        red: The step's reduced hierarchy.
        kinds: Each level's kind (only ``"task"`` levels are damped).
        b: The step's objective right-hand sides (level scales).
        solve: ``solve(damping, reference) -> result`` with ``result.ok`` and
            ``result.delta``: one hierarchical solve (strict when the damping map is empty),
            the damped level toward ``reference`` (δ).
        damping: ``robust_damping`` (dimensionless).
        tol: ``robust_tol`` (relative).
        finish: Makes a strict result exact (the one-call solver's polish); applied only to
            the strict result that is returned, so that a blocked step does not pay for it.

    Returns:
        ``(result, Blocked)``; the strict result when nothing is blocked or the damped solve
        fails.
    """
    strict = solve({})
    if not strict.ok:
        return strict, Blocked()
    found = blocked_levels(red, strict.delta, kinds, b, tol=tol)
    if not found.levels:
        return finish(strict), found
    # The highest blocked level is damped toward the unconstrained solution (δ = 0); the
    # levels below it are then solved strictly.
    found.damping = damping_weights(red, found, damping, tol=tol)
    if not found.damping:  # blocked through bound rows alone: nothing to damp
        return finish(strict), found
    robust = solve(found.damping, np.zeros(red.n))
    if not robust.ok:
        found.damping = {}
        return finish(strict), found
    return robust, found
