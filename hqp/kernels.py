"""Compiled kernels of the hqp control step: the closed-form pass of the equality levels
(numba, cached on disk: :func:`scenarios.compiled.njit`; the kernels that write a step's rows
are in :mod:`hqp.step_rows`, those on inequality rows about a point in
:mod:`hqp.reduced_rows`).

The lexicographic least squares of the equality levels, in closed form, with the rank decisions
of a singular-value threshold: level 0's equalities ``E x = e`` are eliminated
(``x = x₀ + B₀ w``, ``B₀`` an orthonormal basis of ``null(E)``), then every level ``k``
(rows ``A_k x ≈ b_k``) is solved in the null space ``W`` of the levels above (Escande,
Mansard, Wieber, "Hierarchical quadratic programming", IJRR 2014, §3: lexicographic least
squares by nested complete orthogonal decompositions).

Each projected level ``P = A_k B₀ W`` (m × r) is decomposed as ``P ≈ Q R Z_kᵀ`` (a complete
orthogonal decomposition; Golub, Van Loan, "Matrix Computations", 4th ed., §5.4.2, §5.5.4):
a row-pivoted Householder LQ factorization ``Π P = L Zᵀ`` reveals the rank k and gives the row
space ``Z[:, :k]`` and the null space ``Z[:, k:]`` (``W ← W Z[:, k:]`` for the levels below);
a QR of the kept part of ``L`` gives the orthonormal ``Q``. The rank is the number of singular
values above ``rank_tol·‖A_k‖_F``. The factorization *certifies* it —
``σ_k(P) ≥ σ_min(R) > 10·threshold`` and ``σ_{k+1}(P) ≤ ‖L₂₂‖_F ≤ threshold/10`` — else
the level falls back to the SVD, whose threshold is the definition. The directions ``Q`` are
orthonormal combinations of the level's rows that the levels above leave free; the others are
implied by them whatever the inequalities do, so the *reduced rows* ``Qᵀ A_k B₀`` are an exact
replacement of the level for a hierarchical solver: the same optimum, and no implied row.

All loops run over rows of C-ordered arrays (contiguous inner loops). Units are whatever the
rows carry (task accelerations in m/s² or rad/s², torques in N·m).
"""

from __future__ import annotations

import math

import numpy as np

from scenarios.compiled import njit

from .records import Elimination

_MARGIN = 10.0  # certificate margin of the rank decisions (dimensionless)
# Compile time of every kernel on an empty cache (s, 2-core AMD EPYC): what the warm-up announces.
COMPILE_SECONDS = 40.0


