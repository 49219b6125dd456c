"""The compiled kernels of the analytic control step (numba, cached on disk:
:func:`scenarios.compiled.njit`).

Everything the step computes per state after the task evaluation runs here, with no
per-operation Python dispatch: the support quantities of chapter 2 (:func:`support_kernel`,
eqs 2.21–2.42) and the prioritized null-space recursion of chapter 3
(:func:`recursion_kernel`, eqs 3.5–3.42). The Python classes of :mod:`analytic.support` and
:mod:`analytic.prioritized` call them and hold their results.

The matrices are small (at most a few dozen rows), so LAPACK's drivers and NumPy's wrappers
cost more in call overhead than in arithmetic. The factorizations are hand-written loops
(Cholesky, pivoted Cholesky, triangular solves, Householder QR) and the products go to BLAS
through numba's ``np.dot``; the eigen decomposition (numba's ``np.linalg.eigh``) is only the
fallback of the thresholded pseudo-inverse.

Thresholded pseudo-inverse (the law's definition, :mod:`analytic.linalg`): eigenvalues of a
symmetric PSD matrix at or below ``rank_tol · scale`` are dropped, ``scale`` being the norm of
the *unprojected* quantity of the same task. :func:`thresholded_pinv` computes it from a
(pivoted) Cholesky factor whenever the factor *certifies* the eigen rank (Weyl and Cauchy
interlacing bounds, see :func:`certified_pinv` and :func:`phi_pinv`), otherwise from the eigen
decomposition; the two agree to round-off on the kept directions and the rank decisions are
the same.

Kernels report failure through their return value (a status, a level index or a rank of −1)
instead of raising: the callers turn it into :class:`analytic.errors.NumericalFailure`.

All compiled code lives in this one module on purpose: numba's cache is invalidated only when
the file defining a cached function changes, so a kernel calling a kernel of another module
would keep running the old code of the callee after an edit.
"""

from __future__ import annotations

import numpy as np

from scenarios.cholesky import chol_solve
from scenarios.compiled import njit

# Safety factors of the certificates (dimensionless): the smallest kept eigenvalue must exceed
# the threshold by KEEP_MARGIN, the dropped part must lie DROP_MARGIN below it, and the dropped
# part must be negligible (ACCURACY) next to the smallest kept eigenvalue, so that the Cholesky
# pseudo-inverse equals the eigen one to round-off.
KEEP_MARGIN = 10.0
DROP_MARGIN = 10.0
ACCURACY = 1e-10
TINY = np.finfo(np.float64).tiny
EPS = np.finfo(np.float64).eps
# Reassociation and fused multiply-add let the loops vectorize; NaN/inf semantics are kept (no
# "nnan"/"ninf"), so the finiteness checks stay valid.
FASTMATH = {"reassoc", "contract"}
# Compile time of every kernel on an empty cache (s, 2-core AMD EPYC): what the warm-up announces.
COMPILE_SECONDS = 35.0


@njit()
def fro(X: np.ndarray) -> float:
    """Frobenius norm of a 1D or 2D array."""
    s = 0.0
    for x in X.ravel():
        s += x * x
    return np.sqrt(s)


@njit()
def all_finite(X: np.ndarray) -> bool:
    """No NaN/inf in ``X`` (one pass)."""
    for x in X.ravel():  # noqa: SIM110 (a generator inside all() does not compile in numba)
        if not np.isfinite(x):
            return False
    return True


@njit()
def symmetrize(M: np.ndarray) -> None:
    """M ← (M + Mᵀ)/2 in place."""
    m = M.shape[0]
    for i in range(m):
        for j in range(i):
            s = 0.5 * (M[i, j] + M[j, i])
            M[i, j] = s
            M[j, i] = s


