"""Compiled dense linear algebra shared by the kernels of both controllers
(:mod:`analytic.kernels`, :mod:`hqp.kernels`): solves with a Cholesky factor."""

from __future__ import annotations

import numpy as np

from .compiled import njit


@njit(fastmath={"reassoc", "contract"}, error_model="numpy")
def chol_solve(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``X`` with ``L Lᵀ X = B`` (``L`` lower triangular with a positive diagonal, m × m; ``B``:
    m × k), by forward then back substitution on whole rows (C-ordered inner loops)."""
    m, k = B.shape
    X = B.copy()
    for i in range(m):  # L Y = B
        for j in range(i):
            c = L[i, j]
            for col in range(k):
                X[i, col] -= c * X[j, col]
        d = 1.0 / L[i, i]
        for col in range(k):
            X[i, col] *= d
    for i in range(m - 1, -1, -1):  # Lᵀ X = Y
        for j in range(i + 1, m):
            c = L[j, i]
            for col in range(k):
                X[i, col] -= c * X[j, col]
        d = 1.0 / L[i, i]
        for col in range(k):
            X[i, col] *= d
    return X
