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
from numba import njit

from .kernels import fro

_EPS = float(np.finfo(float).eps)
# Relative agreement two exact solvers must reach (issues 23 and 29): no optimality test is
# looser than this fraction of the gradient it balances. Multipliers of 10¹³ on nearly
# opposite rows (a wrench cone's facets meeting) cancel any gradient within their own
# rounding; a test that let that rounding decide would call any point there optimal.
AGREEMENT = 1e-6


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
    status, w, rows, sides, iterations = _lsi(
        np.ascontiguousarray(P, dtype=float),
        np.ascontiguousarray(r, dtype=float),
        np.ascontiguousarray(C, dtype=float),
        np.ascontiguousarray(lower, dtype=float),
        np.ascontiguousarray(upper, dtype=float),
        w,
        np.zeros(n) if target is None else np.ascontiguousarray(target, dtype=float),
        target is not None,
        at_up,
        at_lo,
        np.ascontiguousarray(tol_lo, dtype=float),
        np.ascontiguousarray(tol_up, dtype=float),
        snap,
        rank_tol,
        max_iter,
    )
    return LSIResult(w if status == 0 else None, rows, sides, int(iterations), _STATUS[status])


_STATUS = ("optimal", "degenerate start", "iteration limit")


# A start may exceed a bound by this much (relative): a QP backend's point, feasible to its
# own tolerance; the working rows are then moved onto their bounds.
START_TOL = 1e-6


@njit(cache=True, error_model="numpy")
def _lsi(
    P,
    r,
    C,
    lower,
    upper,
    w,
    target,
    suggested,
    at_up,
    at_lo,
    tol_lo,
    tol_up,
    snap,
    rank_tol,
    max_iter,
):
    """The active-set loop of :func:`solve_lsi` (compiled). Returns ``(status, w, rows,
    sides, iterations)``, status 0 optimal, 1 degenerate start, 2 iteration limit."""
    n = P.shape[1]
    m = C.shape[0]
    equal = lower == upper
    held = np.zeros(n + 1, dtype=np.int64)  # the working rows, in the order they joined
    side = np.zeros(n + 1)
    count = _first_working_set(C, at_up, at_lo, equal, rank_tol, held, side)
    bound = np.zeros(m)
    for i in range(m):
        if at_up[i]:
            bound[i] = upper[i]
        elif at_lo[i]:
            bound[i] = lower[i]
    Pn = max(fro(P), 1e-300)
    for it in range(1, max_iter + 1):
        N, correction = _working_space(
            C, held, side, count, bound, w, rank_tol, tol_lo, tol_up, snap
        )
        if suggested:  # toward the suggestion, in the working set's null space
            d = target - w - correction
            p = correction + N @ (N.T @ d)
        else:
            p = correction + _eqp_step(P, r, w + correction, N, rank_tol * Pn)
        alpha, block = _ratio(C, lower, upper, w, p, held, count, N, rank_tol, tol_lo, tol_up)
        if block == _DEPENDENT:
            return 1, w, held[:count].copy(), side[:count].copy(), it
        w = w + alpha * p
        if block >= 0:
            s = 0.0
            if not equal[block]:
                s = 1.0 if C[block] @ p > 0.0 else -1.0
            if count < n + 1:
                held[count] = block
                side[count] = s
                count += 1
            bound[block] = upper[block] if s >= 0.0 else lower[block]
            suggested = False
            continue
        if suggested:  # reached the suggestion: now minimize on its working set
            suggested = False
            continue
        # The minimizer on the working set: its multipliers decide.
        if count == 0:
            return 0, w, held[:0].copy(), side[:0].copy(), it
        drop = _wrong_sign(P, r, C, held, side, count, w, 1.0)
        if drop >= 0 and _degenerate_optimum(P, r, C, lower, upper, w, tol_lo, tol_up):
            drop = -1
        elif drop < 0 and not _degenerate_optimum(P, r, C, lower, upper, w, tol_lo, tol_up):
            # No sign wrong beyond the rounding of working rows so ill-conditioned that it
            # hides real ones (multipliers of 10¹⁰ on nearly dependent rows), and the KKT
            # test with every active row fails: the most wrong sign leaves.
            drop = _wrong_sign(P, r, C, held, side, count, w, 0.0)
            if drop < 0:
                return 1, w, held[:count].copy(), side[:count].copy(), it
        if drop < 0:
            if _violated(C, lower, upper, w, tol_lo, tol_up):  # a dependent row moved out
                return 1, w, held[:count].copy(), side[:count].copy(), it
            return 0, w, held[:count].copy(), side[:count].copy(), it
        for j in range(drop, count - 1):
            held[j] = held[j + 1]
            side[j] = side[j + 1]
        count -= 1
    return 2, w, held[:count].copy(), side[:count].copy(), max_iter


