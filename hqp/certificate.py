"""Is a point the lexicographic optimum? The KKT conditions of every level, checked.

A point ``δ`` of a step's reduced hierarchy (:class:`hqp.hierarchy.Reduced`) is its
lexicographic optimum when it satisfies the hard rows and, for each level ``k`` in order, it
minimizes the level's objective over the optimal set of the levels above: the problem

    min ½‖R_k δ − t_k‖² + ½‖v_k‖²   s.t.  R_j δ = R_j δ*  (j < k),
                                          the hard rows, the soft rows of the levels above
                                          in their intervals widened to their values at δ*,

(Escande, Mansard, Wieber, "Hierarchical quadratic programming", IJRR 2014, §III–IV: the
multipliers of a level are those of this problem). The problem is convex, so ``δ`` solves it
exactly when its KKT conditions hold: the level's gradient ``g_k = R_kᵀ(R_k δ − t_k) + G_kᵀ e_k``
(``e_k`` the soft rows' signed excess) is balanced, in the null space ``N_k`` of the levels
above, by the rows active at ``δ`` with multipliers of the right sign,

    min_{λ ≥ 0} ‖N_kᵀ (g_k + A λ)‖ = 0,   A = the active rows, each signed by its bound,

a non-negative least squares (Lawson, Hanson, *Solving Least Squares Problems*, ch. 23; it
also settles degenerate vertices, where more rows are active than the space has dimensions).
The residual is compared with the rounding of its own terms (``κ·ε``, see :func:`certify`).

A certificate is what makes a solver's answer trustworthy whatever its tolerances: the
one-call solver (:mod:`hqp.hidaqp`) meets its levels only up to its soft weights, and a
polished point (:meth:`hqp.hierarchy.Reduced.polish`) is exact only on the right active
set. A level that fails names the reason (:data:`REASONS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit

from .active_set import AGREEMENT, nnls
from .hierarchy import Reduced
from .kernels import fro

_EPS = float(np.finfo(float).eps)

# Why a point is not certified (LevelCertificate.reason; code can test these words).
NOT_STATIONARY = "not optimal"  # the level could still descend along its free directions
INFEASIBLE = "infeasible"  # a hard row is violated beyond the feasibility tolerance
# Optimal only if rows a hair from their bound (within weak_tol) count as active: their
# multipliers pin the levels below, which another solver may read very differently.
DEGENERATE = "degenerate"
# Not certified, and the test could not be sharper: its rounding (huge multipliers on nearly
# opposite rows, or their rows' κ) exceeds AGREEMENT of the level's gradient, so it cannot
# tell the optimum from a point off it.
ILL_CONDITIONED = "ill-conditioned"
REASONS = (NOT_STATIONARY, INFEASIBLE, DEGENERATE, ILL_CONDITIONED)
# Certified, but the optimum is ill-determined: the levels below may read it differently in
# another solver's rounding (LevelCertificate.warning, with certify(..., conditioning=True)).
NEAR_RANK_CHANGE = "near a rank change"  # a singular value of the level on its active face
# is within a factor MARGIN of the level's rank threshold: whether it counts is rounding
WEAKLY_ACTIVE = "weakly active rows"  # a row carries a multiplier indistinguishable from 0:
# whether it stays at its bound (and pins the levels below) is rounding
WARNINGS = (NEAR_RANK_CHANGE, WEAKLY_ACTIVE)
MARGIN = 10.0  # as the closed form's rank certificate (hqp.kernels)


@dataclass(frozen=True)
class LevelCertificate:
    """The KKT test of one level: ``residual`` of the non-negative least squares (units of
    the level's gradient), the ``tolerance`` it is held to, the ``reason`` it fails (empty
    when certified, :data:`REASONS`) and, for a certified level whose conditioning was
    asked for, a ``warning`` (:data:`WARNINGS`) with its ``detail``."""

    level: int
    residual: float
    tolerance: float
    reason: str = ""
    warning: str = ""
    detail: str = ""
    kappa: float = 1.0  # conditioning of its optimum (with conditioning=True), see below

    @property
    def ok(self) -> bool:
        return not self.reason

    @property
    def determined(self) -> bool:
        """Certified and well-conditioned: another exact solver gives the same point."""
        return not (self.reason or self.warning)


@dataclass
class Certificate:
    """A point's certificate: one :class:`LevelCertificate` per level with rows, and the
    hard rows' largest relative violation."""

    levels: list[LevelCertificate] = field(default_factory=list)
    violation: float = 0.0
    feasibility_tol: float = 0.0

    @property
    def ok(self) -> bool:
        return self.violation <= self.feasibility_tol and all(c.ok for c in self.levels)

    @property
    def first_failure(self) -> LevelCertificate | None:
        """The highest level not certified (an infeasible point fails at level 0)."""
        if self.violation > self.feasibility_tol:
            return LevelCertificate(-1, self.violation, self.feasibility_tol, INFEASIBLE)
        return next((c for c in self.levels if not c.ok), None)

    @property
    def determined(self) -> bool:
        """Certified, and no level ill-conditioned (when the conditioning was asked for)."""
        return self.ok and all(c.determined for c in self.levels)

    @property
    def kappa(self) -> float:
        """The largest condition number of a level (1 without conditioning)."""
        return max((c.kappa for c in self.levels), default=1.0)

    @property
    def first_warning(self) -> LevelCertificate | None:
        """The highest certified level whose optimum is ill-determined."""
        return next((c for c in self.levels if c.warning), None)

    def describe(self) -> str:
        """One line: ``"exact"`` or which level fails and by how much."""
        bad = self.first_failure
        if bad is None:
            warn = self.first_warning
            if warn is not None:
                return f"exact, but level {warn.level} {warn.warning} ({warn.detail})"
            return "exact (KKT certified)"
        if bad.level < 0:
            return f"{INFEASIBLE}: a hard row violated by {bad.residual:.2g} (relative)"
        return (
            f"level {bad.level} {bad.reason}: KKT residual {bad.residual:.2g} > {bad.tolerance:.2g}"
        )