@njit(fastmath=FASTMATH)
def cholesky(A: np.ndarray, L: np.ndarray) -> bool:
    """Lower Cholesky factor of symmetric ``A`` (lower triangle read) into ``L`` (upper part
    zeroed). False when a pivot is not positive (or not finite)."""
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not (s > 0.0 and np.isfinite(s)):
            return False
        d = np.sqrt(s)
        L[j, j] = d
        inv = 1.0 / d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s * inv
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(fastmath=FASTMATH)
def lower_inverse(L: np.ndarray) -> np.ndarray:
    """L⁻¹ of a lower-triangular matrix with positive diagonal (forward substitution by rows:
    row i of L⁻¹ is (e_i − Σ_{k<i} L[i,k] row_k(L⁻¹)) / L[i,i])."""
    n = L.shape[0]
    X = np.zeros((n, n))
    for i in range(n):
        X[i, i] = 1.0
        for k in range(i):
            c = L[i, k]
            for j in range(k + 1):
                X[i, j] -= c * X[k, j]
        d = 1.0 / L[i, i]
        for j in range(i + 1):
            X[i, j] *= d
    return X


@njit()
def chol_inverse(L: np.ndarray) -> np.ndarray:
    """(L Lᵀ)⁻¹ = L⁻ᵀ L⁻¹ from the lower factor (symmetric by construction)."""
    Li = lower_inverse(L)
    X = Li.T @ Li
    symmetrize(X)
    return X


@njit(fastmath=FASTMATH)
def pivoted_cholesky(M: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray, int, float]:
    """Pᵀ M P = L Lᵀ + R with complete (diagonal) pivoting, stopped when the largest remaining
    diagonal of the Schur complement R is ≤ ``tol`` (LAPACK ``dpstrf`` semantics).

    Returns:
        (Lᵀ: m × m, rows ≥ r zero; piv: Pᵀ M P = M[piv][:, piv]; r: the computed rank;
        ‖R‖_F of the computed trailing Schur complement).
    """
    m = M.shape[0]
    S = M.copy()  # Schur complement, updated in place (kept symmetric)
    piv = np.arange(m)
    Lt = np.zeros((m, m))  # row j = column j of L
    r = 0
    for j in range(m):
        best, arg = -np.inf, j
        for i in range(j, m):
            if S[i, i] > best:
                best, arg = S[i, i], i
        if not best > tol:
            break
        if arg != j:  # symmetric swap of j and arg (S, the computed part of L, piv)
            for c in range(m):
                S[j, c], S[arg, c] = S[arg, c], S[j, c]
            for c in range(m):
                S[c, j], S[c, arg] = S[c, arg], S[c, j]
            for c in range(j):
                Lt[c, j], Lt[c, arg] = Lt[c, arg], Lt[c, j]
            piv[j], piv[arg] = piv[arg], piv[j]
        d = np.sqrt(S[j, j])
        Lt[j, j] = d
        inv = 1.0 / d
        for i in range(j + 1, m):
            Lt[j, i] = S[j, i] * inv
        # Rank-1 update of the trailing rows over whole rows (columns ≤ j only receive zeros
        # or cancel to ~0 and are never read again): full-length loops vectorize.
        for i in range(j + 1, m):
            f = Lt[j, i]
            for c in range(m):
                S[i, c] -= f * Lt[j, c]
        r = j + 1
    trailing = 0.0
    for i in range(r, m):
        for c in range(r, m):
            trailing += S[i, c] * S[i, c]
    return Lt, piv, r, np.sqrt(trailing)


@njit()
def eigen_pinv(M: np.ndarray, scale: float, rank_tol: float) -> tuple[np.ndarray, int, float]:
    """Eigen pseudo-inverse of symmetric PSD ``M`` dropping eigenvalues ≤ rank_tol·scale
    (scale < 0: ‖M‖₂ itself). Returns (M⁺, rank, threshold); rank −1 if M is not finite."""
    m = M.shape[0]
    if not all_finite(M):
        return np.zeros((m, m)), -1, 0.0
    w, U = np.linalg.eigh(M)  # ascending
    if scale < 0.0:
        scale = w[m - 1]
    threshold = rank_tol * max(scale, 0.0)
    if not threshold > 0.0:
        threshold = TINY
    X = np.zeros((m, m))
    rank = 0
    for c in range(m):
        if w[c] > threshold:
            rank += 1
            u = U[:, c]
            X += np.outer(u / w[c], u)
    return X, rank, threshold