@njit(cache=True, error_model="numpy")
def _first_working_set(C, at_up, at_lo, equal, rank_tol, held, side):
    """The rows to hold first: the candidates in index order (Bland), each kept when its
    part outside the span of those kept before it (Gram–Schmidt, twice) exceeds
    ``√rank_tol`` of its norm. Fills ``held``/``side``; returns their count."""
    n = C.shape[1]
    U = np.zeros((n, n))
    count = 0
    for i in range(C.shape[0]):
        if not (at_up[i] or at_lo[i]) or count >= n:
            continue
        c = C[i].copy()
        norm = fro(c)
        if norm == 0.0:
            continue
        for _ in range(2):
            for j in range(count):
                c -= (U[j] @ c) * U[j]
        rest = fro(c)
        if rest > math.sqrt(rank_tol) * norm:
            U[count] = c / rest
            held[count] = i
            side[count] = 0.0 if equal[i] else (1.0 if at_up[i] else -1.0)
            count += 1
    return count


@njit(cache=True, error_model="numpy")
def _working_space(C, held, side, count, bound, w, rank_tol, tol_lo, tol_up, snap):
    """``(N, c)``: an orthonormal basis of ``null(C_W)`` (the identity without working rows)
    and the least-norm step ``c`` that moves the working rows onto their bounds — with
    ``snap`` all of them, else those farther from them than their tolerance: a row within it
    stays where it is, so that a point exact for the levels above (a degenerate vertex of
    nearly dependent rows, where a correction of 1e-12 moves the others by κ times more) is
    not disturbed."""
    n = C.shape[1]
    if count == 0:
        return np.eye(n), np.zeros(n)
    W = np.empty((count, n))
    gap = np.empty(count)
    for j in range(count):
        W[j] = C[held[j]]
        gap[j] = bound[held[j]] - W[j] @ w
        tol = tol_up[held[j]] if side[j] >= 0.0 else tol_lo[held[j]]
        if not snap and abs(gap[j]) <= tol:
            gap[j] = 0.0
    U, S, Vt = np.linalg.svd(W)
    k = 0
    for v in S:
        if v > rank_tol * max(S[0], 1e-300):
            k += 1
    N = np.ascontiguousarray(Vt[k:].T)
    c = np.zeros(n)
    if np.any(gap != 0.0):
        c = np.ascontiguousarray(Vt[:k].T) @ ((np.ascontiguousarray(U[:, :k].T) @ gap) / S[:k])
    return N, c


@njit(cache=True, error_model="numpy")
def _eqp_step(P, r, w, N, threshold):
    """The minimum-norm step of ``min ‖P (w + p) − r‖`` over ``p ∈ range(N)``."""
    s = r - P @ w
    if N.shape[1] == 0 or P.shape[0] == 0:
        return np.zeros(w.shape[0])
    PN = P @ N
    U, S, Vt = np.linalg.svd(PN, full_matrices=False)
    k = 0
    for v in S:
        if v > threshold:
            k += 1
    z = np.ascontiguousarray(Vt[:k].T) @ ((np.ascontiguousarray(U[:, :k].T) @ s) / S[:k])
    return N @ z