def certify(
    red: Reduced,
    delta: np.ndarray,
    *,
    feasibility_tol: float,
    active_tol: float = 1e-9,
    weak_tol: float = 1e-6,
    levels: int | None = None,
    conditioning: bool = False,
) -> Certificate:
    """The certificate of ``delta`` (see the module docstring).

    Args:
        red: The reduced hierarchy.
        delta: The point.
        feasibility_tol: Hard rows may exceed their bounds by this (relative).
        active_tol: Rows within ``active_tol·(1 + |bound|)`` of a bound are active.
        weak_tol: A level that fails with the active rows is tried again with the rows
            within ``weak_tol·(1 + |bound|)``: when it holds then, the point is optimal but
            for rows that carry a multiplier a hair from their bound (:data:`DEGENERATE`:
            at such a point the levels below may differ between solvers by far more than
            the hair).
        levels: Only the first ``levels`` levels (default: all).
        conditioning: Also say, for each certified level, whether its optimum is
            ill-determined (:data:`WARNINGS`; an SVD per level: reports, not the control
            path).

    The residual of a level is held to ``10·n·ε`` times the size of what it cancels: the
    terms of ``N_kᵀ g_k`` and ``N_kᵀ A λ`` (rounding in the products) and the gradient's own
    rounding, ``‖R_k‖ (‖R_k‖‖δ‖ + ‖t_k‖)``, times the conditioning ``κ`` of the rows that
    carry the multipliers when that is what decides (the point was solved on them). The
    tolerance never exceeds :data:`AGREEMENT` times the level's gradient scale,
    ``‖N_kᵀ g_k‖ + ‖R_k‖(‖R_k‖‖δ‖ + ‖t_k‖)``: a level that fails only by that cap is
    :data:`ILL_CONDITIONED` — multipliers of 10¹³ on nearly opposite rows of a wrench cone
    cancel any residual within their own rounding, so such a point proves nothing.
    """
    ineq, soft = red.ineq, red.soft_stack
    count = len(red.ranks) if levels is None else levels
    found, residual, tol, status, viol, Q, A, strict, start, grads, fixed = _certify(
        np.ascontiguousarray(ineq.C),
        ineq.lower,
        ineq.upper,
        np.ascontiguousarray(delta, dtype=float),
        np.ascontiguousarray(red.rows),
        red.targets,
        np.asarray(red.offsets, dtype=np.int64),
        np.asarray(red.ranks, dtype=np.int64),
        np.asarray(red.thresholds, dtype=float),
        np.ascontiguousarray(soft.C),
        soft.lower,
        soft.upper,
        np.asarray(soft.offsets, dtype=np.int64),
        np.asarray(soft.counts, dtype=np.int64),
        count,
        active_tol,
        weak_tol,
    )
    out = Certificate(violation=float(viol), feasibility_tol=feasibility_tol)
    for i, k in enumerate(found):
        reason = ("", DEGENERATE, NOT_STATIONARY, ILL_CONDITIONED)[status[i]]
        level = LevelCertificate(int(k), float(residual[i]), float(tol[i]), reason)
        R = red.level_rows(int(k))
        if conditioning and level.ok and R.shape[0]:
            N = Q[:, fixed[i] :]
            active = A[:, strict & (start <= i)]
            threshold = float(red.thresholds[k])
            level = _conditioning(level, R @ N, N.T @ active, threshold, grads[i], N)
        out.levels.append(level)
    return out


