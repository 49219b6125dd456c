"""The lexicographic cascade: one level at a time, a QP where an inequality binds.

The cascade works on a step's :class:`hqp.hierarchy.Reduced` form: level 0's equalities are
already eliminated and every level is its reduced rows ``R_k δ ≈ 0`` about the closed-form
solution (``x = x_c + B₀ δ``). Level k minimizes ``‖P w − r‖²`` with ``P = R_k B``,
``r = −R_k δ`` over the current basis ``B`` (orthonormal, the null space of the levels above),
and its optimal set is kept for the lower levels by moving to ``δ ← δ + B w*`` and shrinking
``B ← B V₀`` to the null space of ``P`` (Escande, Mansard, Wieber, "Hierarchical quadratic
programming", IJRR 2014; fixing the achieved task values ``R_k δ = R_k δ*`` as in Kanoun et al.,
"Kinematic control of redundant manipulators: generalizing the task-priority framework to
inequality tasks", IEEE T-RO 2011). Because every objective is strictly convex in ``R_k δ``,
the optimal set of a level is exactly ``{δ feasible : R_k δ = R_k δ*}``, so fixing the achieved
values loses nothing.

Each level first tries its closed-form least-squares step; when that point satisfies every
inequality it is optimal for the level (it is the unconstrained optimum and feasible). Else
the level is a least squares under inequalities in ``w`` — no equality constraints. A level
with soft rows (its bound tasks, :mod:`hqp.families.bounds`) is the problem in ``(w, v)``:
``min ‖P w − r‖² + ‖v‖²`` s.t. the hard rows and ``l ≤ G(δ + B w) + v ≤ u``; afterwards its
rows join the hard rows of the levels below, each interval widened to the value the row
reached where it is violated (Escande et al. 2014: on the level's optimal set that value is
constant).

Where the level's start (``w = 0``, the point of the levels above) is feasible, it is solved
by the exact primal active-set method (:func:`hqp.active_set.solve_lsi`) from there: the
answer is exact on the active set it certifies, and the same whatever QP backend was chosen —
which matters, because where the soles' friction, CoP and yaw rows meet at a degenerate vertex
of nearly parallel rows, a point that holds them only to a solver's tolerance lies anywhere
along a thin sliver of the feasible set, and the levels below (the internal forces of the
‖τ‖² level) read a very different optimum there (docs/equivalence.md). The QP backend
(by name, :mod:`hqp.solvers`, warm-started) solves the levels whose start is not feasible —
the first level an inequality binds — and its point is then made exact by the same method,
its working rows moved onto their bounds; it is also the fallback where the active-set method
does not certify a level.

This is the reference solver (and the path of every per-level QP backend); the default
backend solves the same hierarchy in one call (:mod:`hqp.hidaqp`) and falls back to this one
where its answer is not certified (:mod:`hqp.certificate`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg.lapack import dgeqp3 as _geqp3

from scenarios.logs import get_logger

from .active_set import START_TOL, solve_lsi
from .hierarchy import Reduced
from .inequalities import reached
from .kernels import fro
from .results import LevelResult, SolverResult
from .solvers import Backend

_LOG = get_logger("hqp")


def _debug(*args) -> None:
    """Why a polish was refused, at DEBUG on ``crosswbc.hqp``."""
    if _LOG.isEnabledFor(logging.DEBUG):
        _LOG.debug("cascade polish: %s", " ".join(str(a) for a in args))


def _null_space(P: np.ndarray, threshold: float):
    """SVD of P: ``(U, S, Vt, rank)`` with the full Vt (null space) and the thin U."""
    m, r = P.shape
    if fro(P) <= threshold:
        return np.zeros((m, 0)), np.zeros(min(m, r)), np.eye(r), 0
    U, S, Vt = np.linalg.svd(P, full_matrices=m < r)
    rank = int(np.count_nonzero(threshold < S))
    return U, S, Vt, rank


def _failed(
    results: list[LevelResult], k: int, feasible: bool, level: LevelResult, delta: np.ndarray
) -> SolverResult:
    """The cascade's result when level k could not be solved (-1: level 0, when its start
    was not even feasible): the point ``delta`` of the levels above, their results and
    level k's."""
    levels = (*results, level)
    return SolverResult(
        delta,
        failed_level=k if feasible else -1,
        failure_status=level.status,
        levels=levels,
        iterations=sum(lv.iterations for lv in levels),
    )