_DEPENDENT = -2  # _ratio: a row the working rows span would be pushed out


@njit(cache=True, error_model="numpy")
def _ratio(C, lower, upper, w, p, held, count, N, rank_tol, tol_lo, tol_up):
    """The longest step ``α ∈ [0, 1]`` along p that keeps the rows outside the working set
    feasible, and the first row (lowest index among ties) that stops it (−1: none). A row
    the working rows span (its part in ``N``, their null space, below ``rank_tol``) meets
    its bound where they do — a degenerate vertex — and cannot join them: it only stops the
    step when the step would push it beyond its tolerance (and the rounding of ``c·p``),
    then the start was not at a vertex the working set describes (:data:`_DEPENDENT`)."""
    m = C.shape[0]
    cp = C @ p
    y = C @ w
    free = np.ones(m, dtype=np.bool_)
    for j in range(count):
        free[held[j]] = False
    pn = fro(p)
    noise = 10.0 * p.shape[0] * _EPS * pn  # rounding in c·p: a spanned row has c·p = 0
    if count and N.shape[1] < C.shape[1]:
        CN = C @ N
        for i in range(m):
            if free[i] and np.sum(CN[i] ** 2) <= rank_tol * rank_tol:
                z = y[i] + cp[i]
                if z > upper[i] + tol_up[i] + noise or z < lower[i] - tol_lo[i] - noise:
                    return 0.0, _DEPENDENT
                free[i] = False
    scale = _EPS * p.shape[0] * max(pn, 1e-300)  # C's rows are normalized: |c·p| ≤ ‖p‖
    best, block = 1.0, -1
    for i in range(m):
        if not free[i]:
            continue
        step = np.inf
        if cp[i] > scale and np.isfinite(upper[i]):
            step = max(upper[i] - y[i], 0.0) / cp[i]
        elif cp[i] < -scale and np.isfinite(lower[i]):
            step = max(y[i] - lower[i], 0.0) / -cp[i]
        if step < best:
            best, block = step, i
    return best, block


@njit(cache=True, error_model="numpy")
def _violated(C, lower, upper, w, tol_lo, tol_up):
    y = C @ w
    for i in range(y.shape[0]):
        if y[i] > upper[i] + tol_up[i] or y[i] < lower[i] - tol_lo[i]:
            return True
    return False


@njit(cache=True, error_model="numpy")
def _gradient_error(P, r, w):
    """Rounding in ``∇f = Pᵀ(P w − r)``: the residual is a difference of terms of size
    ``‖P‖‖w‖ + ‖r‖``."""
    Pn = fro(P)
    return Pn * (Pn * fro(w) + fro(r))


@njit(cache=True, error_model="numpy")
def _degenerate_optimum(P, r, C, lower, upper, w, tol_lo, tol_up):
    """Whether w is optimal with the multipliers of *all* the rows at a bound there, not only
    the working set's: at a degenerate vertex (more rows at their bounds than dimensions,
    friction facets and CoP rows meeting) the working set may be the wrong subset, and
    dropping its rows one at a time would cycle. The non-negative least squares
    ``min_{μ ≥ 0} ‖∇f + A μ‖`` (A: the active rows signed by their bound) settles it."""
    y = C @ w
    m, n = C.shape
    k = 0
    for i in range(m):
        if y[i] >= upper[i] - tol_up[i]:
            k += 1
        if y[i] <= lower[i] + tol_lo[i]:
            k += 1
    if k == 0:
        return False
    A = np.empty((n, k))
    c = 0
    for i in range(m):
        if y[i] >= upper[i] - tol_up[i]:
            A[:, c] = C[i]
            c += 1
        if y[i] <= lower[i] + tol_lo[i]:
            A[:, c] = -C[i]
            c += 1
    g = P.T @ (P @ w - r)
    mu, residual = nnls(A, -g)
    cancel = 0.0
    for j in range(k):
        cancel += mu[j] * math.sqrt(np.sum(A[:, j] ** 2))
    scale = fro(g) + _gradient_error(P, r, w)
    return residual <= min(10.0 * n * _EPS * (scale + cancel), AGREEMENT * scale)