@njit(cache=True, error_model="numpy")
def _certify(
    C,
    lower,
    upper,
    delta,
    rows,
    targets,
    offsets,
    ranks,
    thresholds,
    G,
    g_lo,
    g_up,
    b_offsets,
    b_counts,
    count,
    active_tol,
    weak_tol,
):
    """The arrays of :func:`certify` (compiled): for each level with rows (``found``), its
    KKT residual, tolerance and status (0 certified, 1 degenerate, 2 not optimal); the hard
    rows' violation; and what the conditioning needs (``Q``, the signed active columns with
    whether each is strict and the first level it binds, the gradients, each level's
    ``fixed`` columns of ``Q``)."""
    n = delta.shape[0]
    y = C @ delta
    viol = 0.0
    for i in range(y.shape[0]):
        viol = max(viol, (y[i] - upper[i]) / (1.0 + abs(upper[i])))
        viol = max(viol, (lower[i] - y[i]) / (1.0 + abs(lower[i])))
    nd = math.sqrt(np.sum(delta**2))
    # The active rows as signed columns, each with the first level it binds: level 0's
    # from the first level on, a level's soft rows (in their widened intervals) below it.
    cols, strict, start = _columns(C, y, lower, upper, active_tol, weak_tol, 0)
    L = 0
    for k in range(count):
        if ranks[k] > 0 or b_counts[k] > 0:
            L += 1
    found = np.zeros(L, dtype=np.int64)
    grads = np.zeros((L, n))
    g_err = np.zeros(L)
    fixed = np.zeros(L, dtype=np.int64)
    total = 0
    i = 0
    for k in range(count):
        r0, rk = offsets[k], ranks[k]
        b0, bk = b_offsets[k], b_counts[k]
        if rk > 0 or bk > 0:
            R = rows[r0 : r0 + rk]
            t = targets[r0 : r0 + rk]
            g = R.T @ (R @ delta - t)
            Rn = fro(R)
            err = Rn * (Rn * nd + fro(t))
            if bk > 0:
                Gk = G[b0 : b0 + bk]
                z = Gk @ delta
                e = np.maximum(z - g_up[b0 : b0 + bk], 0.0) - np.maximum(
                    g_lo[b0 : b0 + bk] - z, 0.0
                )
                g = g + Gk.T @ e
                Gn = fro(Gk)
                err += Gn * (Gn * nd + fro(e))
                lo_w = np.minimum(g_lo[b0 : b0 + bk], z)
                up_w = np.maximum(g_up[b0 : b0 + bk], z)
                c2, s2, f2 = _columns(Gk, z, lo_w, up_w, active_tol, weak_tol, i + 1)
                cols = np.hstack((cols, c2))
                strict = np.concatenate((strict, s2))
                start = np.concatenate((start, f2))
            found[i] = k
            grads[i] = g
            g_err[i] = err
            fixed[i] = total
            i += 1
        total += rk
    rows_t = np.zeros((n, total))
    c = 0
    for k in range(count):
        for j in range(ranks[k]):
            rows_t[:, c] = rows[offsets[k] + j]
            c += 1
    # One QR of the stacked reduced rows gives every level's null space above: the rows of
    # the levels are independent of one another (hqp.hierarchy.reduce).
    Q = _complete_q(rows_t) if total else np.eye(n)
    lvl_thr = np.zeros(L)
    lvl_rank = np.zeros(L, dtype=np.int64)
    for j in range(L):
        lvl_thr[j] = thresholds[found[j]]
        lvl_rank[j] = ranks[found[j]]
    residual, tol, ill = _kkt(
        Q, cols, strict, start, grads, fixed, g_err, rows_t, lvl_thr, lvl_rank
    )
    status = np.zeros(L, dtype=np.int64)
    QA = Q.T @ cols
    for j in range(L):
        if residual[j] <= tol[j]:
            continue
        status[j] = 3 if ill[j] else 2
        # Degenerate: it holds with the rows a hair from their bound as well.
        m = 0
        weak = False
        for q in range(cols.shape[1]):
            if start[q] <= j:
                m += 1
                weak = weak or not strict[q]
        if not weak:
            continue
        f = fixed[j]
        An = np.empty((n - f, m))
        c = 0
        for q in range(cols.shape[1]):
            if start[q] <= j:
                An[:, c] = QA[f:, q]
                c += 1
        gn = np.ascontiguousarray((Q.T @ grads[j])[f:])
        lam, res = nnls(An, -gn)
        cancel = 0.0
        for q in range(m):
            cancel += lam[q] * math.sqrt(np.sum(An[:, q] ** 2))
        if res <= max(tol[j], 10.0 * (n - f) * _EPS * (fro(gn) + cancel)):
            status[j] = 1
    return found, residual, tol, status, viol, Q, cols, strict, start, grads, fixed