class Cascade:
    """Lexicographic least squares over level-0 inequalities, level by level.

    Args:
        backend: QP backend for the levels where inequalities bind.
        rank_tol: Relative rank threshold of a projected level (``rank_tol·‖R_k‖_F``).
        qp_regularization: ``ε`` added to the backends' QP Hessian as ``ε·max(1, σ_max²)·I``
            (0: only for backends that need a positive-definite Hessian, quadprog and daqp,
            with ε = 1e-9). It moves the backend's optimum by O(ε/σ²), which the exact
            active-set method then removes (the command does not depend on it), but
            ProxSuite converges in tens instead of thousands of iterations on the
            rank-deficient levels.
        relaxation: QP bounds are relaxed by ``relaxation·(1 + |bound|)``.
        active_tol: Rows within ``active_tol·(1 + |bound|)`` of a bound are remembered as
            active for the next step's guess.
        fallback: Backend tried when ``backend`` fails on a level whose start is feasible
            (after one retry with 100× relaxed bounds).
        feasibility_tol: Inequalities count as satisfied up to ``tol·(1 + |bound|)``.
        active_set_guess: Where the exact active-set method fails on a level whose start is
            feasible, try a few active-set iterations from the rows its closed-form step
            violates and the rows active at this level at the previous step before the QP.
    """

    def __init__(
        self,
        backend: Backend,
        *,
        rank_tol: float = 1e-9,
        qp_regularization: float = 1e-10,
        feasibility_tol: float = 1e-9,
        relaxation: float = 1e-10,
        active_tol: float = 1e-5,
        fallback: Backend | None = None,
        active_set_guess: bool = True,
    ) -> None:
        self.active_set_guess = active_set_guess
        self.backend = backend
        self.fallback = fallback
        self.rank_tol = rank_tol
        self.qp_regularization = qp_regularization
        self.feasibility_tol = feasibility_tol
        self.relaxation = relaxation
        self.active_tol = active_tol
        self._previous: dict[int, np.ndarray] = {}  # per level, the point after it (in x)
        self._working: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # its active rows

    def reset(self) -> None:
        """Forget the previous step's points and active rows (its warm starts)."""
        self._previous.clear()
        self._working.clear()

    def solve(
        self, red: Reduced, kinds: Sequence[str], *, hint: np.ndarray | None = None
    ) -> SolverResult:
        """The lexicographic optimum of ``red``.

        Args:
            red: The step's reduced hierarchy.
            kinds: Each level's kind (``"task"``, ``"regularization"``...): the last levels
                only choose a point inside the tasks' optimal set, often over degenerate
                vertices (friction, CoP and yaw rows meeting), where the exact active-set
                fallback goes first and a failure keeps the point of the level above.
            hint: A point δ another solver found (the one-call solver's): each level's exact
                active-set solve starts from it and its active rows before any QP backend
                is called.
        """
        return self._run(red, kinds, hint)

    def _guess(self, P, r, C, lower, upper, lo, up, w_free, max_iter: int = 8, start=None):
        """A small primal-dual active-set loop started from the rows the unconstrained
        step violates: hold the guessed rows at their bounds, solve the equality-constrained
        least squares exactly, and accept when it is feasible and the KKT multipliers have
        the right signs (sufficient for optimality: the level is a convex QP). Most control
        steps only add a bound or two to the previous step's, so this usually avoids the QP.

        Returns ``(w, iterations)`` or None (then the QP backend decides)."""
        if start is None:
            y = C @ w_free
            with np.errstate(invalid="ignore"):
                act_up = y > up
                act_lo = (y < lo) & ~act_up
        else:
            act_up, act_lo = start
        n = w_free.shape[0]
        thr = self.rank_tol * max(fro(P), 1e-300)
        for it in range(1, max_iter + 1):
            act = act_up | act_lo
            idx = np.flatnonzero(act)
            if idx.size == 0 or idx.size > n:
                return None
            Ca = C[idx]
            U, S, Vt, rank = _null_space(Ca, 1e-10 * max(fro(Ca), 1e-300))
            if rank < idx.size:
                # Degenerate (dependent active rows, e.g. a pyramid apex): keep an
                # independent subset (pivoted QR); the others get zero multipliers and must
                # hold by themselves (checked below with the feasibility test).
                # The column pivots of scipy.linalg.qr(Ca.T, pivoting=True): the same LAPACK
                # geqp3 (unblocked at these sizes), without forming Q.
                piv = _geqp3(Ca.T)[1] - 1
                sub = np.zeros(idx.size, dtype=bool)
                sub[piv[:rank]] = True
                dropped = idx[~sub]
                idx = idx[sub]
                Ca = C[idx]
                U, S, Vt, rank = _null_space(Ca, 1e-10 * max(fro(Ca), 1e-300))
                if rank < idx.size:
                    return None
                act = act.copy()
                act[dropped] = False
            da = np.where(act_up[idx], upper[idx], lower[idx])
            wp = Vt[:rank].T @ ((U[:, :rank].T @ da) / S[:rank])
            N = Vt[rank:].T
            if N.shape[1]:
                U2, S2, Vt2, rank2 = _null_space(P @ N, thr)
                s2 = r - P @ wp
                wp = wp + N @ (Vt2[:rank2].T @ ((U2[:, :rank2].T @ s2) / S2[:rank2]))
            grad = P.T @ (P @ wp - r)
            # ∇f + Caᵀ λ = 0 (Ca has full row rank: λ is unique).
            lam = -(U[:, :rank] @ ((Vt[:rank] @ grad) / S[:rank]))
            tol = 1e-9 * (1.0 + float(np.abs(grad).max(initial=0.0)))
            wrong = np.where(act_up[idx], lam < -tol, lam > tol)
            yp = C @ wp
            with np.errstate(invalid="ignore"):
                v_up = (yp > up) & ~act
                v_lo = (yp < lo) & ~act
            if not wrong.any() and not v_up.any() and not v_lo.any():
                return wp, it
            if wrong.any():  # release the row with the most wrong-signed multiplier
                j = idx[int(np.argmax(np.where(wrong, np.abs(lam), -1.0)))]
                act_up[j] = act_lo[j] = False
            act_up |= v_up
            act_lo |= v_lo
        return None

    def _run(self, red: Reduced, kinds, hint=None) -> SolverResult:
        n = red.n
        delta = np.zeros(n)
        B = np.eye(n)
        results: list[LevelResult] = []
        hard = _Rows(red.ineq.C, red.ineq.lower, red.ineq.upper)  # + the fixed soft rows
        feasible = hard.violation(delta) <= self.feasibility_tol
        for k in range(len(red.ranks)):
            t0 = time.perf_counter()
            R = red.level_rows(k)
            level_soft = red.soft[k]
            soft = _Rows(level_soft.C, level_soft.lower, level_soft.upper)
            if (R.shape[0] == 0 and not soft.size) or B.shape[1] == 0:
                hard = hard.joined(soft.widened(delta))
                results.append(LevelResult(0, np.zeros(0), 0.0, "no freedom left", x=delta))
                continue
            threshold = self.rank_tol * max(fro(R), 1e-300)
            regularization = kinds[k] != "task" and kinds[k] != "weighted"
            P, r = R @ B, -(R @ delta)
            solved = self._level(
                k, red, P, r, threshold, B, delta, feasible, regularization, hard, soft, hint
            )
            if isinstance(solved, LevelResult):
                failed = replace(solved, time=time.perf_counter() - t0)
                return _failed(results, k, feasible, failed, delta)
            w, status, iters, method, S, rank, Vt = solved
            feasible = True
            delta = delta + B @ w
            hard = hard.joined(soft.widened(delta))
            self._previous[k] = red.x(delta)
            B = B @ Vt[rank:].T
            results.append(
                LevelResult(
                    rank, S, threshold, status, iters, time.perf_counter() - t0, method, delta
                )
            )
        return SolverResult(
            delta, levels=tuple(results), iterations=sum(lv.iterations for lv in results)
        )

    def _level(self, k, red, P, r, threshold, B, delta, feasible, regularization, hard, soft, hint):
        """Level k's step ``w`` in the basis B: its closed-form least squares when that point
        satisfies the hard rows and the level's soft rows, else its QP.

        Returns ``(w, status, iterations, method, S, rank, Vt)`` (the SVD of P) or, when the
        QP failed, a :class:`LevelResult` saying why."""
        U, S, Vt, rank = _null_space(P, threshold)
        w = Vt[:rank].T @ ((U[:, :rank].T @ r) / S[:rank])
        status, iters, method = "solved", 0, "closed_form"
        candidate = delta + B @ w
        tol = self.feasibility_tol
        if rank == 0 and feasible and soft.violation(delta) <= tol:
            w = np.zeros(B.shape[1])  # the level cannot move anything: keep the point
        elif hard.violation(candidate) > tol or soft.violation(candidate) > tol:
            solved = self._qp_level(
                k, red, P, r, S, B, delta, w, feasible, regularization, hard, soft, hint
            )
            if solved is None:
                return LevelResult(
                    rank,
                    S,
                    threshold,
                    self._last_status,
                    self._last_iters,
                    0.0,
                    self._last_method,
                    delta,
                )
            w, status, iters, method = solved
        return w, status, iters, method, S, rank, Vt

    def _qp_level(self, k, red, P, r, S, B, delta, w, feasible, regularization, hard, soft, hint):
        """Level k as a QP in w (its closed-form step ``w`` violates an inequality).

        With soft rows (the level's bound tasks) the QP is in ``(w, v)``:
        ``min ‖P w − r‖² + ‖v‖²`` s.t. the hard rows and ``l ≤ G(δ + B w) + v ≤ u`` — the
        slacks v are the rows' violations (Escande et al. 2014) — and only w is returned.
        The exact active-set method goes first (:meth:`_exact_level`), the QP backends after
        (:meth:`_backend_level`).

        Returns ``(w, status, iterations, method)`` or None (``self._last_*`` say why)."""
        level, w = _normalized_level(P, r, B, delta, w, hard, soft, self.relaxation)
        solved = self._exact_level(k, red, level, w, B, delta, feasible, soft, hint)
        if solved is None:
            solved = self._backend_level(k, red, level, S, B, delta, feasible, regularization, soft)
        if solved is None:
            return None
        z, status, iters, method = solved
        return z[: B.shape[1]], status, iters, method

    def _exact_level(self, k, red, level, w, B, delta, feasible, soft, hint):
        """The level's QP (a :class:`_LevelQP`, ``w`` its closed-form step) by the exact
        methods: the active-set method from the level's start where it is feasible, else
        the active-set guesses; on the first binding level, the active-set method from the
        last step's point or the hint.

        Returns ``(z, status, iterations, method)`` (``z``: with the slacks) or None."""
        keep, CBn, lo_k, up_k = level.keep, level.C, level.lower, level.upper
        lon, upn, P, r = level.relaxed_lower, level.relaxed_upper, level.P, level.r
        if feasible:
            # The exact active-set method from the level's start, the exact point of the
            # levels above: the same answer whatever the backend, and the rows those levels
            # hold stay exactly where they put them — at a degenerate vertex of nearly
            # parallel rows (the soles' wrench cones meeting) a point that satisfies them
            # only to a tolerance lies anywhere along a thin sliver of the feasible set, and
            # the levels below would read another optimum there.
            res = self._lsi(level, level.start)
            _debug("active set", res.status, res.iterations)
            if res.ok:
                self._remember(k, keep, CBn @ res.w, lo_k, up_k)
                return res.w, "solved, polished", res.iterations, "active set"
        guess = None
        if feasible and self.active_set_guess:
            guess = self._guess(P, r, CBn, lo_k, up_k, lon, upn, w)
            previous = self._working.get(k)
            if guess is None and previous is not None and previous[0].shape == keep.shape:
                start = (previous[0][keep] | (CBn @ w > upn), previous[1][keep] | (CBn @ w < lon))
                guess = self._guess(P, r, CBn, lo_k, up_k, lon, upn, w, start=start)
        if guess is not None:
            self._remember(k, keep, CBn @ guess[0], lo_k, up_k)
            return guess[0], "solved, polished", guess[1], "active-set guess"
        if feasible:
            return None
        # The first binding level: exact from a point near its optimum — the last control
        # step's (the optimum moves little from one step to the next), else another
        # solver's — before the backend is asked.
        prev = self._previous.get(k)
        starts = []
        if prev is not None and prev.shape == red.x_closed.shape:
            starts.append((red.B0.T @ (prev - red.x_closed), "active set (last step)"))
        if hint is not None:
            starts.append((hint, "active set (hint)"))
        for point, method in starts:
            wh = B.T @ (point - delta)
            if soft.size:  # the slacks it needs
                yh = soft.C @ (delta + B @ wh)
                wh = np.concatenate([wh, np.clip(yh, soft.lower, soft.upper) - yh])
            exact = self._exact(level, wh)
            if exact is not None:
                self._remember(k, keep, CBn @ exact[0], lo_k, up_k)
                return exact[0], "solved, polished", exact[1], method
        return None

    def _backend_level(self, k, red, level, S, B, delta, feasible, regularization, soft):
        """The level's QP (a :class:`_LevelQP`) by the QP backends, warm-started from the
        last step's point (:meth:`_qp_solve`; a regularization level asks the exact
        fallback first).

        Returns ``(z, status, iterations, method)`` (``z``: with the slacks) or None."""
        primary, secondary = self.backend, self.fallback
        if regularization and secondary is not None:
            primary, secondary = secondary, primary
        P, r = level.P, level.r
        # The QP's Hessian and gradient (only the backends need them).
        H = P.T @ P
        if self.qp_regularization > 0 or primary.needs_pd:
            smax = float(S[0]) if S.size else 0.0
            eps = max(self.qp_regularization, 1e-9) * max(1.0, smax * smax)
            H.flat[:: H.shape[0] + 1] += eps
        g = -(P.T @ r)
        w0 = None
        prev = self._previous.get(k)
        if prev is not None and prev.shape == red.x_closed.shape:  # last step's point
            w0 = B.T @ (red.B0.T @ (prev - red.x_closed) - delta)
            if soft.size:  # the slacks that point needs
                y0 = soft.C @ (delta + B @ w0)
                w0 = np.concatenate([w0, np.clip(y0, soft.lower, soft.upper) - y0])
        level = replace(level, H=H, g=g, w0=w0)
        return self._qp_solve(k, level, feasible, regularization, primary, secondary)

    def _qp_solve(self, k, level, feasible, regularization, primary, secondary):
        """The QP of a level (a :class:`_LevelQP`) with its backends: retry relaxed, fall
        back, polish.

        Returns ``(w, status, iterations, method)`` or None (``self._last_*`` say why)."""
        H, g, CBn = level.H, level.g, level.C
        lo_k, up_k, lon, upn = level.lower, level.upper, level.relaxed_lower, level.relaxed_upper
        n = H.shape[0]
        qp = primary.solve(k, H, g, CBn, lon, upn, level.w0)
        method = "qp" if primary is self.backend else f"qp ({primary.name})"
        iters = qp.iterations
        if not qp.ok and feasible and "MAX_ITER" not in qp.status:
            # A feasible start (w = 0) and a failure: degenerate active sets or tolerances.
            # Retry once with bounds relaxed 100 times more.
            wide = 100.0 * self.relaxation
            qp = primary.solve(
                k,
                H,
                g,
                CBn,
                lon - wide * (1.0 + np.abs(lon)),
                upn + wide * (1.0 + np.abs(upn)),
                None,
            )
            method, iters = "qp (relaxed retry)", iters + qp.iterations
        if not qp.ok and secondary is not None:
            _LOG.debug(
                "cascade level %d: %s failed (%s), trying %s",
                k,
                primary.name,
                qp.status,
                secondary.name,
            )
            qp = secondary.solve(k, H, g, CBn, lon, upn, None)
            method, iters = f"qp (fallback {secondary.name})", iters + qp.iterations
        if not qp.ok and feasible and regularization:
            # A regularization level only picks a point inside the optimal set of the tasks:
            # keeping the current (feasible, task-optimal) point is a degraded but valid
            # answer, reported in the level's status.
            return (
                np.zeros(n),
                f"degraded ({qp.status}): kept the point of the level above",
                iters,
                method,
            )
        if not qp.ok:
            self._last_status, self._last_iters, self._last_method = qp.status, iters, method
            return None
        # Exact on the backend's active set, its working rows moved onto their bounds:
        # the backend holds the rows only to its tolerance (and the relaxed retry's bounds).
        exact = self._exact(level, qp.x)
        if exact is None and not feasible and primary is self.backend and secondary is not None:
            # The iterate's active set is too far off (iterative solvers stop at their
            # tolerance): refine with the exact active-set fallback.
            ref = secondary.solve(k, H, g, CBn, lon, upn, None)
            if ref.ok:
                exact = self._exact(level, ref.x)
                method = f"qp + {secondary.name} refinement"
                iters += ref.iterations
        w = qp.x if exact is None else exact[0]
        iters += 0 if exact is None else exact[1]
        status = "solved, polished" if exact is not None else qp.status
        if exact is None and feasible:
            # A point off the feasible set is no answer: where the hard rows are violated
            # beyond their tolerance, back along the segment from the level's feasible start
            # as far as they allow (the objective is convex: no worse than the start).
            w, over = _pulled_back(level, w, self.feasibility_tol)
            if over > 0.0:
                status = (
                    f"degraded ({qp.status}, a hard row violated by {over:.2g}): pulled back "
                    "onto the feasible set"
                )
        self._remember(k, level.keep, CBn @ w, lo_k, up_k)
        return w, status, iters, method

    def _exact(self, level: _LevelQP, point):
        """The exact optimum (:func:`hqp.active_set.solve_lsi`) of a level whose start is not
        feasible (the first level an inequality binds) from ``point`` (a backend's, or
        another solver's) and the rows at a bound there, moved onto their bounds. Returns
        ``(w, iterations)`` or None when not certified."""
        y = level.C @ point
        lo_s, up_s = level.scale
        with np.errstate(invalid="ignore"):
            at_up = y >= level.upper - START_TOL * up_s
            at_lo = (y <= level.lower + START_TOL * lo_s) & ~at_up
        res = self._lsi(level, point, active=(at_up, at_lo), snap=True)
        _debug("exact", res.status, res.iterations)
        return (res.w, res.iterations) if res.ok else None

    def _lsi(self, level: _LevelQP, start, **kwargs):
        return solve_lsi(
            level.P,
            level.r,
            level.C,
            level.lower,
            level.upper,
            start=start,
            scale=level.scale,
            rank_tol=self.rank_tol,
            feasibility_tol=self.feasibility_tol,
            **kwargs,
        )

    def _remember(self, k, keep, y, lo, up) -> None:
        """The rows active at level k's solution, for the next step's guess."""
        tol = self.active_tol
        act_up = np.zeros(keep.shape, dtype=bool)
        act_lo = np.zeros(keep.shape, dtype=bool)
        at_up, at_lo = reached(y, lo, up, tol)
        act_up[keep] = at_up
        act_lo[keep] = at_lo & ~at_up
        self._working[k] = (act_up, act_lo)


