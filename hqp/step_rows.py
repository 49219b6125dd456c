"""Compiled kernels that write a control step's rows in place (:mod:`hqp.layout`): level
0's dynamics equalities and torque map, the contact-frame rows of the contact families, the
Gauss level and the passive motion it needs (numba, cached on disk:
:func:`scenarios.compiled.njit`)."""

from __future__ import annotations

import numpy as np

from scenarios.cholesky import chol_solve
from scenarios.compiled import njit


@njit(error_model="numpy")
def passive_motion(M, h, Jc, dc):
    """Cholesky factor ``L`` of ``M`` (``M = L Lᵀ``) and the passive acceleration ``q̈_p``:
    ``M q̈ + h = Jcᵀ f``, ``Jc q̈ + J̇c v = 0`` at τ = 0 (least-squares force for redundant
    contacts). Returns ``(L, q̈_p, ok)``; ``ok`` False when M is not positive definite."""
    nv = M.shape[0]
    for i in range(nv):
        if not M[i, i] > 0.0:
            return np.zeros((nv, nv)), np.zeros(nv), False
    L = np.linalg.cholesky(M)  # LAPACK potrf; raises LinAlgError when not positive definite
    m = Jc.shape[0]
    rhs = np.empty((nv, m + 1))
    rhs[:, 0] = h
    rhs[:, 1:] = Jc.T
    sol = chol_solve(L, rhs)
    a_free = -sol[:, 0]
    if m == 0:
        return L, a_free, True
    MiJt = np.ascontiguousarray(sol[:, 1:])
    lam_inv = Jc @ MiJt
    rhs1 = -dc - Jc @ a_free
    f = np.linalg.solve(lam_inv, rhs1)
    if not np.all(np.isfinite(f)):  # redundant contacts: the least-squares force
        f = np.linalg.lstsq(lam_inv, rhs1, 1e-12)[0]
    return L, a_free + MiJt @ f, True


@njit(error_model="numpy")
def rotate_contact_rows(C, rows, cols, blocks, counts, Lf, Lt, torque, rotations, scale):
    """Write contact rows that are constant in their contact frame (:class:`hqp.families.
    ContactRows`): entry ``e`` puts ``s L_f Rᵀ`` (and ``s L_τ Rᵀ`` when ``torque[e]``) at rows
    ``rows[e]…`` and columns ``cols[e]…`` of ``C``, with R the rotation of contact
    ``blocks[e]``; ``L_f``, ``L_τ`` stack every entry's local rows (``counts[e]`` each)."""
    src = 0
    for e in range(rows.shape[0]):
        R = rotations[blocks[e]]
        r0, c0 = rows[e], cols[e]
        for i in range(counts[e]):
            for j in range(3):
                f = 0.0
                t = 0.0
                for p in range(3):
                    f += Lf[src + i, p] * R[j, p]
                    t += Lt[src + i, p] * R[j, p]
                C[r0 + i, c0 + j] = scale * f
                if torque[e]:
                    C[r0 + i, c0 + 3 + j] = scale * t
        src += counts[e]


@njit(error_model="numpy")
def dynamics_rows(M, h, K, Jc, dc, E, e, T, t0):
    """Level 0's equalities and the torque map of :mod:`hqp.layout` in place (dissertation
    eq. 2.1–2.4 with ``τ`` eliminated): ``E = [M_u −K_uᵀ; J_c 0]``, ``e = [−h_u; −J̇_c v]``,
    ``T = [M_a −K_aᵀ]``, ``t0 = h_a`` (u: the 6 unactuated rows, a: the actuated ones).
    """
    nv = M.shape[0]
    ny = K.shape[0]
    ms = Jc.shape[0]
    for i in range(6):
        for j in range(nv):
            E[i, j] = M[i, j]
        for j in range(ny):
            E[i, nv + j] = -K[j, i]
        e[i] = -h[i]
    for i in range(ms):
        for j in range(nv):
            E[6 + i, j] = Jc[i, j]
        e[6 + i] = -dc[i]
    for i in range(nv - 6):
        for j in range(nv):
            T[i, j] = M[6 + i, j]
        for j in range(ny):
            T[i, nv + j] = -K[j, 6 + i]
        t0[i] = h[6 + i]


@njit(error_model="numpy")
def gauss_rows(L, qdd_passive, A, b):
    """The Gauss level of :mod:`hqp.levels` in place: ``A = [Lᵀ 0]``, ``b = Lᵀ q̈_p``
    (``M = L Lᵀ``; b by BLAS, as NumPy's product)."""
    nv = L.shape[0]
    nx = A.shape[1]
    b[:] = L.T @ qdd_passive
    for i in range(nv):
        for j in range(nv):
            A[i, j] = L[j, i]
        for j in range(nv, nx):
            A[i, j] = 0.0


@njit(error_model="numpy")
def finite_rows(A, b, rows):
    """Whether the first ``rows`` rows of ``A`` and entries of ``b`` are all finite."""
    for i in range(rows):
        if not np.isfinite(b[i]):
            return False
        for v in A[i]:
            if not np.isfinite(v):
                return False
    return True


def warm_up() -> None:
    """Call every kernel once on a small problem: numba loads (or compiles) them here, not
    inside the first control step (:func:`scenarios.compiled.warm_up`)."""
    M = np.eye(3) * 2.0
    passive_motion(M, np.ones(3), np.ones((1, 3)), np.zeros(1))
    M7, h7, J7 = np.eye(7), np.ones(7), np.ones((1, 7))
    E7, T7 = np.zeros((7, 8)), np.zeros((1, 8))
    dynamics_rows(M7, h7, J7, J7, np.zeros(1), E7, np.zeros(7), T7, np.zeros(1))
    gauss_rows(np.eye(3), np.ones(3), np.zeros((3, 4)), np.zeros(3))
    finite_rows(E7, np.zeros(7), 7)
    R = np.eye(3).reshape(1, 3, 3)
    idx = np.zeros(1, dtype=np.int64)
    rotate_contact_rows(
        np.zeros((1, 6)),
        idx,
        idx,
        idx,
        np.ones(1, dtype=np.int64),
        np.ones((1, 3)),
        np.ones((1, 3)),
        np.ones(1, dtype=np.bool_),
        R,
        1.0,
    )