@njit()
def norm_bounds(M: np.ndarray) -> tuple[float, float]:
    """(lo, hi) with lo ≤ ‖M‖₂ ≤ hi for symmetric PSD ``M``: max(max diag, ‖M‖_F/√m) and
    ‖M‖_F (no decomposition)."""
    m = M.shape[0]
    if m == 0:
        return 0.0, 0.0
    f = fro(M)
    d = 0.0
    for i in range(m):
        d = max(d, M[i, i])
    return max(d, f / np.sqrt(m)), f


@njit()
def certified_pinv(M: np.ndarray, thr_lo: float, thr_hi: float) -> tuple[np.ndarray, int]:
    """Pseudo-inverse of symmetric PSD ``M`` from a (pivoted) Cholesky factor, when the factor
    proves that the eigen threshold (somewhere in [thr_lo, thr_hi]) keeps exactly its rank.

    Full rank: M = L Lᵀ and λ_min(M) ≥ 1/‖M⁻¹‖_F; kept when that exceeds 10·thr_hi.
    Otherwise, with Pᵀ M P = L Lᵀ + R (L: m × r, R the trailing Schur complement, PSD), Weyl
    gives λ_r(M) ≥ λ_min(LᵀL) − ‖R‖ and λ_{r+1}(M) ≤ ‖R‖, with ‖R‖₂ ≤ ‖R‖_F and
    λ_min(LᵀL) ≥ 1/‖W‖_F² for W = L (LᵀL)⁻¹ (WᵀW = (LᵀL)⁻¹). ‖R‖_F is bounded by the computed
    Schur complement plus the factorization's rounding, γ_{m+1}(‖L‖_F² + ‖R̂‖_F) (Higham,
    Thm 10.14 for the partial factorization), or measured as ‖Pᵀ M P − L Lᵀ‖_F when that
    bound is too coarse. The certificate asks λ_min(LᵀL) > 10·thr_hi,
    ‖R‖_F ≤ thr_lo/10 and ‖R‖_F ≤ 1e-10·λ_min(LᵀL); then M⁺ (eigen, rank r) = W Wᵀ =
    L (LᵀL)⁻² Lᵀ up to round-off.

    Returns:
        (M⁺, r), or (empty, −1) when the certificate fails (use the eigen pseudo-inverse).
    """
    m = M.shape[0]
    fail = (np.zeros((0, 0)), -1)
    if not thr_lo > 0.0:
        return fail
    L = np.zeros((m, m))
    if cholesky(M, L):  # full rank: the plain factor and its inverse
        X = chol_inverse(L)
        if 1.0 / fro(X) > KEEP_MARGIN * thr_hi:
            return X, m
    Lt, piv, r, trailing = pivoted_cholesky(M, thr_lo / (DROP_MARGIN * m))
    if r == 0 or r == m:
        return fail
    Ltr = np.ascontiguousarray(Lt[:r])  # Lᵀ, r × m
    Lg = np.zeros((r, r))
    if not cholesky(Ltr @ np.ascontiguousarray(Ltr.T), Lg):
        return fail
    WT = chol_solve(Lg, Ltr)  # (LᵀL)⁻¹ Lᵀ, r × m
    f = fro(WT)
    lam_lo = 1.0 / (f * f)
    if not lam_lo > KEEP_MARGIN * thr_hi:
        return fail
    gamma = (m + 1) * EPS / (1.0 - (m + 1) * EPS)
    lf = fro(Ltr)
    s = trailing + gamma * (lf * lf + trailing)
    if not (DROP_MARGIN * s <= thr_lo and s <= ACCURACY * lam_lo):
        # The a-priori rounding bound is pessimistic: measure the residual M − P L Lᵀ Pᵀ.
        R = np.ascontiguousarray(Ltr.T) @ Ltr
        for i in range(m):
            for j in range(m):
                R[i, j] = M[piv[i], piv[j]] - R[i, j]
        s = fro(R)
        if not (DROP_MARGIN * s <= thr_lo and s <= ACCURACY * lam_lo):
            return fail
    W = np.empty((m, r))
    for i in range(m):
        for c in range(r):
            W[piv[i], c] = WT[c, i]  # rows back in the original order
    return W @ np.ascontiguousarray(W.T), r