@njit(cache=True, error_model="numpy")
def _columns(C, y, lower, upper, active_tol, weak_tol, first):
    """``(columns, strict, first_level)`` of the rows of ``C`` at a bound at values ``y``
    (within ``weak_tol``, relative): each signed by its bound — an upper bound's normal, a
    lower bound's negated, both for an equality row — which are within ``active_tol``, and
    the index (among the certified levels) of the first level they bind."""
    m, n = C.shape
    k = 0
    for i in range(m):
        if (upper[i] - y[i]) / (1.0 + abs(upper[i])) <= weak_tol:
            k += 1
        if (y[i] - lower[i]) / (1.0 + abs(lower[i])) <= weak_tol:
            k += 1
    cols = np.empty((n, k))
    strict = np.zeros(k, dtype=np.bool_)
    c = 0
    for i in range(m):
        gap = (upper[i] - y[i]) / (1.0 + abs(upper[i]))
        if gap <= weak_tol:
            cols[:, c] = C[i]
            strict[c] = gap <= active_tol
            c += 1
        gap = (y[i] - lower[i]) / (1.0 + abs(lower[i]))
        if gap <= weak_tol:
            cols[:, c] = -C[i]
            strict[c] = gap <= active_tol
            c += 1
    return cols, strict, np.full(k, first, dtype=np.int64)