@dataclass
class _LevelQP:
    """A level's QP ``min ½ wᵀHw + gᵀw`` s.t. ``lower ≤ C w ≤ upper`` (its rows normalized,
    ``keep`` those kept of the rows given) with the least-squares rows ``‖P w − r‖`` it comes
    from, the bounds relaxed for the backends and a warm start ``w0`` (H and g are only built
    when a backend is called)."""

    P: np.ndarray
    r: np.ndarray
    H: np.ndarray | None
    g: np.ndarray | None
    C: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    relaxed_lower: np.ndarray
    relaxed_upper: np.ndarray
    keep: np.ndarray
    w0: np.ndarray | None
    scale: tuple[np.ndarray, np.ndarray]  # each row's tolerance units (lower, upper sides)
    start: np.ndarray  # the previous level's point: w = 0, slacks bringing soft rows inside


def _normalized_level(
    P: np.ndarray,
    r: np.ndarray,
    B: np.ndarray,
    delta: np.ndarray,
    w: np.ndarray,
    hard: _Rows,
    soft: _Rows,
    relaxation: float,
) -> tuple[_LevelQP, np.ndarray]:
    """``(level, w)``: a level's least squares ``‖P w − r‖`` under the hard rows and its soft
    rows (slack variables v appended to w, one per soft row, and to ``w``), its rows in the
    basis B about δ, normalized (conditioning; first-order and infeasibility-detecting
    solvers need it) without those the level cannot change (e.g. joint bounds of joints
    already fixed above), and their bounds relaxed by ``relaxation·(1 + |bound|)`` for the
    backends (relative to the original bound: a friction row's bound is 0 whatever the
    current force), so that the previous level's point is strictly feasible despite their
    tolerances."""
    r_dim = B.shape[1]
    CB = hard.C @ B
    Cx = hard.C @ delta
    lo = hard.lower - Cx
    up = hard.upper - Cx
    bound_lo, bound_up = hard.lower, hard.upper
    ns = soft.size
    if ns:  # the slack variables v, one per soft row
        Gx = soft.C @ delta
        CB = np.block([[CB, np.zeros((CB.shape[0], ns))], [soft.C @ B, np.eye(ns)]])
        lo = np.concatenate([lo, soft.lower - Gx])
        up = np.concatenate([up, soft.upper - Gx])
        bound_lo = np.concatenate([bound_lo, soft.lower])
        bound_up = np.concatenate([bound_up, soft.upper])
        P = np.block([[P, np.zeros((P.shape[0], ns))], [np.zeros((ns, r_dim)), np.eye(ns)]])
        r = np.concatenate([r, np.zeros(ns)])
        w = np.concatenate([w, np.zeros(ns)])
    norms = np.sqrt(np.einsum("ij,ij->i", CB, CB))
    keep = norms > 1e-10 * max(1.0, float(norms.max(initial=0.0)))
    inv = 1.0 / norms[keep]
    CBn = CB[keep] * inv[:, None]
    lo_k, up_k = lo[keep] * inv, up[keep] * inv
    with np.errstate(invalid="ignore"):
        lon = lo_k - relaxation * (1.0 + np.abs(bound_lo[keep])) * inv
        upn = up_k + relaxation * (1.0 + np.abs(bound_up[keep])) * inv
    scale = (
        (1.0 + np.abs(bound_lo[keep])) * inv,
        (1.0 + np.abs(bound_up[keep])) * inv,
    )
    start = np.zeros(P.shape[1])
    if ns:
        start[r_dim:] = np.clip(0.0, soft.lower - Gx, soft.upper - Gx)
    level = _LevelQP(P, r, None, None, CBn, lo_k, up_k, lon, upn, keep, None, scale, start)
    return level, w


