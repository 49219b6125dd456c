"""The thresholded eigen pseudo-inverse (the law's definition) and the spectra of diagnostics.

The control law pseudo-inverts projected inertias (Λs⁻¹, Φ*, Λ*⁻¹_{k|prec(k)}, Φ*_{p|t}).
numpy's default relative threshold keeps round-off eigenvalues of a fully conflicting task
(Γ ≈ 1e15); here eigenvalues at or below ``rank_tol · scale`` are dropped, where ``scale`` is
the norm of the *unprojected* quantity of the same task (e.g. ‖J A⁻¹ Jᵀ‖₂).

The control step computes its pseudo-inverses in compiled code (:mod:`analytic.kernels`: a
Cholesky factor certifies the eigen rank, else the eigen decomposition). This module holds the
reference definition (:func:`psd_pinv`), the :class:`PsdInverse` results and the spectra the
reports need (eigenvalues), through LAPACK's ``dsyevd``
(``scipy.linalg.lapack``).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dsyevd


def eigh_desc(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (descending) and eigenvectors of a symmetric matrix (LAPACK dsyevd, as
    ``numpy.linalg.eigh``, lower triangle)."""
    w, U, info = dsyevd(M, compute_v=1, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"dsyevd failed (info={info})")
    return w[::-1], U[:, ::-1]


def eigvals_desc(M: np.ndarray) -> np.ndarray:
    """Eigenvalues (descending) of a symmetric matrix (LAPACK dsyevd, lower triangle)."""
    w, _, info = dsyevd(M, compute_v=0, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"dsyevd failed (info={info})")
    return w[::-1]


class PsdInverse:
    """Pseudo-inverse of a symmetric positive semi-definite matrix.

    Attributes:
        inverse: U_r Σ_r⁻¹ U_rᵀ (eq. 4.32 form).
        rank: Number of eigenvalues kept.
        eigenvalues: All eigenvalues, descending (clipped at 0 from below); computed on first
            access when the inverse came from the Cholesky route without diagnostics.
        threshold: Eigenvalues ≤ threshold were dropped (an upper bound of the threshold when
            the level's scale was only bounded, i.e. without diagnostics).
        basis: U_r, orthonormal basis of the kept (controllable) directions (computed on
            first access when not already available).
    """

    __slots__ = ("_basis", "_eigenvalues", "_matrix", "inverse", "rank", "threshold")

    def __init__(
        self,
        inverse: np.ndarray,
        rank: int,
        eigenvalues: np.ndarray | None,
        threshold: float,
        basis: np.ndarray | None,
        matrix: np.ndarray | None = None,
    ) -> None:
        self.inverse = inverse
        self.rank = rank
        self.threshold = threshold
        self._eigenvalues = eigenvalues
        self._basis = basis
        self._matrix = matrix

    def _decompose(self) -> None:
        w, U = eigh_desc(self._matrix)
        if self._eigenvalues is None:
            self._eigenvalues = np.maximum(w, 0.0)
        if self._basis is None:
            self._basis = U[:, : self.rank]

    @property
    def eigenvalues(self) -> np.ndarray:
        if self._eigenvalues is None:
            self._decompose()
        return self._eigenvalues

    @property
    def basis(self) -> np.ndarray:
        if self._basis is None:
            self._decompose()
        return self._basis


def psd_pinv(M: np.ndarray, scale: float | None, rank_tol: float) -> PsdInverse:
    """Eigen pseudo-inverse of a symmetric PSD matrix with a task-scaled threshold.

    Args:
        M: Symmetric PSD matrix (m × m); symmetrized before the decomposition.
        scale: Reference magnitude (e.g. ‖J A⁻¹ Jᵀ‖₂ of the unprojected task); None uses
            ‖M‖₂ itself (its largest eigenvalue).
        rank_tol: Relative threshold; eigenvalues ≤ rank_tol·scale are treated as zero.

    Returns:
        The :class:`PsdInverse`.
    """
    m = M.shape[0]
    if m == 0:
        return PsdInverse(np.zeros((0, 0)), 0, np.zeros(0), 0.0, np.zeros((0, 0)))
    Ms = 0.5 * (M + M.T)
    w, U = eigh_desc(Ms)
    if scale is None:
        scale = float(w[0])
    threshold = rank_tol * max(float(scale), 0.0)
    if not threshold > 0.0:
        threshold = np.finfo(float).tiny
    rank = int(np.count_nonzero(w > threshold))
    Ur = U[:, :rank]
    inverse = (Ur / w[:rank]) @ Ur.T
    return PsdInverse(inverse, rank, np.maximum(w, 0.0), threshold, Ur, Ms)


def spectral_norm_sym(M: np.ndarray) -> float:
    """‖M‖₂ of a symmetric PSD matrix (its largest eigenvalue); 0 for empty matrices."""
    if M.size == 0:
        return 0.0
    if M.shape[0] == 1:
        return float(abs(M[0, 0]))
    return float(eigvals_desc(0.5 * (M + M.T))[0])