@njit(cache=True, error_model="numpy")
def _complete_q(M):
    """An orthonormal basis ``Q`` (n × n) whose first columns span those of ``M`` (n × r,
    full column rank), in order: the Householder QR of ``[M, I]``."""
    n, r = M.shape
    X = np.empty((n, r + n))
    X[:, :r] = M
    X[:, r:] = np.eye(n)
    Q, _ = np.linalg.qr(X)
    return np.ascontiguousarray(Q[:, :n])


@njit(cache=True, error_model="numpy")
def _kkt(Q, A, strict, start, grads, fixed, g_err, rows_t, thresholds, ranks):
    """The residual ``min_{λ ≥ 0} ‖N_kᵀ(g_k + A_k λ)‖`` of each level (``N_k`` the columns of
    ``Q`` from ``fixed[k]`` on, ``A_k`` the strict columns binding it) and its tolerance
    (see :func:`certify`), and whether it fails with multipliers' rows conditioned beyond
    what the test can certify (``ill``). Where it fails, the residual is taken again without its part
    along the directions of the active face (the null space of the rows that carry a
    multiplier) where the level's own rows (``rows_t``' columns from ``fixed[k]``, its
    ``ranks[k]``) are at or below its rank threshold: the solvers leave those directions
    to the levels below, so the level has no say along them."""
    L = grads.shape[0]
    QA = Q.T @ A
    residual = np.zeros(L)
    tol = np.zeros(L)
    ill = np.zeros(L, dtype=np.bool_)
    for i in range(L):
        f = fixed[i]
        gn = np.ascontiguousarray((Q.T @ grads[i])[f:])
        dim = gn.shape[0]
        if dim == 0:
            continue
        m = 0
        for j in range(A.shape[1]):
            if strict[j] and start[j] <= i:
                m += 1
        An = np.empty((dim, m))
        c = 0
        for j in range(A.shape[1]):
            if strict[j] and start[j] <= i:
                An[:, c] = QA[f:, j]
                c += 1
        lam, res = nnls(An, -gn)
        cancel = 0.0
        k = 0
        for j in range(m):
            if lam[j] > 0.0:
                cancel += lam[j] * np.sqrt(np.sum(An[:, j] ** 2))
                k += 1
        unit = 10.0 * dim * _EPS
        gnorm = np.sqrt(np.sum(gn**2))
        t = unit * (gnorm + cancel + g_err[i])
        if res > t and k:  # the multipliers' rows decide: their conditioning scales it
            used = np.empty((dim, k))
            c = 0
            for j in range(m):
                if lam[j] > 0.0:
                    used[:, c] = An[:, j]
                    c += 1
            S = np.linalg.svd(used)[1]
            kappa = S[0] / S[-1] if S[-1] > 0.0 else 1.0 / _EPS
            t *= kappa
        loose = t
        t = min(t, AGREEMENT * (gnorm + g_err[i]))
        if res > t and ranks[i] > 0 and thresholds[i] > 0.0:
            N = np.ascontiguousarray(Q[:, f:])
            R_t = np.ascontiguousarray(rows_t[:, f : f + ranks[i]])
            res = _visible(gn, An, lam, N, R_t, thresholds[i])
        residual[i] = res
        tol[i] = t
        ill[i] = t < res <= loose
    return residual, tol, ill