@njit(cache=True, error_model="numpy")
def _wrong_sign(P, r, C, held, side, count, w, rounding):
    """Position in the working set of the row whose multiplier has the most wrong sign
    beyond ``rounding`` times its rounding, or −1 when every sign is right: ``∇f + C_Wᵀ λ =
    0`` with λ ≥ 0 at an upper bound, ≤ 0 at a lower one (free for an equality row)."""
    g = P.T @ (P @ w - r)
    n = C.shape[1]
    WT = np.empty((n, count))
    for j in range(count):
        WT[:, j] = C[held[j]]
    U, S, Vt = np.linalg.svd(WT, full_matrices=False)
    lam = -(np.ascontiguousarray(Vt.T) @ ((np.ascontiguousarray(U.T) @ g) / S))
    # Rounding in λ: κ(C_W)·ε·‖λ‖ from the factorization, and the gradient's own through
    # 1/σ_min(C_W).
    tol = 10.0 * n * _EPS * (S[0] / S[-1] * np.max(np.abs(lam)) + _gradient_error(P, r, w) / S[-1])
    tol *= rounding
    drop, worst = -1, 0.0
    for j in range(count):
        v = side[j] * lam[j]
        if v < -tol and -v > worst:
            drop, worst = j, -v
    return drop


@njit(cache=True, error_model="numpy")
def nnls(A, b):
    """``(x, ‖A x − b‖)`` of ``min ‖A x − b‖`` s.t. ``x ≥ 0`` (Lawson, Hanson, *Solving Least
    Squares Problems*, Algorithm NNLS, ch. 23), the passive subproblems by least squares."""
    m, n = A.shape
    x = np.zeros(n)
    if n == 0:
        return x, math.sqrt(np.sum(b**2))
    passive = np.zeros(n, dtype=np.bool_)
    scale = 0.0
    for v in A.ravel():
        scale = max(scale, abs(v))
    tol = 10.0 * max(m, n) * _EPS * scale * max(1.0, math.sqrt(np.sum(b**2)))
    w = A.T @ (b - A @ x)
    it = 0
    while it < 3 * n + 10:
        j = -1
        best = tol
        for i in range(n):
            if not passive[i] and w[i] > best:
                best = w[i]
                j = i
        if j < 0:
            break
        passive[j] = True
        while it < 3 * n + 10:
            it += 1
            idx = np.flatnonzero(passive)
            Ap = np.ascontiguousarray(A[:, idx])
            z = np.linalg.lstsq(Ap, b)[0]
            if np.all(z > 0.0):
                x[:] = 0.0
                x[idx] = z
                break
            alpha = np.inf
            for t in range(idx.size):
                if z[t] <= 0.0:
                    xi = x[idx[t]]
                    alpha = min(alpha, xi / (xi - z[t]) if xi - z[t] > 0.0 else 0.0)
            for t in range(idx.size):
                x[idx[t]] += alpha * (z[t] - x[idx[t]])
                if x[idx[t]] <= 0.0:
                    x[idx[t]] = 0.0
                    passive[idx[t]] = False
        w = A.T @ (b - A @ x)
    res = A @ x - b
    return x, math.sqrt(np.sum(res**2))


def warm_up() -> None:
    """Load (or compile) the compiled loop once, before the first control step."""
    rng = np.random.default_rng(0)
    P = rng.standard_normal((3, 4))
    C = np.vstack([np.eye(4), -np.eye(4)])
    lo, up = np.full(8, -0.1), np.full(8, 0.1)
    for target in (None, np.full(4, 0.05)):
        solve_lsi(P, rng.standard_normal(3) * 5, C, lo, up, start=np.zeros(4), target=target)