@njit()
def thresholded_pinv(
    M: np.ndarray, lo: float, hi: float, J: np.ndarray, Ainv: np.ndarray, rank_tol: float
) -> tuple[np.ndarray, int, float, float]:
    """The law's pseudo-inverse of a level's Λ*⁻¹ = ``M``: eigenvalues ≤ rank_tol·‖J A⁻¹ Jᵀ‖₂
    dropped, where lo ≤ ‖J A⁻¹ Jᵀ‖₂ ≤ hi is known.

    Certified Cholesky route first (with the scale only bounded, no decomposition), the eigen
    decomposition (with the exact scale) when the certificate fails.

    Returns:
        (M⁺, rank, threshold, scale): exact after the eigen route, the upper bounds
        (rank_tol·hi, hi) after the certified one; rank −1 when M is not finite.
    """
    m = M.shape[0]
    X, r = certified_pinv(M, rank_tol * max(lo, 0.0), rank_tol * max(hi, 0.0))
    if r >= 0:
        return X, r, rank_tol * hi, hi
    JAJ = (J @ Ainv) @ np.ascontiguousarray(J.T)
    symmetrize(JAJ)
    if not all_finite(JAJ):
        return np.zeros((m, m)), -1, 0.0, 0.0
    scale = np.linalg.eigvalsh(JAJ)[m - 1]
    X, r, threshold = eigen_pinv(M, scale, rank_tol)
    return X, r, threshold, scale


@njit(fastmath=FASTMATH)
def householder_qr(A: np.ndarray, tol: float, complement: bool) -> tuple[np.ndarray, int]:
    """Orthonormal bases from a Householder QR of ``A`` (m × k) with column pivoting.

    The numerical rank r drops the columns whose remaining norm is ≤ tol·(largest column
    norm). Returns (Q[:, :r], r), an orthonormal basis of range(A), or with ``complement``
    (Q[:, r:], r), one of its orthogonal complement (the null space of Aᵀ). Works on Aᵀ and
    Qᵀ (C order) so that every reflector touches contiguous rows, and builds only the columns
    of Q that are returned."""
    m, k = A.shape
    Rt = np.ascontiguousarray(A.T)  # rows = columns of A
    V = np.zeros((min(m, k), m))  # reflectors, one per row
    ref = 0.0
    for c in range(k):
        ref = max(ref, fro(Rt[c]))
    r = 0
    for j in range(min(m, k)):
        best, arg = -1.0, j
        for c in range(j, k):
            s = 0.0
            for i in range(j, m):
                s += Rt[c, i] * Rt[c, i]
            if s > best:
                best, arg = s, c
        if not np.sqrt(best) > tol * ref:
            break
        if arg != j:
            for i in range(m):
                Rt[j, i], Rt[arg, i] = Rt[arg, i], Rt[j, i]
        v = V[j]  # zero before j: the loops below run over whole rows (they vectorize)
        v[j:] = Rt[j, j:]
        norm = np.sqrt(best)
        v[j] += norm if v[j] >= 0.0 else -norm
        v /= fro(v)
        for c in range(j, k):  # R ← (I − 2vvᵀ) R, column by column
            s = 0.0
            for i in range(m):
                s += v[i] * Rt[c, i]
            for i in range(m):
                Rt[c, i] -= 2.0 * s * v[i]
        r = j + 1
    first, count = (r, m - r) if complement else (0, r)
    Qt = np.zeros((count, m))  # rows: the columns Q e_c = H_0 H_1 … H_{r−1} e_c
    for row in range(count):
        q = Qt[row]
        q[first + row] = 1.0
        for j in range(r - 1, -1, -1):
            v = V[j]
            s = 0.0
            for i in range(m):
                s += v[i] * q[i]
            for i in range(m):
                q[i] -= 2.0 * s * v[i]
    return np.ascontiguousarray(Qt.T), r