@njit(cache=True, error_model="numpy")
def _visible(gn, An, lam, N, level_rows_t, threshold):
    """The stationarity residual ``gn + An λ`` without its part along the directions of the
    active face where the level's rows (in ``N``'s coordinates) are below ``threshold``."""
    rho = gn + An @ lam
    dim = gn.shape[0]
    k = 0
    for j in range(lam.shape[0]):
        if lam[j] > 0.0:
            k += 1
    if k:
        used = np.empty((k, dim))
        c = 0
        for j in range(lam.shape[0]):
            if lam[j] > 0.0:
                used[c] = An[:, j]
                c += 1
        _, S, Vt = np.linalg.svd(used)
        rank = 0
        for v in S:
            if v > _EPS * S[0] * k:
                rank += 1
        face = np.ascontiguousarray(Vt[rank:].T)
    else:
        face = np.eye(dim)
    if face.shape[1] == 0:
        return np.sqrt(np.sum(rho**2))
    RN = np.ascontiguousarray(level_rows_t.T) @ N @ face  # the level's rows on the face
    _, S, Vt = np.linalg.svd(RN)
    kept = 0
    for v in S:
        if v > threshold:
            kept += 1
    flat = face @ np.ascontiguousarray(Vt[kept:].T)
    rho = rho - flat @ (flat.T @ rho)
    return np.sqrt(np.sum(rho**2))


def warm_up() -> None:
    """Load (or compile) the compiled parts once, before the first control step."""
    rng = np.random.default_rng(0)
    n = 5
    C = np.vstack([np.eye(n), -np.eye(n)])
    rows = rng.standard_normal((3, n))
    G = rng.standard_normal((1, n))
    for delta in (np.zeros(n), np.full(n, 0.1)):  # inside, and on the bounds (KKT fails)
        _certify(
            C,
            np.full(2 * n, -0.1),
            np.full(2 * n, 0.1),
            delta,
            rows,
            np.zeros(3),
            np.array([0, 2, 3], dtype=np.int64),
            np.array([2, 1], dtype=np.int64),
            np.array([1e-9, 1e-9]),
            G,
            np.full(1, -1.0),
            np.full(1, -0.5),
            np.array([0, 1, 1], dtype=np.int64),
            np.array([1, 0], dtype=np.int64),
            2,
            1e-9,
            1e-6,
        )


def _conditioning(level, RN, An, threshold, g, N):
    """``level`` with its condition number and a warning when its optimum is ill-determined
    (:data:`WARNINGS`): from the rows that carry its multipliers (``An``, in the level's null
    space ``N`` above), and its own rows' singular values (``RN``) on the face they leave."""
    gn = N.T @ g
    lam = (
        nnls(np.ascontiguousarray(An), np.ascontiguousarray(-gn))[0] if An.shape[1] else np.zeros(0)
    )
    used = An[:, lam > 0]
    face = np.eye(len(gn))
    kappa = 1.0
    if used.shape[1]:
        _, S, Vt = np.linalg.svd(used.T)
        kappa = float(S[0] / S[-1]) if S[-1] > 0 else 1.0 / _EPS
        # A multiplier that small is rounding of the largest one, through κ of its rows.
        floor = 10.0 * len(gn) * _EPS * kappa * float(lam.max())
        weak = int(np.count_nonzero((lam > 0) & (lam <= floor)))
        if weak:
            detail = f"{weak} multiplier(s) ≤ {floor:.2g}, the largest {lam.max():.3g}"
            return replace(level, warning=WEAKLY_ACTIVE, detail=detail, kappa=kappa)
        face = Vt[int(np.count_nonzero(_EPS * S[0] * used.shape[0] < S)) :].T
    if not face.shape[1]:
        return replace(level, kappa=kappa)
    S = np.linalg.svd(RN @ face, compute_uv=False)
    kept = S[threshold < S]
    if kept.size:
        kappa = max(kappa, float(kept[0] / kept[-1]))
    near = S[(threshold / MARGIN < S) & (threshold * MARGIN >= S)]
    if near.size:
        detail = f"singular value {near.min():.3g} on its active face, threshold {threshold:.3g}"
        return replace(level, warning=NEAR_RANK_CHANGE, detail=detail, kappa=kappa)
    return replace(level, kappa=kappa)