@njit(error_model="numpy")
def _lq(A, pivot, drop):
    """Householder LQ factorization of ``A`` (m × n, C-ordered, overwritten) from the right:
    ``Π A = L Zᵀ`` with L lower trapezoidal (left in ``A``'s lower part) and the reflector
    vectors of ``Z = H₀ H₁ …`` in ``A``'s strictly upper part (implicit unit first entry).

    With ``pivot`` the remaining row of largest norm goes next (``Π``, a rank-revealing LQ,
    the transpose of LAPACK's column-pivoted dgeqp3) and the factorization stops once the
    remaining rows' Frobenius norm is ≤ ``drop``. Without it and with ``drop > 0``, a row
    whose pivot would be ``|L_kk| < drop`` is deferred: moved after the rows still to come
    (``Π``), all of them updated by every reflector, so that it ends in the trailing rows —
    the rows in order otherwise: the rows the accepted ones span end in the trailing block,
    as in the pivoted factorization, and every accepted pivot is ``|L_kk| ≥ drop``.

    Returns ``(tau, perm, k, trailing)``: reflector factors, the row order, the number of
    steps and the trailing rows' Frobenius norm ``‖L₂₂‖_F`` (over the columns from k)."""
    m, n = A.shape
    kmax = min(m, n)
    tau = np.zeros(kmax)
    perm = np.arange(m)
    norms = np.zeros(m)
    if pivot:
        for i in range(m):
            s = 0.0
            for j in range(n):
                s += A[i, j] * A[i, j]
            norms[i] = s
    k = 0
    end = m  # rows from `end` on are deferred (unpivoted, drop > 0)
    while k < min(kmax, end):
        if pivot:
            total = 0.0
            p = k
            for i in range(k, m):
                total += norms[i]
                if norms[i] > norms[p]:
                    p = i
            if math.sqrt(total) <= drop:
                break
            if p != k:
                for j in range(n):
                    A[k, j], A[p, j] = A[p, j], A[k, j]
                perm[k], perm[p] = perm[p], perm[k]
                norms[k], norms[p] = norms[p], norms[k]
        rk = A[k]
        alpha = rk[k]
        xnorm = 0.0
        for j in range(k + 1, n):
            xnorm += rk[j] * rk[j]
        if not pivot and drop > 0.0 and math.sqrt(alpha * alpha + xnorm) < drop:
            # |L_kk| < drop: the row is (numerically) in the span of the rows above.
            end -= 1
            if end != k:
                for j in range(n):
                    A[k, j], A[end, j] = A[end, j], A[k, j]
                perm[k], perm[end] = perm[end], perm[k]
            continue
        t = 0.0
        if xnorm > 0.0:
            beta = -math.copysign(math.sqrt(alpha * alpha + xnorm), alpha)
            t = (beta - alpha) / beta
            scale = 1.0 / (alpha - beta)
            for j in range(k + 1, n):
                rk[j] *= scale
            rk[k] = beta
            for i in range(k + 1, m):
                ri = A[i]
                s = ri[k]
                for j in range(k + 1, n):
                    s += ri[j] * rk[j]
                s *= t
                ri[k] -= s
                # The update and the row's new norm in one pass (the same sum, in order).
                nrm = 0.0
                for j in range(k + 1, n):
                    ri[j] -= s * rk[j]
                    nrm += ri[j] * ri[j]
                norms[i] = nrm
        elif pivot:
            for i in range(k + 1, m):
                s = 0.0
                for j in range(k + 1, n):
                    s += A[i, j] * A[i, j]
                norms[i] = s
        tau[k] = t
        k += 1
    trailing = 0.0
    if pivot:
        for i in range(k, m):
            trailing += norms[i]
    else:
        for i in range(k, m):
            for j in range(k, n):
                trailing += A[i, j] * A[i, j]
    return tau, perm, k, math.sqrt(trailing)


@njit(error_model="numpy")
def _apply_z(A, tau, k, X):
    """``X ← Z X`` with ``Z = H₀ … H_{k−1}`` from :func:`_lq` (X: n × p, rows contiguous)."""
    n = X.shape[0]
    p = X.shape[1]
    s = np.zeros(p)
    for j in range(k - 1, -1, -1):
        t = tau[j]
        if t == 0.0:
            continue
        v = A[j]
        xj = X[j]
        for c in range(p):
            s[c] = xj[c]
        for i in range(j + 1, n):
            vi = v[i]
            xi = X[i]
            for c in range(p):
                s[c] += vi * xi[c]
        for c in range(p):
            s[c] *= t
            xj[c] -= s[c]
        for i in range(j + 1, n):
            vi = v[i]
            xi = X[i]
            for c in range(p):
                xi[c] -= vi * s[c]


@njit(error_model="numpy")
def _z_columns(A, tau, k, first, last, n):
    """Columns ``first:last`` of ``Z`` (n × (last − first)) from :func:`_lq`'s reflectors.

    Many reflectors: the compact WY form ``Z = I − V S Vᵀ`` (LAPACK dlarft; Schreiber,
    Van Loan, SIAM J. Sci. Stat. Comput. 1989), one matrix product; few: applied one by one."""
    p = last - first
    if k < 4:
        X = np.zeros((n, p))
        for c in range(p):
            X[first + c, c] = 1.0
        _apply_z(A, tau, k, X)
        return X
    V = np.zeros((n, k))  # the reflector vectors as columns (unit first entry)
    for j in range(k):
        V[j, j] = 1.0
        row = A[j]
        for i in range(j + 1, n):
            V[i, j] = row[i]
    S = np.zeros((k, k))
    u = np.zeros(k)
    for j in range(k):
        S[j, j] = tau[j]
        if j == 0 or tau[j] == 0.0:
            continue
        row = A[j]
        for i in range(j):  # u_i = v_iᵀ v_j over the support of v_j
            acc = V[j, i]
            for q in range(j + 1, n):
                acc += V[q, i] * row[q]
            u[i] = acc
        for i in range(j):
            acc = 0.0
            for q in range(i, j):
                acc += S[i, q] * u[q]
            S[i, j] = -tau[j] * acc
    Vt = np.ascontiguousarray(V[first:last].T)  # k × p
    X = -(V @ (S @ Vt))
    for c in range(p):
        X[first + c, c] += 1.0
    return X