def _pulled_back(level: _LevelQP, w: np.ndarray, tol: float) -> tuple[np.ndarray, float]:
    """``(w', over)``: ``w`` when the level's rows hold there within ``tol`` (in their
    tolerance units, :attr:`_LevelQP.scale`), else the farthest point from the level's
    feasible start toward ``w`` where they hold (a ratio test), with the largest violation
    ``over`` at ``w`` (0 when none)."""
    s0 = level.start
    y, y0 = level.C @ w, level.C @ s0
    lo_s, up_s = level.scale
    with np.errstate(invalid="ignore"):
        up = level.upper + tol * up_s
        lo = level.lower - tol * lo_s
        over = np.fmax(np.fmax.reduce((y - up) / up_s, initial=0.0), 0.0)
        over = max(over, float(np.fmax.reduce((lo - y) / lo_s, initial=0.0)))
        if over <= 0.0:
            return w, 0.0
        dy = y - y0
        t = 1.0
        hi = dy > 0.0
        if hi.any():
            t = min(t, float(np.fmin.reduce((up[hi] - y0[hi]) / dy[hi], initial=1.0)))
        low = dy < 0.0
        if low.any():
            t = min(t, float(np.fmin.reduce((lo[low] - y0[low]) / dy[low], initial=1.0)))
    return s0 + max(t, 0.0) * (w - s0), float(over)