@njit()
def orthonormal_columns(Z: np.ndarray) -> tuple[np.ndarray, bool]:
    """An orthonormal basis of range(Z) for Z (m × k) of full column rank: two Cholesky-QR
    passes (Q = Z R⁻¹ with RᵀR = ZᵀZ, twice, which restores orthogonality to round-off).
    False when ZᵀZ is not numerically positive definite (rank-deficient Z)."""
    k = Z.shape[1]
    Q = Z.copy()
    Lg = np.zeros((k, k))
    for _ in range(2):
        if not cholesky(np.ascontiguousarray(Q.T) @ Q, Lg):
            return Q, False
        for i in range(Q.shape[0]):  # row i of Q ← row i of Q times Lg⁻ᵀ (forward substitution)
            for j in range(k):
                x = Q[i, j]
                for c in range(j):
                    x -= Lg[j, c] * Q[i, c]
                Q[i, j] = x / Lg[j, j]
    return Q, True


# Relative column-norm threshold of the QR factorizations that find Φ*'s null space; a wrong
# rank there only makes the certificate of :func:`phi_pinv` fail (eigen fallback).
NULL_QR_TOL = 1e-9


@njit()
def phi_pinv(Phi: np.ndarray, Js: np.ndarray, nb: int, rank_tol: float):
    """Thresholded pseudo-inverse of Φ* (2.42) from its known null space.

    null(Φ*) = null((S Ns)ᵀ) = {Js,rᵀ f : Js,bᵀ f = 0} (Js = [Js,b  Js,r], base and actuated
    columns): the torques that only change the internal forces between the supports (2.85).
    An orthonormal basis Q of it comes from two small QRs (null(Js,bᵀ), then the range of
    Js,rᵀ on it), and Φ*⁺ = (Φ* + c QQᵀ)⁻¹ − QQᵀ/c (one Cholesky inverse; c ≈ ‖Φ*‖).

    Certificate (threshold rank_tol·‖Φ*‖₂, in [rank_tol·lo, rank_tol·hi]): with ε = ‖Φ* Q‖_F,
    Φ* is within 2ε of blockdiag(Φ₁₁, 0) in the basis [Q⊥ Q], and λ_min(Φ₁₁) ≥ λ_min(Φ* + cQQᵀ)
    ≥ 1/‖(Φ* + cQQᵀ)⁻¹‖_F (Cauchy interlacing), so the eigen definition drops exactly the k
    columns of Q when λ_lo − 2ε > 10·thr_hi, 2ε ≤ thr_lo/10 and 2ε ≤ 1e-10·λ_lo. Otherwise
    the eigen pseudo-inverse is returned.

    Returns:
        (Φ*⁺, rank, threshold: the exact one after the eigen route, its upper bound otherwise).
    """
    n = Phi.shape[0]
    ms = Js.shape[0]
    lo, hi = norm_bounds(Phi)
    thr_lo, thr_hi = rank_tol * lo, rank_tol * hi
    k = 0
    Q = np.zeros((n, 0))
    if ms > 0:
        Nb, rb = householder_qr(np.ascontiguousarray(Js[:, :nb]), NULL_QR_TOL, True)
        if rb < ms:
            Z = np.ascontiguousarray(Js[:, nb:].T) @ Nb
            Q, independent = orthonormal_columns(Z)
            k = Z.shape[1]
            if not independent:  # redundant contacts: rank-revealing QR
                Q, k = householder_qr(Z, NULL_QR_TOL, False)
    c = lo
    Mq = Phi.copy()
    eps = 0.0
    if k > 0:
        eps = fro(Phi @ Q)
        Mq += c * (Q @ Q.T)
    L = np.zeros((n, n))
    if thr_lo > 0.0 and cholesky(Mq, L):
        X = chol_inverse(L)
        lam_lo = 1.0 / fro(X)
        if (
            lam_lo - 2.0 * eps > KEEP_MARGIN * thr_hi
            and DROP_MARGIN * 2.0 * eps <= thr_lo
            and 2.0 * eps <= ACCURACY * lam_lo
        ):
            if k > 0:
                X -= (1.0 / c) * (Q @ Q.T)
            return X, n - k, thr_hi
    return eigen_pinv(Phi, -1.0, rank_tol)