@njit(error_model="numpy")
def _lower_part(A, rows, k):
    """The first ``rows`` rows and ``k`` columns of the lower-trapezoidal factor in ``A``."""
    L = np.zeros((rows, k))
    for i in range(rows):
        for j in range(min(i + 1, k)):
            L[i, j] = A[i, j]
    return L


@njit(error_model="numpy")
def _inverse_frobenius(T, lower):
    """‖T⁻¹‖_F of a triangular matrix (inf when singular): column c of T⁻¹ is
    :func:`_tri_solve` of the unit vector e_c (the same substitutions, in one buffer), which
    is zero above c (lower T) or below it (upper T): only its other entries are computed."""
    k = T.shape[0]
    total = 0.0
    x = np.empty(k)
    for c in range(k):
        if lower:
            for i in range(c, k):
                s = 1.0 if i == c else 0.0
                for j in range(c, i):
                    s -= T[i, j] * x[j]
                x[i] = s / T[i, i]
                total += x[i] * x[i]
        else:
            for i in range(c, -1, -1):
                s = 1.0 if i == c else 0.0
                for j in range(i + 1, c + 1):
                    s -= T[i, j] * x[j]
                x[i] = s / T[i, i]
            for i in range(c + 1):  # summed in row order
                total += x[i] * x[i]
    return math.sqrt(total)


@njit(error_model="numpy")
def _tri_solve(T, y, lower):
    """``T⁻¹ y`` for a triangular ``T`` (lower or upper); inf/NaN when singular."""
    k = T.shape[0]
    out = np.zeros(k)
    if lower:
        for i in range(k):
            s = y[i]
            for j in range(i):
                s -= T[i, j] * out[j]
            out[i] = s / T[i, i]
    else:
        for i in range(k - 1, -1, -1):
            s = y[i]
            for j in range(i + 1, k):
                s -= T[i, j] * out[j]
            out[i] = s / T[i, i]
    return out


@njit(error_model="numpy")
def _decompose(P, threshold):
    """The complete orthogonal decomposition ``P ≈ Q T Z[:, :k]ᵀ`` of rank k.

    Returns ``(k, Q, T, lower, Zf, tau, certified)``: Q (m × k) orthonormal columns, T (k × k)
    triangular (lower when ``lower``); ``Zf, tau`` hold Z in factored form (:func:`_apply_z`) when the
    factorization certified the rank, else (``certified`` False, the SVD decided) ``Zf`` is
    ``Vᵀ`` and T the diagonal of kept singular values. :func:`_row_space` reads either.
    """
    m, n = P.shape
    A = np.ascontiguousarray(P).copy()
    revealed = False
    if m <= n:  # full row rank is the common case: one LQ, no pivoting, Q = I, T = L
        # It defers a row whose pivot already fails the certificate (σ_min ≤ |L_kk|).
        tau, perm, k, trailing = _lq(A, False, _MARGIN * threshold)
        if k == m:
            L = _lower_part(A, m, m)
            if 1.0 / _inverse_frobenius(L, True) > _MARGIN * threshold:
                return m, np.eye(m), L, True, A, tau, True
        # The deferred rows reveal the rank when they are as small as the pivoted
        # factorization's stop asks (one factorization instead of two); else the pivoted
        # factorization decides.
        revealed = k < m and trailing <= threshold / _MARGIN
        if not revealed:
            A = np.ascontiguousarray(P).copy()
    if not revealed:
        tau, perm, k, trailing = _lq(A, True, threshold / _MARGIN)
    if k == 0 and trailing <= threshold / _MARGIN:
        return 0, np.zeros((m, 0)), np.zeros((0, 0)), False, A, tau, True
    if k > 0:
        # Π P = [L₁₁; L₂₁] Z_kᵀ + small: QR of the kept (m × k) part, rows back in order.
        Lk = np.zeros((m, k))
        Lp = _lower_part(A, m, k)
        for i in range(m):
            Lk[perm[i]] = Lp[i]
        B = np.ascontiguousarray(Lk.T)  # its LQ is the QR of Lk
        tau2, _, _, _ = _lq(B, False, 0.0)
        R = _lower_part(B, k, k).T.copy()
        if 1.0 / _inverse_frobenius(R, False) > _MARGIN * threshold:
            return k, _z_columns(B, tau2, k, 0, k, m), R, False, A, tau, True
    # Not certified (a singular value near the threshold): the SVD decides.
    U, S, Vt = np.linalg.svd(P, full_matrices=True)
    k = 0
    for s in S:
        if s > threshold:
            k += 1
    R = np.zeros((k, k))
    for i in range(k):
        R[i, i] = S[i]
    return k, np.ascontiguousarray(U[:, :k]), R, False, np.ascontiguousarray(Vt), np.zeros(0), False


