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
from scipy.optimize import nnls

from .hierarchy import Reduced

_EPS = float(np.finfo(float).eps)

# Why a point is not certified (LevelCertificate.reason; code can test these words).
NOT_STATIONARY = "not optimal"  # the level could still descend along its free directions
INFEASIBLE = "infeasible"  # a hard row is violated beyond the feasibility tolerance
# Optimal only if rows a hair from their bound (within weak_tol) count as active: their
# multipliers pin the levels below, which another solver may read very differently.
DEGENERATE = "degenerate"
REASONS = (NOT_STATIONARY, INFEASIBLE, DEGENERATE)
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
    rounding, ``‖R_k‖ (‖R_k‖‖δ‖ + ‖t_k‖)``.
    """
    ineq = red.ineq
    y = ineq.C @ delta
    viol = _violation(y, ineq.lower, ineq.upper)
    out = Certificate(violation=viol, feasibility_tol=feasibility_tol)
    count = len(red.ranks) if levels is None else levels
    # One QR of the stacked reduced rows gives every level's null space above: the rows of
    # the levels are independent of one another (hqp.hierarchy.reduce).
    stacked = [red.level_rows(k) for k in range(count)]
    if sum(R.shape[0] for R in stacked):
        Q = np.linalg.qr(np.vstack(stacked).T, mode="complete")[0]
    else:
        Q = np.eye(red.n)
    rows = _Active(Q, active_tol, weak_tol)
    rows.add(ineq.C, y, ineq.lower, ineq.upper)
    fixed = 0
    nd = math.sqrt(float(delta @ delta))
    for k in range(count):
        R = stacked[k]
        G, lower, upper = red.level_bounds(k)
        if R.shape[0] or G.shape[0]:
            t = red.level_targets(k)
            threshold = float(red.thresholds[k])
            level = _level(k, R, t, G, lower, upper, delta, fixed, rows, nd, threshold)
            if conditioning and level.ok and R.shape[0]:
                level = _conditioning(
                    level, R @ rows.Q[:, fixed:], rows, fixed, threshold, R, delta, t
                )
            out.levels.append(level)
            if G.shape[0]:  # its soft rows bind the levels below, in their widened intervals
                z = G @ delta
                rows.add(G, z, np.minimum(lower, z), np.maximum(upper, z))
        fixed += int(red.ranks[k])
    return out


class _Active:
    """The rows at a bound (within ``weak_tol``) as columns signed by their bound — an
    upper bound's normal, a lower bound's negated, both for an equality row — in the
    coordinates ``Qᵀ`` of the levels' null spaces, and which of them are within
    ``active_tol``."""

    def __init__(self, Q: np.ndarray, active_tol: float, weak_tol: float) -> None:
        self.Q = Q
        self.active_tol, self.weak_tol = active_tol, weak_tol
        self.cols = np.zeros((Q.shape[1], 0))
        self.strict = np.zeros(0, dtype=bool)

    def add(self, C, y, lower, upper) -> None:
        """Rows ``C`` at values ``y`` with their bounds."""
        with np.errstate(invalid="ignore"):
            gap_up = (upper - y) / (1.0 + np.abs(upper))
            gap_lo = (y - lower) / (1.0 + np.abs(lower))
        up, lo = gap_up <= self.weak_tol, gap_lo <= self.weak_tol
        if not (up.any() or lo.any()):
            return
        signed = np.hstack([C[up].T, -C[lo].T])
        self.cols = np.hstack([self.cols, self.Q.T @ signed])
        strict = [gap_up[up] <= self.active_tol, gap_lo[lo] <= self.active_tol]
        self.strict = np.concatenate([self.strict, *strict])


def _level(k, R, t, G, lower, upper, delta, fixed, rows: _Active, nd, threshold):
    """The KKT test of level k (see :func:`certify`): its gradient in the null space of
    the levels above (the columns of ``Q`` from ``fixed`` on) against the active rows.
    A level whose rows, on the face the active rows leave, have singular values at or
    below its rank threshold (``rank_tol·‖A_k‖_F``, the closed form's) has no say along
    those directions — the solvers leave them to the levels below — so the part of the
    residual along them does not count (:func:`_visible`)."""
    g = R.T @ (R @ delta - t)
    g_err = _norm(R) * (_norm(R) * nd + _norm(t))
    if G.shape[0]:
        z = G @ delta
        e = np.maximum(z - upper, 0.0) - np.maximum(lower - z, 0.0)
        g = g + G.T @ e
        g_err += _norm(G) * (_norm(G) * nd + _norm(e))
    if fixed >= rows.Q.shape[1]:
        return LevelCertificate(k, 0.0, 0.0)
    gn = (rows.Q.T @ g)[fixed:]
    An = rows.cols[fixed:]
    residual, tol = _stationarity(gn, An[:, rows.strict], g_err)
    if residual > tol and R.shape[0] and threshold > 0:
        residual = _visible(gn, An[:, rows.strict], R @ rows.Q[:, fixed:], threshold)
    if residual <= tol:
        return LevelCertificate(k, residual, tol)
    if not rows.strict.all():
        weak, weak_tol = _stationarity(gn, An, g_err)
        if weak <= weak_tol:
            return LevelCertificate(k, residual, tol, DEGENERATE)
    return LevelCertificate(k, residual, tol, NOT_STATIONARY)


def _conditioning(level, RN, rows: _Active, fixed, threshold, R, delta, t):
    """``level`` with its condition number and a warning when its optimum is ill-determined
    (:data:`WARNINGS`): from the rows that carry its multipliers, and its own rows'
    singular values on the face they leave."""
    gn = RN.T @ (R @ delta - t)
    An = rows.cols[fixed:][:, rows.strict]
    lam = nnls(An, -gn, maxiter=max(50, 10 * An.shape[1]))[0] if An.shape[1] else np.zeros(0)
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


def _visible(gn, An, RN, threshold) -> float:
    """The stationarity residual without its part along the directions of the active face
    (the null space of the rows that carry a multiplier) where the level's rows ``RN`` are
    below ``threshold``."""
    lam, _ = nnls(An, -gn, maxiter=max(50, 10 * An.shape[1])) if An.shape[1] else (None, 0)
    rho = gn + (An @ lam if lam is not None else 0.0)
    used = An[:, lam > 0] if lam is not None else An[:, :0]
    if used.shape[1]:
        _, S, Vt = np.linalg.svd(used.T)
        face = Vt[int(np.count_nonzero(_EPS * S[0] * used.shape[0] < S)) :].T
    else:
        face = np.eye(len(gn))
    if not face.shape[1]:
        return _norm(rho)
    _, S, Vt = np.linalg.svd(RN @ face)
    flat = face @ Vt[int(np.count_nonzero(threshold < S)) :].T
    return _norm(rho - flat @ (flat.T @ rho))


def _stationarity(gn: np.ndarray, An: np.ndarray, g_err: float) -> tuple[float, float]:
    """``min_{λ ≥ 0} ‖gn + An λ‖`` and the rounding it is held to: ``10·n·ε`` times what
    it cancels, the gradient's rounding amplified by the conditioning ``κ`` of the rows
    that carry a multiplier (the point itself was solved on them: its error is ``κ·ε``)."""
    n = max(len(gn), 1)
    if not An.shape[1]:
        residual = _norm(gn)
        return residual, 10.0 * n * _EPS * (residual + g_err)
    lam, residual = nnls(An, -gn, maxiter=max(50, 10 * An.shape[1]))
    cancel = float(np.sqrt(np.einsum("ij,ij->j", An, An)) @ lam)
    tol = 10.0 * n * _EPS * (_norm(gn) + cancel + g_err)
    if residual > tol and np.any(lam > 0):  # only then is κ worth its SVD
        S = np.linalg.svd(An[:, lam > 0], compute_uv=False)
        kappa = float(S[0] / S[-1]) if S[-1] > 0 else 1.0 / _EPS
        tol = 10.0 * n * _EPS * kappa * (_norm(gn) + cancel + g_err)
    return float(residual), tol


def _violation(y, lower, upper) -> float:
    if not y.size:
        return 0.0
    with np.errstate(invalid="ignore"):
        over = (y - upper) / (1.0 + np.abs(upper))
        under = (lower - y) / (1.0 + np.abs(lower))
    return float(max(np.fmax.reduce(over), np.fmax.reduce(under), 0.0))


def _norm(A: np.ndarray) -> float:
    a = A.ravel()
    return math.sqrt(float(a @ a))