@njit()
def support_kernel(A, h, Js, Js_drift, n, rank_tol):
    """The support quantities of one step (2.21–2.42); see :class:`analytic.support.Support`.

    A⁻¹ comes from the Cholesky factor of A, once; Λs = (Js A⁻¹ Jsᵀ)⁻¹ (2.22) from its own
    Cholesky factor when the contacts are independent (certified full rank), else the eigen
    pseudo-inverse; J̄s = A⁻¹ Jsᵀ Λs (2.23), B = Ns A⁻¹ Sᵀ = A⁻¹Sᵀ − J̄s (Js A⁻¹ Sᵀ) (2.27),
    Φ* = S Ns A⁻¹ (S Ns)ᵀ = S B since Ns A⁻¹ = A⁻¹ Nsᵀ and Ns² = Ns (2.42), Φ*⁺ from
    :func:`phi_pinv`, q̈_passive = −A⁻¹(Nsᵀ h + Jsᵀ Λs J̇s v) (2.24) and the Γ-independent
    part of the contact forces J̄sᵀ h − Λs J̇s v (2.21).

    Returns:
        (status, L, A⁻¹, Λs⁻¹, Λs, J̄s, Φ*, Φ*⁺, rank of Φ*, its threshold,
        J̄sᵀ h − Λs J̇s v, Kb = [B | q̈_passive] (nv × (n + 1))); status 0 when every
        quantity is finite, else a key of ``analytic.support._FAILURES``.
    """
    nv = A.shape[0]
    ms = Js.shape[0]
    nb = nv - n
    L = np.zeros((nv, nv))
    Lsi = np.zeros((ms, ms))
    Ls = np.zeros((ms, ms))
    Jbar = np.zeros((nv, ms))
    Phi = np.zeros((n, n))
    f0 = np.zeros(ms)
    K = np.zeros((nv, n + 1))
    if not (all_finite(A) and all_finite(h) and cholesky(A, L)):
        return 1, L, L, Lsi, Ls, Jbar, Phi, Phi, 0, 0.0, f0, K
    Ainv = chol_inverse(L)  # once per step: every later A⁻¹X is a product
    hA = Ainv @ h
    B = K[:, :n]
    B[:, :] = Ainv[:, nb:]
    qdd_passive = K[:, n]
    qdd_passive[:] = -hA
    if ms > 0:
        if not (all_finite(Js) and all_finite(Js_drift)):
            return 2, L, Ainv, Lsi, Ls, Jbar, Phi, Phi, 0, 0.0, f0, K
        AinvJsT = Ainv @ np.ascontiguousarray(Js.T)  # nv × ms
        Lsi = Js @ AinvJsT  # Λs⁻¹ (2.22)
        symmetrize(Lsi)
        Lc = np.zeros((ms, ms))
        chol = cholesky(Lsi, Lc)
        use_chol = False
        if chol:
            Ls = chol_inverse(Lc)
            # Full rank certified by the Cholesky inverse itself: λ_min ≥ 1/‖Λs‖_F and
            # ‖Λs⁻¹‖₂ ≤ ‖Λs⁻¹‖_F, so λ_min > 10·rank_tol·‖Λs⁻¹‖₂ keeps every eigenvalue.
            use_chol = 1.0 / fro(Ls) > KEEP_MARGIN * rank_tol * fro(Lsi)
        if not use_chol:
            Lp, rank, _ = eigen_pinv(Lsi, -1.0, rank_tol)
            if rank < 0:
                return 3, L, Ainv, Lsi, Ls, Jbar, Phi, Phi, 0, 0.0, f0, K
            use_chol = chol and rank == ms
            if not use_chol:  # redundant contacts (several points on one link): pinv
                Ls = Lp
        if use_chol:
            # Independent contacts: the Cholesky solve is more accurate than the eigen inverse
            # (Js q̈ + J̇s v = 0 then holds to round-off even when Λs⁻¹ is poorly conditioned).
            JbarT = chol_solve(Lc, np.ascontiguousarray(AinvJsT.T))
            Jbar = np.ascontiguousarray(JbarT.T)
        else:
            Jbar = AinvJsT @ Ls  # (2.23)
            JbarT = np.ascontiguousarray(Jbar.T)
        LsD = Ls @ Js_drift
        B -= Jbar @ np.ascontiguousarray(AinvJsT[nb:, :].T)  # (2.27)
        # −A⁻¹(Nsᵀ h + Jsᵀ Λs J̇s v) = −(A⁻¹h − A⁻¹Jsᵀ J̄sᵀ h + A⁻¹Jsᵀ Λs J̇s v) (2.24)
        Jh = JbarT @ h
        qdd_passive += AinvJsT @ (Jh - LsD)
        f0 = Jh - LsD  # (2.21) at Γ = 0
    # Φ* = S B (2.42)
    Phi = np.ascontiguousarray(B[nb:, :])
    symmetrize(Phi)
    if not all_finite(Phi):
        return 4, L, Ainv, Lsi, Ls, Jbar, Phi, Phi, 0, 0.0, f0, K
    Phi_pinv, rank, threshold = phi_pinv(Phi, Js, nb, rank_tol)
    if rank < 0:
        return 4, L, Ainv, Lsi, Ls, Jbar, Phi, Phi, 0, 0.0, f0, K
    return 0, L, Ainv, Lsi, Ls, Jbar, Phi, Phi_pinv, rank, threshold, f0, K