@njit(error_model="numpy")
def _row_space(Zf, tau, certified, k, n):
    """``(Z[:, :k], Z[:, k:])`` from :func:`_decompose`'s ``Z`` (factored or explicit Vᵀ)."""
    if certified:
        Z = _z_columns(Zf, tau, k, 0, n, n)
        return np.ascontiguousarray(Z[:, :k]), np.ascontiguousarray(Z[:, k:])
    V = Zf.T
    return np.ascontiguousarray(V[:, :k]), np.ascontiguousarray(V[:, k:])


@njit(error_model="numpy")
def fro(A):
    """The Frobenius norm ``‖A‖_F`` of an array, in the compiled kernels."""
    s = 0.0
    for v in A.ravel():
        s += v * v
    return math.sqrt(s)


@njit(error_model="numpy")
def equality_elimination(E, e, rank_tol):
    """``x₀`` (min-norm least squares of ``E x = e``) and ``B₀`` (orthonormal basis of
    ``null(E)``); ranks by ``rank_tol·‖E‖_F``: an :class:`hqp.records.Elimination`."""
    nx = E.shape[1]
    if E.shape[0] == 0:
        return Elimination(np.zeros(nx), np.eye(nx), 0, 0.0)
    thr = rank_tol * max(fro(E), 1e-300)
    k, Q, T, lower, Zf, tau, certified = _decompose(E, thr)
    Zk, Zn = _row_space(Zf, tau, certified, k, nx)
    x0 = Zk @ _tri_solve(T, Q.T @ e, lower)
    r = E @ x0 - e
    return Elimination(x0, Zn, k, math.sqrt(r @ r))


@njit(error_model="numpy")
def closed_form(E, e, A, b, offsets, rank_tol, spectra, reduced, implied, ncols):
    """The lexicographic least squares of the levels ``A[offsets[i]:offsets[i+1]]`` under
    ``E x = e``, in closed form (no inequality).

    Args:
        E, e: level-0 equalities (m₀ × nx).
        A, b: all levels' rows, stacked (M × nx).
        offsets: level row ranges (L + 1 ints).
        rank_tol: a level's singular values ≤ ``rank_tol·‖A_k‖_F`` count as zero.
        spectra: also return every level's singular values (diagnostics).
        reduced: also return the reduced rows (only the solvers need them; the fast path,
            whose ``x`` satisfies every inequality, does not).
        implied: a level whose rows are not filled (−1: none), of the form ``[Lᵀ 0]`` with L
            square and nonsingular on the first ``ncols`` columns (the Gauss level,
            :mod:`hqp.levels`). It has rank 0 when ``‖N‖_F ≤ rank_tol/(2·10)`` with
            ``N = B₀[:ncols] W`` the q̈ part of the null space above: then
            ``‖Lᵀ N‖_F ≤ ‖L‖₂ ‖N‖_F ≤ ‖A_k‖_F ‖N‖_F`` is below half the drop of the rank
            decision (``threshold/10``, :func:`_decompose`), which would find rank 0 — so
            its rows are not needed, nor is M factored for them.

    Returns:
        ``(x, x0, B0, w, red, ranks, thresholds, sv, rank0, residual0, state)``: the solution
        ``x = x₀ + B₀ w``; ``red`` (M × n₀, 0 × n₀ without ``reduced``): per level, its first
        ``ranks[i]`` rows hold the reduced rows ``Qᵀ A_k B₀`` (the others are zero); ``sv``
        (M): per level its singular values in the null space above (descending, zero-padded;
        only with ``spectra``). ``state`` 0: every level decomposed; 1: the ``implied``
        level certified of rank 0 (everything else as with its rows; its threshold is
        left 0); 2: the ``implied`` level may have rank > 0 — the rest is incomplete, call
        again with its rows filled and ``implied = −1``.
    """
    el = equality_elimination(E, e, rank_tol)
    x, w, red, ranks, thresholds, sv, state = closed_levels(
        el.x0, el.B0, A, b, offsets, rank_tol, spectra, reduced, implied, ncols, -1
    )
    return x, el.x0, el.B0, w, red, ranks, thresholds, sv, el.rank, el.residual, state


