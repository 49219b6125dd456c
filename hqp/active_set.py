"""Exact least squares under two-sided inequalities: a primal active-set method.

Solves ``min ½‖P w − r‖²`` s.t. ``l ≤ C w ≤ u`` from a feasible start (Nocedal, Wright,
*Numerical Optimization*, 2nd ed., Algorithm 16.3; for least-squares objectives Lawson,
Hanson, *Solving Least Squares Problems*, ch. 23, the LSI problem). A working set ``W`` of
rows held at a bound (linearly independent, as the method keeps them) defines the equality
problem ``min ‖P (w + p) − r‖`` s.t. ``C_W p = 0``; its minimum-norm step ``p`` — the Hessian
``PᵀP`` may be singular, the least-squares step always exists — is taken as far as the rows
outside ``W`` allow, and the row that stops it joins ``W``. At the minimizer on ``W`` the
multipliers of ``∇f + C_Wᵀ λ = 0`` decide: every sign right, the point is optimal (the
problem is convex: the KKT conditions are sufficient); else the row of the most wrong sign
leaves. Every iterate is feasible and the objective never increases; ties are broken by the
lowest row index (Bland's rule) so that degenerate vertices — friction facets and CoP rows
meeting — do not cycle.

The result is exact to rounding on the active set it certifies, whatever the tolerance of
the solver that suggested it. Tolerances follow from the conditioning of the matrices in
play (``κ·ε``); rows are expected in comparable units (the cascade normalizes them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

_EPS = float(np.finfo(float).eps)


@dataclass
class LSIResult:
    """The optimum ``w`` (None when not certified), the working set that certifies it
    (``rows`` and their ``sides``: +1 at the upper bound, −1 at the lower, 0 an equality
    row), ``iterations`` and ``status`` (``"optimal"``, ``"iteration limit"``,
    ``"infeasible start"``)."""

    w: np.ndarray | None
    rows: np.ndarray
    sides: np.ndarray
    iterations: int
    status: str

    @property
    def ok(self) -> bool:
        return self.w is not None


def solve_lsi(
    P: np.ndarray,
    r: np.ndarray,
    C: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    *,
    start: np.ndarray,
    target: np.ndarray | None = None,
    active: tuple[np.ndarray, np.ndarray] | None = None,
    scale: tuple[np.ndarray, np.ndarray] | None = None,
    snap: bool = False,
    rank_tol: float = 1e-9,
    feasibility_tol: float = 1e-9,
    max_iter: int | None = None,
) -> LSIResult:
    """The exact minimizer of ``½‖P w − r‖²`` s.t. ``lower ≤ C w ≤ upper``.

    Args:
        P, r: The least-squares rows (m × n) and targets.
        C, lower, upper: The inequality rows (normalized) and bounds (±inf allowed); a row
            with ``lower == upper`` is an equality.
        start: A feasible point, up to :data:`START_TOL` (relative, bounds scaled by
            ``1 + |bound|``); the first working set is the rows at a bound there (within
            ``feasibility_tol``), or ``active``.
        target: A point suggested by another solver (a QP backend's optimum, the one-call
            solver's): the first step goes toward it, so that a good suggestion takes few
            iterations.
        active: ``(at_upper, at_lower)`` masks of rows to hold first (e.g. those a QP
            backend found active at ``start``); each working row is moved onto its bound by
            the steps that follow.
        scale: ``(lower, upper)`` units of each row's tolerances (default ``1 + |bound|``;
            the cascade passes the original rows' ``1 + |bound|`` over their norms).
        snap: Move every working row exactly onto its bound (a start from another solver's
            point, feasible to its tolerance). Without it a working row within its tolerance
            stays where it is: a start that is exact for the levels above is not disturbed.
        rank_tol: Relative rank threshold of the equality subproblems (as the cascade's).
        feasibility_tol: Rows count as satisfied within ``feasibility_tol·scale``.
        max_iter: Iteration limit (default ``5·(n + rows) + 10``).
    """
    n = P.shape[1]
    m = C.shape[0]
    max_iter = 5 * (n + m) + 10 if max_iter is None else max_iter
    w = np.array(start, dtype=float)
    y = C @ w
    fin_up, fin_lo = np.isfinite(upper), np.isfinite(lower)
    if scale is None:
        scale = (
            1.0 + np.abs(np.where(fin_lo, lower, 0.0)),
            1.0 + np.abs(np.where(fin_up, upper, 0.0)),
        )
    tol_lo, tol_up = feasibility_tol * scale[0], feasibility_tol * scale[1]
    with np.errstate(invalid="ignore"):
        over = fin_up & (y > upper + START_TOL * scale[1])
        under = fin_lo & (y < lower - START_TOL * scale[0])
        if over.any() or under.any():
            return LSIResult(None, np.zeros(0, int), np.zeros(0), 0, "infeasible start")
        if active is None:
            at_up = fin_up & (y >= upper - tol_up)
            at_lo = fin_lo & (y <= lower + tol_lo) & ~at_up
        else:
            at_up = fin_up & (active[0] | (y > upper))
            at_lo = fin_lo & (active[1] | (y < lower)) & ~at_up
    equal = lower == upper
    rows, sides = _first_working_set(C, at_up, at_lo, equal, rank_tol)
    bound = np.where(at_up, upper, np.where(at_lo, lower, 0.0))
    Pn = max(_fro(P), 1e-300)
    suggested = target is not None
    for it in range(1, max_iter + 1):
        N, correction = _working_space(C, rows, bound, w, rank_tol, tol_lo, tol_up, sides, snap)
        if suggested:  # toward the suggestion, in the working set's null space
            d = target - w - correction
            p = correction + (d if N is None else N @ (N.T @ d))
        else:
            p = correction + _eqp_step(P, r, w + correction, N, rank_tol * Pn)
        alpha, block = _ratio(C, lower, upper, w, p, rows, N, rank_tol, tol_lo, tol_up)
        if block == _DEPENDENT:
            return LSIResult(None, np.array(rows), np.array(sides), it, "degenerate start")
        w = w + alpha * p
        if block >= 0:
            side = 0.0 if equal[block] else (1.0 if C[block] @ p > 0 else -1.0)
            rows.append(block)
            sides.append(side)
            bound[block] = upper[block] if side >= 0 else lower[block]
            suggested = False
            continue
        if suggested:  # reached the suggestion: now minimize on its working set
            suggested = False
            continue
        # The minimizer on the working set: its multipliers decide.
        if not rows:
            return LSIResult(w, np.zeros(0, int), np.zeros(0), it, "optimal")
        drop = _wrong_sign(P, r, C, rows, sides, w)
        if drop >= 0 and _degenerate_optimum(P, r, C, lower, upper, w, tol_lo, tol_up):
            drop = -1
        if drop < 0:
            if _violated(C, lower, upper, w, tol_lo, tol_up):  # a dependent row moved out
                return LSIResult(None, np.array(rows), np.array(sides), it, "degenerate start")
            return LSIResult(w, np.array(rows), np.array(sides), it, "optimal")
        del rows[drop]
        del sides[drop]
    return LSIResult(None, np.array(rows), np.array(sides), max_iter, "iteration limit")


# A start may exceed a bound by this much (relative): a QP backend's point, feasible to its
# own tolerance; the working rows are then moved onto their bounds.
START_TOL = 1e-6


def _first_working_set(C, at_up, at_lo, equal, rank_tol) -> tuple[list[int], list[float]]:
    """The rows to hold first: the candidates in index order (Bland), each kept when it is
    independent of those kept before it (pivoted QR of their transposes in that order)."""
    cand = np.flatnonzero(at_up | at_lo)
    if not cand.size:
        return [], []
    R = np.linalg.qr(C[cand].T, mode="r")
    k = min(R.shape)
    diag = np.abs(np.diag(R[:k, :k])) if k else np.zeros(0)
    norms = np.sqrt(np.einsum("ij,ij->i", C[cand], C[cand]))
    # Row j of the candidates is independent of the earlier ones when its part outside
    # their span (|R_jj| of the unpivoted QR) is not negligible; a dependent row makes the
    # later |R_jj| meaningless, so stop at the first and add the rest one by one.
    rows: list[int] = []
    for j in range(cand.size):
        if (j < k and len(rows) == j and diag[j] > math.sqrt(rank_tol) * norms[j]) or (
            len(rows) < C.shape[1] and _independent(C, rows, int(cand[j]), rank_tol)
        ):
            rows.append(int(cand[j]))
    sides = [0.0 if equal[i] else (1.0 if at_up[i] else -1.0) for i in rows]
    return rows, sides


def _working_space(C, rows, bound, w, rank_tol, tol_lo, tol_up, sides, snap):
    """``(N, c)``: an orthonormal basis of ``null(C_W)`` (None without working rows) and the
    least-norm step ``c`` that moves the working rows onto their bounds — with ``snap``
    all of them, else those farther from them than their tolerance: a row within it stays
    where it is, so that a point exact for the levels above (a degenerate vertex of nearly
    dependent rows, where a correction of 1e-12 moves the others by κ times more) is not
    disturbed."""
    if not rows:
        return None, np.zeros_like(w)
    W = C[rows]
    U, S, Vt = np.linalg.svd(W, full_matrices=True)
    k = int(np.count_nonzero(rank_tol * max(S[0], 1e-300) < S)) if S.size else 0
    gap = bound[rows] - W @ w
    tol = np.where(np.asarray(sides) >= 0, tol_up[rows], tol_lo[rows])
    if not snap:
        gap[np.abs(gap) <= tol] = 0.0
    if not gap.any():
        return Vt[k:].T, np.zeros_like(w)
    c = Vt[:k].T @ ((U[:, :k].T @ gap) / S[:k])
    return Vt[k:].T, c


def _fro(A: np.ndarray) -> float:
    a = A.ravel()
    return math.sqrt(float(a @ a))


def _independent(C: np.ndarray, rows: list[int], i: int, rank_tol: float) -> bool:
    """Whether row i is independent of the rows already held (its part outside their span
    above ``rank_tol`` of its norm)."""
    c = C[i]
    if not rows:
        return _fro(c) > 0.0
    W = C[rows]
    coef, *_ = np.linalg.lstsq(W.T, c, rcond=None)
    return _fro(c - W.T @ coef) > math.sqrt(rank_tol) * _fro(c)


def _eqp_step(P, r, w, N, threshold) -> np.ndarray:
    """The minimum-norm step of ``min ‖P (w + p) − r‖`` over ``p ∈ range(N)``."""
    s = r - P @ w
    PN = P if N is None else P @ N
    if PN.size == 0:
        return np.zeros_like(w)
    U, S, Vt = np.linalg.svd(PN, full_matrices=False)
    k = int(np.count_nonzero(threshold < S))
    z = Vt[:k].T @ ((U[:, :k].T @ s) / S[:k])
    return z if N is None else N @ z


_DEPENDENT = -2  # _ratio: a row the working rows span would be pushed out


def _ratio(C, lower, upper, w, p, rows, N, rank_tol, tol_lo, tol_up) -> tuple[float, int]:
    """The longest step ``α ∈ [0, 1]`` along p that keeps the rows outside the working set
    feasible, and the first row (lowest index among ties) that stops it (−1: none). A row
    the working rows span (its part in ``N``, their null space, below ``√rank_tol``) meets
    its bound where they do — a degenerate vertex — and cannot join them: it only stops the
    step when the step would push it beyond its tolerance, then the start was not at a
    vertex the working set describes (:data:`_DEPENDENT`)."""
    cp = C @ p
    y = C @ w
    free = np.ones(C.shape[0], dtype=bool)
    free[rows] = False
    if N is not None:
        CN = C @ N
        spanned = free & (np.einsum("ij,ij->i", CN, CN) <= rank_tol * rank_tol)
        if spanned.any():
            z = y[spanned] + cp[spanned]
            noise = 10.0 * len(p) * _EPS * _fro(p)  # rounding in c·p: such a row has c·p = 0
            with np.errstate(invalid="ignore"):
                over = z > upper[spanned] + tol_up[spanned] + noise
                out = over | (z < lower[spanned] - tol_lo[spanned] - noise)
            if out.any():
                return 0.0, _DEPENDENT
        free &= ~spanned
        if not free.any():
            return 1.0, -1
    scale = _EPS * len(p) * max(_fro(p), 1e-300)  # C's rows are normalized: |c·p| ≤ ‖p‖
    with np.errstate(invalid="ignore", divide="ignore"):
        up = (cp > scale) & free & np.isfinite(upper)
        lo = (cp < -scale) & free & np.isfinite(lower)
        steps = np.full(C.shape[0], np.inf)
        steps[up] = np.maximum(upper[up] - y[up], 0.0) / cp[up]
        steps[lo] = np.maximum(y[lo] - lower[lo], 0.0) / -cp[lo]
    j = int(np.argmin(steps)) if steps.size else -1
    if j < 0 or steps[j] >= 1.0:
        return 1.0, -1
    return float(steps[j]), j


def _violated(C, lower, upper, w, tol_lo, tol_up) -> bool:
    y = C @ w
    with np.errstate(invalid="ignore"):
        return bool(np.any(y > upper + tol_up) or np.any(y < lower - tol_lo))


def _gradient_error(P, r, w) -> float:
    """Rounding in ``∇f = Pᵀ(P w − r)``: the residual is a difference of terms of size
    ``‖P‖‖w‖ + ‖r‖``."""
    Pn = _fro(P)
    return Pn * (Pn * _fro(w) + _fro(r))


def _degenerate_optimum(P, r, C, lower, upper, w, tol_lo, tol_up) -> bool:
    """Whether w is optimal with the multipliers of *all* the rows at a bound there, not only
    the working set's: at a degenerate vertex (more rows at their bounds than dimensions,
    friction facets and CoP rows meeting) the working set may be the wrong subset, and
    dropping its rows one at a time would cycle. The non-negative least squares
    ``min_{μ ≥ 0} ‖∇f + A μ‖`` (A: the active rows signed by their bound) settles it."""
    y = C @ w
    with np.errstate(invalid="ignore"):
        up = y >= upper - tol_up
        lo = y <= lower + tol_lo
    A = np.hstack([C[up].T, -C[lo].T])
    if not A.shape[1]:
        return False
    g = P.T @ (P @ w - r)
    mu, residual = nnls(A, -g, maxiter=max(50, 10 * A.shape[1]))
    cancel = float(np.sqrt(np.einsum("ij,ij->j", A, A)) @ mu)
    return residual <= 10.0 * len(w) * _EPS * (_fro(g) + cancel + _gradient_error(P, r, w))


def _wrong_sign(P, r, C, rows, sides, w) -> int:
    """Position in the working set of the row whose multiplier has the most wrong sign
    beyond rounding, or −1 when every sign is right: ``∇f + C_Wᵀ λ = 0`` with λ ≥ 0 at an
    upper bound, ≤ 0 at a lower one (free for an equality row)."""
    res = P @ w - r
    g = P.T @ res
    W = C[rows]
    U, S, Vt = np.linalg.svd(W.T, full_matrices=False)
    lam = -(Vt.T @ ((U.T @ g) / S))
    # Rounding in λ: κ(C_W)·ε·‖λ‖ from the factorization, and the gradient's own through
    # 1/σ_min(C_W).
    g_err = _gradient_error(P, r, w)
    tol = 10.0 * len(w) * _EPS * (S[0] / S[-1] * float(np.abs(lam).max()) + g_err / S[-1])
    wrong = np.asarray(sides) * lam < -tol
    if not wrong.any():
        return -1
    return int(np.argmax(np.where(wrong, -np.asarray(sides) * lam, -np.inf)))
