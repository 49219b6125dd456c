"""Small numerical helpers: thresholded eigen pseudo-inverses and condition numbers.

The control law pseudo-inverts projected inertias (Λs⁻¹, Φ*, Λ*⁻¹_{k|prec(k)}, Φ*_{p|t}).
numpy's default relative threshold keeps round-off eigenvalues of a fully conflicting task
(Γ ≈ 1e15); here eigenvalues at or below ``rank_tol · scale`` are dropped, where ``scale`` is
the norm of the *unprojected* quantity of the same task (e.g. ‖J A⁻¹ Jᵀ‖₂).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PsdInverse:
    """Pseudo-inverse of a symmetric positive semi-definite matrix.

    Attributes:
        inverse: U_r Σ_r⁻¹ U_rᵀ (eq. 4.32 form).
        rank: Number of eigenvalues kept.
        eigenvalues: All eigenvalues, descending (clipped at 0 from below).
        threshold: Eigenvalues ≤ threshold were dropped.
        basis: U_r, orthonormal basis of the kept (controllable) directions.
    """

    inverse: np.ndarray
    rank: int
    eigenvalues: np.ndarray
    threshold: float
    basis: np.ndarray

    @property
    def condition(self) -> float:
        """σ₁/σ_r over the kept eigenvalues (inf when rank is 0)."""
        if self.rank == 0:
            return float("inf")
        return float(self.eigenvalues[0] / self.eigenvalues[self.rank - 1])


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
    w, U = np.linalg.eigh(0.5 * (M + M.T))
    w = w[::-1]
    U = U[:, ::-1]
    if scale is None:
        scale = float(w[0])
    threshold = rank_tol * max(float(scale), 0.0)
    if not threshold > 0.0:
        threshold = np.finfo(float).tiny
    rank = int(np.count_nonzero(w > threshold))
    Ur = U[:, :rank]
    inverse = (Ur / w[:rank]) @ Ur.T
    return PsdInverse(inverse, rank, np.maximum(w, 0.0), threshold, Ur)


def spectral_norm_sym(M: np.ndarray) -> float:
    """‖M‖₂ of a symmetric PSD matrix (its largest eigenvalue); 0 for empty matrices."""
    if M.size == 0:
        return 0.0
    if M.shape[0] == 1:
        return float(abs(M[0, 0]))
    return float(np.linalg.eigvalsh(0.5 * (M + M.T))[-1])


def condition_top(sigma: np.ndarray, rank: int) -> float:
    """σ₁/σ_rank of descending singular values (eq. 3.41 over the kept ones)."""
    if rank <= 0 or sigma.size == 0:
        return float("inf")
    s_min = float(sigma[min(rank, sigma.size) - 1])
    return float(sigma[0] / s_min) if s_min > 0 else float("inf")