class _Rows:
    """Two-sided rows ``l ≤ C δ ≤ u`` in δ (the cascade's hard rows, a level's soft rows)."""

    def __init__(self, C: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        self.C, self.lower, self.upper = C, lower, upper

    @classmethod
    def none(cls, n: int) -> _Rows:
        return cls(np.zeros((0, n)), np.zeros(0), np.zeros(0))

    @property
    def size(self) -> int:
        return self.C.shape[0]

    def violation(self, delta: np.ndarray) -> float:
        """Largest violation at δ scaled by ``1 + |bound|`` (as
        :meth:`hqp.inequalities.Inequalities.violation`; 0 without rows)."""
        if not self.size:
            return 0.0
        y = self.C @ delta
        with np.errstate(invalid="ignore"):
            over = (y - self.upper) / (1.0 + np.abs(self.upper))
            under = (self.lower - y) / (1.0 + np.abs(self.lower))
        return float(np.fmax(np.fmax.reduce(over), np.fmax.reduce(under)))

    def widened(self, delta: np.ndarray) -> _Rows:
        """The same rows with each interval widened to the value it reaches at δ: a solved
        level's soft rows, kept for the levels below (Escande et al. 2014)."""
        if not self.size:
            return self
        y = self.C @ delta
        return _Rows(self.C, np.minimum(self.lower, y), np.maximum(self.upper, y))

    def joined(self, other: _Rows) -> _Rows:
        """These rows and ``other``'s."""
        if not other.size:
            return self
        return _Rows(
            np.vstack([self.C, other.C]),
            np.concatenate([self.lower, other.lower]),
            np.concatenate([self.upper, other.upper]),
        )