@njit()
def recursion_kernel(Kb, Ainv, Phi, Phi_pinv, J, offsets, drift, a_ref, f_extra, rank_tol, keep):
    """The prioritized law Γ = Σ_k J*ᵀ_{k|prec(k)} F_k (3.30) over stacked levels.

    Args:
        Kb: [B | q̈_passive] (nv × (n + 1)) and Ainv: A⁻¹, from :func:`support_kernel`.
        Phi, Phi_pinv: Φ* and its thresholded pseudo-inverse (n × n).
        J: The levels' Jacobians stacked, highest priority first (M × nv); level k owns rows
            offsets[k]:offsets[k+1].
        drift: J̇v of the rows (M).
        a_ref: Reference accelerations of the rows (M; the motion part Ωm a_ref for hybrid
            levels, 2.68).
        f_extra: Force added to F_k after the inertia (M; Ωf F_ref for hybrid levels, else 0).
        rank_tol: Eigenvalues of Λ*⁻¹_{k|prec(k)} ≤ rank_tol·‖J_k A⁻¹ J_kᵀ‖₂ are dropped.
        keep: Also return N*_{k|prec(k)} = I − J̄* J* (3.33) per level.

    Per level (3.5, 3.14, 3.19, 3.26–3.28, 3.36, 3.40):
    J* = J SNs-bar = (J B) Φ*⁺ (2.40);
    J*_{k|prec} = J* N*_prec with N*_prec = I − Σ_{i<k} J̄*_i J*_{i|prec(i)}, applied as
    J* − (J* [J̄*_i]) [J*_{i|prec(i)}] (the higher levels' rows, never an n × n product);
    Λ*⁻¹ = J*_{k|prec} Φ* J*ᵀ_{k|prec};
    F = Λ*(a_ref − J̇v − J q̈_passive − J A⁻¹(S Ns)ᵀ Σ_{i<k} Γ_i) + f_extra;
    Γ_k = J*ᵀ_{k|prec} F; J̄*ᵀ = Λ* J*_{k|prec} Φ*.
    The rank threshold's scale ‖J A⁻¹ Jᵀ‖₂ is bounded below by the largest diagonal entry of
    Λ*⁻¹ (Λ*⁻¹ ≼ J A⁻¹ Jᵀ: the support and the higher levels only remove directions) and
    above by ‖A⁻¹‖_F ‖J‖_F²; its exact value is only computed when the certificate fails.

    Returns:
        (failed level, or L when Γ or q̈ is not finite, or −1; Γ, q̈ = B Γ + q̈_passive
        (2.24), J q̈ + J̇v (M),
        [J*; J*_{k|prec}; J̄*ᵀ] (3 × M × n; J̄*ᵀ of the last level only with ``keep``), F (M), [Λ*; Λ*⁻¹] as M × M block diagonals
        (2 × M × M), Γ_k (L × n), [ranks; thresholds; scales] (3 × L), N*_{k|prec(k)}
        (L × n × n, or 0 × n × n)).
    """
    n = Phi.shape[0]
    levels = offsets.shape[0] - 1
    M = J.shape[0]
    JJ = np.zeros((3, M, n))
    F_all = np.zeros(M)
    LL = np.zeros((2, M, M))
    G_all = np.zeros((levels, n))
    info = np.zeros((3, levels))
    N_all = np.zeros((levels if keep else 0, n, n))
    ainv = fro(Ainv)
    last_row = offsets[levels] if levels else 0
    Gamma = np.zeros(n)
    failed = -1
    p = 0  # rows of the higher levels already in JJ[1] (J*_{i|prec}) and JJ[2] (J̄*ᵢᵀ)
    for k in range(levels):
        r0, r1 = offsets[k], offsets[k + 1]
        m = r1 - r0
        if keep:
            N_all[k] = np.eye(n)
        if m == 0:
            continue
        Jk = J[r0:r1]
        JK = Jk @ Kb  # J B and J q̈_passive in one product
        JB = np.ascontiguousarray(JK[:, :n])
        Jstar = JB @ Phi_pinv  # (3.5, 2.40)
        # (3.14) with (3.40); N*_prec(1) = I
        Jprio = Jstar if p == 0 else Jstar - (Jstar @ np.ascontiguousarray(JJ[2, :p].T)) @ JJ[1, :p]
        JpPhi = Jprio @ Phi
        Lambda_inv = JpPhi @ np.ascontiguousarray(Jprio.T)  # (3.19)
        symmetrize(Lambda_inv)
        lo = 0.0
        for i in range(m):
            lo = max(lo, Lambda_inv[i, i])
        jf = fro(Jk)
        Lam, rank, threshold, scale = thresholded_pinv(
            Lambda_inv, lo, ainv * jf * jf, Jk, Ainv, rank_tol
        )
        if rank < 0:
            failed = k
            break
        # (3.26)–(3.28): Λ*(a_ref − J̇v − J q̈_passive − J A⁻¹(SNs)ᵀ Σ Γ_i)
        e = a_ref[r0:r1] - drift[r0:r1] - JK[:, n] - JB @ Gamma
        F = Lam @ e + f_extra[r0:r1]
        Gk = np.ascontiguousarray(Jprio.T) @ F  # (3.20)
        if not all_finite(Gk):
            failed = k
            break
        Gamma += Gk
        if keep or r1 < last_row:  # the last level's J̄* only serves N*_prec (formed on demand)
            JbarT = Lam @ JpPhi  # J̄*ᵀ = Λ* J*_{k|prec} Φ* (3.36)
            JJ[2, r0:r1] = JbarT
            if keep:
                N_all[k] -= np.ascontiguousarray(JbarT.T) @ Jprio  # (3.33)
        JJ[0, r0:r1] = Jstar
        JJ[1, r0:r1] = Jprio
        p = r1
        F_all[r0:r1] = F
        LL[0, r0:r1, r0:r1] = Lam
        LL[1, r0:r1, r0:r1] = Lambda_inv
        G_all[k] = Gk
        info[0, k] = rank
        info[1, k] = threshold
        info[2, k] = scale
    qdd = np.ascontiguousarray(Kb[:, :n]) @ Gamma + Kb[:, n]  # (2.24)
    if failed < 0 and not (all_finite(Gamma) and all_finite(qdd)):
        failed = levels  # the sum overflowed
    achieved = J @ qdd + drift
    return failed, Gamma, qdd, achieved, JJ, F_all, LL, G_all, info, N_all


def warm_up() -> None:
    """Call the kernels the control step calls, on a small problem with the step's array
    types (C-ordered float64, int64 offsets): numba compiles or loads them here, not inside
    the first control step (:func:`scenarios.compiled.warm_up`)."""
    n, nv = 3, 9
    rng = np.random.default_rng(0)
    X = rng.standard_normal((nv, nv))
    A = X @ X.T + nv * np.eye(nv)
    Js = np.ascontiguousarray(rng.standard_normal((6, nv)))
    out = support_kernel(A, np.ones(nv), Js, np.zeros(6), n, 1e-10)
    L, Ainv, Phi, Phi_pinv, K = out[1], out[2], out[6], out[7], out[11]
    chol_solve(L, np.ones((nv, 1)))
    J = np.ascontiguousarray(rng.standard_normal((2, nv)))
    offsets = np.array([0, 1, 2], dtype=np.int64)
    rows = np.zeros(2)
    recursion_kernel(K, Ainv, Phi, Phi_pinv, J, offsets, rows, rows, rows, 1e-10, False)