@njit(error_model="numpy")
def closed_levels(x0, B0, A, b, offsets, rank_tol, spectra, reduced, implied, ncols, skip):
    """The levels' pass of :func:`closed_form` on a given elimination of level 0's
    equalities (``x = x₀ + B₀ w``, ``x₀ ⊥ B₀``): each level's least squares in the null space
    of the levels above. Level ``skip`` (−1: none) is left out, as if it had no rows (rank 0,
    threshold 0): the robust hierarchy's relaxed levels (:mod:`hqp.robust`) reuse the step's
    elimination this way.

    Returns ``(x, w, red, ranks, thresholds, sv, state)`` as :func:`closed_form`."""
    n0 = B0.shape[1]
    nl = offsets.shape[0] - 1
    M = A.shape[0]
    G = A @ B0  # rows in the reduced coordinates w
    r0 = b - A @ x0
    w = np.zeros(n0)
    W = np.eye(n0)
    red = np.zeros((M if reduced else 0, n0))
    ranks = np.zeros(nl, dtype=np.int64)
    thresholds = np.zeros(nl)
    sv = np.zeros(M)
    state = 0
    for lv in range(nl):
        lo, hi = offsets[lv], offsets[lv + 1]
        r = W.shape[1]
        if hi == lo or r == 0 or lv == skip:
            continue
        if lv == implied:
            if 2.0 * fro(np.ascontiguousarray(B0[:ncols]) @ W) <= rank_tol / _MARGIN:
                state = 1
                continue
            state = 2
            break
        Gk = np.ascontiguousarray(G[lo:hi])
        thr = rank_tol * max(fro(A[lo:hi]), 1e-300)
        thresholds[lv] = thr
        P = Gk @ W if lv else Gk  # W = I at the first level (the product is a copy)
        if spectra:
            s = np.linalg.svd(P, full_matrices=False)[1]
            for i in range(min(s.shape[0], hi - lo)):
                sv[lo + i] = s[i]
        k, Q, T, lower, Zf, tau, certified = _decompose(P, thr)
        ranks[lv] = k
        if k == 0:
            continue
        Zk, Zn = _row_space(Zf, tau, certified, k, r)
        res = r0[lo:hi] - Gk @ w
        if not lower:  # else Q = I (full row rank, :func:`_decompose`): Qᵀ v = v
            res = Q.T @ res
        w = w + W @ (Zk @ _tri_solve(T, res, lower))
        if reduced:
            red[lo : lo + k] = Gk if lower else Q.T @ Gk
        W = W @ Zn
    if W.shape[1] > 0 and state != 2:  # what no level decides: the least-norm x (x₀ ⊥ B₀)
        w = w - W @ (W.T @ w)
    return x0 + B0 @ w, w, red, ranks, thresholds, sv, state


def warm_up() -> None:
    """Call every kernel once on a small problem: numba loads (or compiles) them here, not
    inside the first control step (:func:`scenarios.compiled.warm_up`)."""
    rng = np.random.default_rng(0)
    E = rng.standard_normal((2, 5))
    A = rng.standard_normal((4, 5))
    b = rng.standard_normal(4)
    offsets = np.array([0, 2, 4], dtype=np.int64)
    for spectra in (False, True):
        closed_form(E, b[:2], A, b, offsets, 1e-9, spectra, True, -1, 0)
    x0, B0 = closed_form(E, b[:2], A, b, offsets, 1e-9, False, False, 1, 3)[1:3]
    closed_levels(x0, B0, A, b, offsets, 1e-9, False, True, -1, 0, 0)
    equality_elimination(E, b[:2], 1e-9)
    fro(rng.standard_normal((3, 5)))  # the cascade's Python-side calls: matrices as well
