"""The lexicographic solve: least squares with shrinking null-space bases, QPs where needed.

The hard equalities ``E x = e`` of level 0 are eliminated once: ``x = x₀ + B₀ w`` with ``B₀``
an orthonormal basis of ``null(E)`` (SVD). Level k then minimizes ``‖P w − r‖²`` with
``P = A_k B``, ``r = b_k − A_k x`` over the current basis ``B``, and its optimal set is kept
for the lower levels by moving to ``x ← x + B w*`` and shrinking ``B ← B V₀`` to the null
space of ``P`` (Escande, Mansard, Wieber, "Hierarchical quadratic programming", IJRR 2014;
fixing the achieved task values ``A_k x = A_k x*`` as in Kanoun et al., "Kinematic control of
redundant manipulators: generalizing the task-priority framework to inequality tasks",
IEEE T-RO 2011). Because every objective is strictly convex in ``A_k x``, the optimal set of a
level is exactly ``{x feasible : A_k x = A_k x*}``, so fixing the achieved values loses
nothing.

Inequalities ``l ≤ C x ≤ u`` only appear at level 0. Each level first tries its closed-form
least-squares step (pseudo-inverse with the rank threshold); when that point satisfies every
inequality it is optimal for the level (it is the unconstrained optimum and feasible), else
the level becomes a QP in ``w`` — no equality constraints, warm-started. Before any of this
the whole cascade is run in closed form (the *fast path*): when its final point satisfies
all inequalities it is the lexicographic optimum (each level reached its unconstrained
optimum) and no QP is solved. The final levels make the optimum unique, so both paths give
the same point (tested in ``tests/test_hqp.py``).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field

import numpy as np
from numpy.linalg import _umath_linalg
from scipy.linalg.lapack import dgeqp3 as _geqp3

from .constraints import Inequalities
from .levels import Level
from .solvers import Backend, QPResult


@dataclass
class LevelResult:
    """How one level was solved."""

    rank: int
    singular_values: np.ndarray
    threshold: float
    status: str
    iterations: int = 0
    time: float = 0.0
    method: str = "closed_form"
    x: np.ndarray | None = None  # the point after this level


@dataclass
class CascadeResult:
    x: np.ndarray
    levels: list[LevelResult]
    path: str  # "fast" (no QP), "cascade"
    failed_level: int | None = None  # index in the level list; -1: level 0 (constraints)
    failure_status: str = ""
    level0_rank: int = 0
    level0_residual: float = 0.0
    notes: list[str] = field(default_factory=list)


_DEBUG = bool(os.environ.get("HQP_DEBUG"))
_svd_f = _umath_linalg.svd_f  # full Vt
_svd_s = _umath_linalg.svd_s  # thin
_qr_r_raw = _umath_linalg.qr_r_raw
_qr_complete = _umath_linalg.qr_complete


def _debug(*args):
    if _DEBUG:
        print("hqp.cascade:", *args)


def _null_space(P: np.ndarray, threshold: float):
    """SVD of P: (U, S, Vt, rank) with the full Vt (null space) but only the thin U.

    NumPy's SVD kernels are called directly (what ``np.linalg.svd`` calls: bit-identical
    factors, without its wrapper's overhead, which dominates on these small matrices);
    ``np.linalg.svd`` itself (which raises ``LinAlgError``) only when they did not
    converge (NaN output)."""
    m, r = P.shape
    if _fro(P) <= threshold:
        return np.zeros((m, 0)), np.zeros(min(m, r)), np.eye(r), 0
    U, S, Vt = (_svd_f if m < r else _svd_s)(P, signature="d->ddd")
    if S.size and S[0] != S[0]:
        U, S, Vt = np.linalg.svd(P, full_matrices=m < r)
    rank = int(np.count_nonzero(threshold < S))
    return U, S, Vt, rank


def _fro(A: np.ndarray) -> float:
    """``np.linalg.norm(A)`` (Frobenius) without its dispatch overhead, same arithmetic."""
    a = A.ravel(order="K")
    return math.sqrt(a @ a)


def equality_basis(E: np.ndarray, e: np.ndarray, rank_tol: float):
    """Level 0's equalities eliminated: ``x = x₀ + B₀ w`` solves ``E x = e`` (least squares
    when inconsistent), ``B₀`` an orthonormal basis of ``null(E)``.

    Returns ``(x0, B0, rank, residual)``; ranks are decided by ``rank_tol · ‖E‖_F``.
    """
    nx = E.shape[1]
    if not E.shape[0]:
        return np.zeros(nx), np.eye(nx), 0, 0.0
    m = E.shape[0]
    scale = max(_fro(E), 1e-300)
    # Complete QR of Eᵀ (half the cost of an SVD); SVD only when E is rank deficient
    # (e.g. redundant contacts).
    if m < nx:
        # np.linalg.qr(E.T, mode="complete") through its two kernels (the same
        # Householder QR, bit-identical; the wrapper's overhead is most of its cost).
        a = E.T.astype(np.float64, copy=True)
        tau = _qr_r_raw(a, signature="d->d")
        Q = _qr_complete(a, tau, signature="dd->d")
        Rm = np.triu(a[:m])  # R[:m]
    else:
        Q, R = np.linalg.qr(E.T, mode="complete")
        Rm = R[:m]
    d = np.abs(np.diag(Rm))
    if m <= nx and d.min(initial=np.inf) > 1e3 * rank_tol * scale:
        rank = m
        x0 = Q[:, :m] @ np.linalg.solve(Rm.T, e)
        B0 = Q[:, m:]
    else:
        U, S, Vt, rank = _null_space(E, rank_tol * scale)
        x0 = Vt[:rank].T @ ((U[:, :rank].T @ e) / S[:rank])
        B0 = Vt[rank:].T
    return x0, B0, rank, float(np.linalg.norm(E @ x0 - e))


class Cascade:
    """Lexicographic least squares over level-0 constraints.

    Args:
        backend: QP backend for the levels where inequalities bind.
        rank_tol: Relative rank threshold: singular values of a projected level below
            ``rank_tol · ‖A_k‖_F`` count as zero (the level is rank deficient there).
        qp_regularization: ``ε`` added to the QP Hessian as ``ε·max(1, σ_max²)·I`` (0: only
            for backends that need a positive-definite Hessian, quadprog and daqp, with
            ε = 1e-9). The level's optimum moves by O(ε/σ²) — the polishing step then
            recovers the exact optimum on the identified active set — but ProxSuite converges
            in tens instead of thousands of iterations on the rank-deficient levels.
        relaxation: QP bounds are relaxed by ``relaxation·(1 + |bound|)``.
        active_tol: Rows within ``active_tol·(1 + |bound|)`` of a bound are active (polishing).
        fallback: Backend tried when ``backend`` fails on a level whose start is feasible
            (after one retry with 100× relaxed bounds).
        feasibility_tol: Inequalities count as satisfied up to ``tol·(1 + |bound|)``.
    """

    def __init__(
        self,
        backend: Backend,
        *,
        rank_tol: float = 1e-9,
        qp_regularization: float = 1e-10,
        feasibility_tol: float = 1e-9,
        relaxation: float = 1e-7,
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
        self._previous: dict[int, np.ndarray] = {}
        self._fast_failed = False
        self._step = 0

    def solve(
        self,
        E: np.ndarray,
        e: np.ndarray,
        levels: list[Level],
        ineq: Inequalities | None,
        *,
        fast_path: bool = True,
    ) -> CascadeResult:
        x0, B0, rank, residual = equality_basis(E, e, self.rank_tol)
        has_ineq = ineq is not None and ineq.size > 0
        record: list | None = None
        # Skip the closed-form pass when it failed at the previous step (inequalities
        # usually stay active for a while); retry it every 10 steps. Same result either way.
        self._step += 1
        if fast_path and has_ineq and self._fast_failed and self._step % 10:
            fast_path = False
        if fast_path or not has_ineq:
            record = []
            res = self._run(x0, B0, levels, None, record)
            self._fast_failed = has_ineq and ineq.violation(res.x) > self.feasibility_tol
            if not self._fast_failed:
                res.path = "fast"
                res.level0_rank, res.level0_residual = rank, residual
                return res
        res = self._run(x0, B0, levels, ineq, None, record)
        res.level0_rank, res.level0_residual = rank, residual
        return res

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
        thr = self.rank_tol * max(_fro(P), 1e-300)
        for it in range(1, max_iter + 1):
            act = act_up | act_lo
            idx = np.flatnonzero(act)
            if idx.size == 0 or idx.size > n:
                return None
            Ca = C[idx]
            U, S, Vt, rank = _null_space(Ca, 1e-10 * max(_fro(Ca), 1e-300))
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
                U, S, Vt, rank = _null_space(Ca, 1e-10 * max(_fro(Ca), 1e-300))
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

    def _polish(self, P, r, C, lower, upper, lo, up, w):
        """Refine a QP solution on its active set (as OSQP's polishing).

        The smallest correction ``δ`` such that ``w + δ`` solves the exact least squares
        ``min ‖P w − r‖²`` with the active rows held at their bounds. Kept when it is feasible
        and no worse: iterative solvers, and the ε-regularized Hessian, then agree to
        rounding, not to their tolerance."""
        if C.shape[0]:
            y = C @ w
            tol = self.active_tol
            with np.errstate(invalid="ignore"):
                act_u = y >= upper - tol * (1.0 + np.abs(upper))
                act_l = (y <= lower + tol * (1.0 + np.abs(lower))) & ~act_u
            act = act_u | act_l
            # Exact optimum on the QP's active set, certified by the KKT signs.
            kkt = self._guess(P, r, C, lower, upper, lo, up, w, start=(act_u.copy(), act_l.copy()))
            if kkt is not None:
                return kkt[0], True
        else:
            act = np.zeros(0, dtype=bool)
        n = w.shape[0]
        delta = np.zeros(n)
        N = np.eye(n)
        if np.any(act):
            Ca = C[act]
            da = np.where(act_u[act], upper[act], lower[act]) - Ca @ w
            scale = max(_fro(Ca), 1e-300)
            U, S, Vt, rank = _null_space(Ca, 1e-10 * scale)
            delta = Vt[:rank].T @ ((U[:, :rank].T @ da) / S[:rank])
            if np.linalg.norm(Ca @ delta - da) > 1e-8 * (1.0 + np.linalg.norm(da)):
                _debug("inconsistent", np.linalg.norm(Ca @ delta - da))
                return w, False  # inconsistent active set (degenerate): keep the QP point
            N = Vt[rank:].T
        if N.shape[1]:
            PN = P @ N
            s = r - P @ (w + delta)
            U2, S2, Vt2, rank2 = _null_space(PN, self.rank_tol * max(_fro(P), 1e-300))
            delta = delta + N @ (Vt2[:rank2].T @ ((U2[:, :rank2].T @ s) / S2[:rank2]))
        wp = w + delta
        if C.shape[0]:
            yp = C @ wp
            if np.any(yp > up) or np.any(yp < lo):
                _debug("infeasible", np.max(yp - up), np.max(lo - yp), int(act.sum()))
                return w, False
        f_qp = float(np.sum((P @ w - r) ** 2))
        f_p = float(np.sum((P @ wp - r) ** 2))
        if f_p > f_qp + 1e-6 * (1.0 + f_qp):
            _debug("worse", f_p, f_qp)
            return w, False
        return wp, True

    def _run(self, x, B, levels, ineq, record=None, reuse=None) -> CascadeResult:
        """One pass over the levels. ``record``: list filled with each level's
        ``(x, B, result)`` (closed-form pass); ``reuse``: such a list — its leading levels
        whose closed-form point satisfies the inequalities are taken as they are (the
        inequality pass would compute exactly the same)."""
        results: list[LevelResult] = []
        feasible = ineq is None or ineq.violation(x) <= self.feasibility_tol
        out = CascadeResult(x, results, "cascade")
        start = 0
        if reuse is not None and ineq is not None:
            for xk, Bk, lr in reuse:
                if ineq.violation(xk) > self.feasibility_tol:
                    break
                x, B, feasible = xk, Bk, True
                results.append(lr)
                start += 1
        for k, level in enumerate(levels):
            if k < start:
                continue
            t0 = time.perf_counter()
            r_dim = B.shape[1]
            A = level.A
            if r_dim == 0:
                results.append(LevelResult(0, np.zeros(0), 0.0, "no freedom left", x=x))
                continue
            P = A @ B
            r = level.b - A @ x
            threshold = self.rank_tol * max(_fro(A), 1e-300)
            U, S, Vt, rank = _null_space(P, threshold)
            w = Vt[:rank].T @ ((U[:, :rank].T @ r) / S[:rank])
            status, iters, method = "solved", 0, "closed_form"
            # The last levels only choose a point inside the tasks' optimal set, often over
            # degenerate vertices (friction, CoP and yaw rows meeting): the exact active-set
            # fallback goes first there, the chosen backend second.
            primary, secondary = self.backend, self.fallback
            if self.fallback is not None and level.kind in ("regularization", "min_norm"):
                primary, secondary = self.fallback, self.backend
            if ineq is not None and rank == 0 and feasible:
                w = np.zeros(r_dim)  # the level cannot move anything: keep the point
            elif ineq is not None:
                candidate = x + B @ w
                if ineq.violation(candidate) > self.feasibility_tol:
                    CB = ineq.C @ B
                    Cx = ineq.C @ x
                    lo = ineq.lower - Cx
                    up = ineq.upper - Cx
                    # Normalize the rows in the reduced space (conditioning; first-order and
                    # infeasibility-detecting solvers need it) and drop the rows the level
                    # cannot change (e.g. joint bounds of joints already fixed above).
                    norms = np.sqrt(np.einsum("ij,ij->i", CB, CB))
                    keep = norms > 1e-10 * max(1.0, float(norms.max(initial=0.0)))
                    inv = 1.0 / norms[keep]
                    CBn = CB[keep] * inv[:, None]
                    lon, upn = lo[keep] * inv, up[keep] * inv
                    # Relax the bounds: the previous level's point (w = 0) is then strictly
                    # feasible despite the solvers' own tolerances.
                    # Relative to the original bound (a friction row's bound is 0 whatever
                    # the current force), in the normalized units of the row.
                    with np.errstate(invalid="ignore"):
                        lon = lon - self.relaxation * (1.0 + np.abs(ineq.lower[keep])) * inv
                        upn = upn + self.relaxation * (1.0 + np.abs(ineq.upper[keep])) * inv
                    guess = None
                    if feasible and self.active_set_guess:
                        guess = self._guess(P, r, CBn, lo[keep] * inv, up[keep] * inv, lon, upn, w)
                    if guess is not None:
                        qp = QPResult(guess[0], True, "solved", guess[1], 0.0)
                        method, iters = "active-set guess", guess[1]
                    else:
                        # The QP's Hessian and gradient (only the backends need them).
                        H = P.T @ P
                        if self.qp_regularization > 0 or primary.needs_pd:
                            smax = float(S[0]) if S.size else 0.0
                            eps = max(self.qp_regularization, 1e-9) * max(1.0, smax * smax)
                            H.flat[:: H.shape[0] + 1] += eps
                        g = -(P.T @ r)
                        prev = self._previous.get(k)
                        w0 = (
                            B.T @ (prev - x) if prev is not None and prev.shape == x.shape else None
                        )
                        qp = primary.solve(k, H, g, CBn, lon, upn, w0)
                        method, iters = (
                            "qp" if primary is self.backend else primary.name,
                            qp.iterations,
                        )
                    if not qp.ok and feasible and "MAX_ITER" not in qp.status:
                        # A feasible start (w = 0) and a failure: degenerate active sets or
                        # tolerances. Retry once with bounds relaxed 100 times more.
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
                        qp = secondary.solve(k, H, g, CBn, lon, upn, None)
                        method, iters = f"qp (fallback {secondary.name})", iters + qp.iterations
                    if not qp.ok and feasible and level.kind in ("min_norm", "regularization"):
                        # A regularization level only picks a point inside the optimal set
                        # of the tasks: keeping the current (feasible, task-optimal) point is
                        # a degraded but valid answer, reported in the level's status.
                        qp.ok, qp.x = True, np.zeros(r_dim)
                        qp.status = f"degraded ({qp.status}): kept the point of the level above"
                    if not qp.ok:
                        out.failed_level = k if feasible else -1
                        out.failure_status = qp.status
                        results.append(
                            LevelResult(
                                rank,
                                S,
                                threshold,
                                qp.status,
                                iters,
                                time.perf_counter() - t0,
                                method,
                                x,
                            )
                        )
                        out.x = x
                        return out
                    if guess is not None:  # already exact (KKT-certified)
                        w, polished = guess[0], True
                    else:
                        w, polished = self._polish(
                            P, r, CBn, lo[keep] * inv, up[keep] * inv, lon, upn, qp.x
                        )
                    if (
                        not polished
                        and primary is self.backend
                        and secondary is not None
                        and r_dim
                        and rank
                    ):
                        # The iterate's active set is not exact (iterative solvers stop at
                        # their tolerance): refine with the exact active-set fallback.
                        ref = self.fallback.solve(k, H, g, CBn, lon, upn, None)
                        if ref.ok:
                            w, polished = self._polish(
                                P, r, CBn, lo[keep] * inv, up[keep] * inv, lon, upn, ref.x
                            )
                            method = f"qp + {self.fallback.name} refinement"
                            iters += ref.iterations
                    status = "solved, polished" if polished else qp.status
                    if qp.status.startswith("degraded"):
                        status = qp.status
                feasible = True
            x = x + B @ w
            if ineq is not None:
                self._previous[k] = x
            B = B @ Vt[rank:].T
            results.append(
                LevelResult(rank, S, threshold, status, iters, time.perf_counter() - t0, method, x)
            )
            if record is not None:
                record.append((x, B, results[-1]))
        out.x = x
        return out
