"""Small numerical helpers: thresholded eigen pseudo-inverses and condition numbers.

The control law pseudo-inverts projected inertias (Λs⁻¹, Φ*, Λ*⁻¹_{k|prec(k)}, Φ*_{p|t}).
numpy's default relative threshold keeps round-off eigenvalues of a fully conflicting task
(Γ ≈ 1e15); here eigenvalues at or below ``rank_tol · scale`` are dropped, where ``scale`` is
the norm of the *unprojected* quantity of the same task (e.g. ‖J A⁻¹ Jᵀ‖₂).

Speed: the eigendecomposition is the reference definition, but the inverse is computed from a
pivoted Cholesky factor (LAPACK ``dpstrf``) whenever that factor *certifies* the same rank as
the eigen threshold (Weyl bounds, see :func:`_certified_pinv`); otherwise the eigen
pseudo-inverse is used. Both agree to round-off on the kept directions. LAPACK is called
directly (``scipy.linalg.lapack``): for matrices of this size the wrappers of
``numpy.linalg``/``scipy.linalg`` cost as much as the factorizations.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotri, dpotrs, dpstrf, dsyevd

# Safety factors of the certificate (dimensionless): the smallest kept eigenvalue must exceed
# the threshold by _KEEP_MARGIN, the dropped part must lie _DROP_MARGIN below it, and the
# dropped part must be negligible (_ACCURACY) next to the smallest kept eigenvalue, so that
# the Cholesky pseudo-inverse equals the eigen one to round-off.
_KEEP_MARGIN = 10.0
_DROP_MARGIN = 10.0
_ACCURACY = 1e-10
# Up to this size the eigen pseudo-inverse (LAPACK dsyevd) is faster than the certificate.
SMALL_EIGEN = 16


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


@lru_cache(maxsize=64)
def _lower_mask(m: int) -> np.ndarray:
    """Boolean mask of the lower triangle (diagonal included), m × m (cached: np.tril's own
    mask construction costs more than the LAPACK calls here)."""
    mask = np.tri(m, dtype=bool)
    mask.setflags(write=False)
    return mask


def sym_from_lower(X: np.ndarray) -> np.ndarray:
    """The symmetric matrix whose lower triangle is that of ``X`` (LAPACK outputs)."""
    return np.where(_lower_mask(X.shape[0]), X, X.T)


def _fro(X: np.ndarray) -> float:
    """Frobenius norm (no wrapper overhead)."""
    x = X.ravel()
    return math.sqrt(float(x @ x))


def chol_inverse(M: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """(M⁻¹ symmetric, lower Cholesky factor) of a symmetric positive definite matrix, or
    None when the factorization fails."""
    c, info = dpotrf(M, lower=1, clean=1)
    if info != 0:
        return None
    X, info = dpotri(c, lower=1)
    if info != 0:
        return None
    return sym_from_lower(X), c


class PsdInverse:
    """Pseudo-inverse of a symmetric positive semi-definite matrix.

    Attributes:
        inverse: U_r Σ_r⁻¹ U_rᵀ (eq. 4.32 form).
        rank: Number of eigenvalues kept.
        eigenvalues: All eigenvalues, descending (clipped at 0 from below); computed on first
            access when the inverse came from the Cholesky path without diagnostics.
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

    @property
    def condition(self) -> float:
        """σ₁/σ_r over the kept eigenvalues (inf when rank is 0)."""
        if self.rank == 0:
            return float("inf")
        w = self.eigenvalues
        return float(w[0] / w[self.rank - 1])


def _certified_pinv(M: np.ndarray, thr_lo: float, thr_hi: float) -> tuple[np.ndarray, int] | None:
    """Pseudo-inverse of symmetric PSD ``M`` from a pivoted Cholesky factor, when the factor
    proves that the eigen threshold (somewhere in [thr_lo, thr_hi]) keeps exactly its rank.

    With Pᵀ M P = L Lᵀ + R (L: m × r, R the trailing Schur complement, PSD), Weyl gives
    λ_r(M) ≥ λ_min(LᵀL) − ‖R‖ and λ_{r+1}(M) ≤ ‖R‖, with ‖R‖₂ ≤ ‖R‖_F and
    λ_min(LᵀL) ≥ 1/‖W‖_F² for W = L (LᵀL)⁻¹ (WᵀW = (LᵀL)⁻¹; for r = m, 1/‖M⁻¹‖_F). The
    certificate asks λ_min(LᵀL) > 10·thr_hi, ‖R‖_F ≤ thr_lo/10 and ‖R‖_F ≤ 1e-10·λ_min(LᵀL);
    then M⁺ (eigen, rank r) = W Wᵀ = L (LᵀL)⁻² Lᵀ up to round-off.

    Returns:
        (M⁺, r), or None when the certificate fails (use the eigen pseudo-inverse).
    """
    m = M.shape[0]
    if not thr_lo > 0.0:
        return None
    c, piv, r, info = dpstrf(M, tol=thr_lo / (10.0 * m), lower=1)
    if info < 0 or r == 0:
        return None
    p = piv - 1
    q = np.empty_like(p)
    q[p] = np.arange(m)  # inverse permutation: M = P (Pᵀ M P) Pᵀ
    if r == m:
        X, info = dpotri(c, lower=1)
        if info != 0:
            return None
        X = sym_from_lower(X)
        if not 1.0 / _fro(X) > _KEEP_MARGIN * thr_hi:
            return None
        return X[q[:, None], q], m
    L = np.where(_lower_mask(m), c, 0.0)[:, :r]
    cg, info = dpotrf(L.T @ L, lower=1, clean=1)
    if info != 0:
        return None
    WT, info = dpotrs(cg, L.T, lower=1)  # (LᵀL)⁻¹ Lᵀ
    if info != 0:
        return None
    # W = L (LᵀL)⁻¹ has WᵀW = (LᵀL)⁻¹, so ‖(LᵀL)⁻¹‖₂ = ‖W‖₂² ≤ ‖W‖_F².
    f = _fro(WT)
    lam_lo = 1.0 / (f * f)
    R = M[p[:, None], p] - L @ L.T
    s = _fro(R)
    if not (
        lam_lo > _KEEP_MARGIN * thr_hi and _DROP_MARGIN * s <= thr_lo and s <= _ACCURACY * lam_lo
    ):
        return None
    W = WT.T[q]  # rows back in the original order
    return W @ W.T, r


def _eigen_pinv(Ms: np.ndarray, scale: float | None, rank_tol: float) -> PsdInverse:
    w, U = eigh_desc(Ms)
    if scale is None:
        scale = float(w[0])
    threshold = rank_tol * max(float(scale), 0.0)
    if not threshold > 0.0:
        threshold = np.finfo(float).tiny
    rank = int(np.count_nonzero(w > threshold))
    Ur = U[:, :rank]
    inverse = (Ur / w[:rank]) @ Ur.T
    return PsdInverse(inverse, rank, np.maximum(w, 0.0), threshold, Ur)


def psd_pinv(
    M: np.ndarray,
    scale: float | None,
    rank_tol: float,
    *,
    spectrum: bool = True,
    scale_bounds: tuple[float, float] | None = None,
) -> PsdInverse:
    """Eigen pseudo-inverse of a symmetric PSD matrix with a task-scaled threshold.

    Args:
        M: Symmetric PSD matrix (m × m); symmetrized before the decomposition.
        scale: Reference magnitude (e.g. ‖J A⁻¹ Jᵀ‖₂ of the unprojected task); None uses
            ‖M‖₂ itself (its largest eigenvalue).
        rank_tol: Relative threshold; eigenvalues ≤ rank_tol·scale are treated as zero.
        spectrum: Compute the eigenvalues now (diagnostics: condition number, reports): the
            eigen pseudo-inverse. When False (and m > ``SMALL_EIGEN``) the rank is certified
            by a pivoted Cholesky factor and the eigenvalues are computed only if accessed.
        scale_bounds: (lo, hi) bounds of ``scale`` usable instead of its exact value for the
            certificate (only with ``spectrum=False``); ``scale`` may then be a callable
            returning the exact value, called only if the certificate fails.

    Returns:
        The :class:`PsdInverse`.
    """
    m = M.shape[0]
    if m == 0:
        return PsdInverse(np.zeros((0, 0)), 0, np.zeros(0), 0.0, np.zeros((0, 0)))
    Ms = 0.5 * (M + M.T)
    if spectrum or m <= SMALL_EIGEN:
        # With the spectrum needed anyway, the eigen decomposition is cheaper than eigenvalues
        # plus the Cholesky certificate; small matrices: the decomposition is cheapest.
        if callable(scale):
            scale = scale()
        return _eigen_pinv(Ms, scale, rank_tol)
    if scale_bounds is not None:
        lo, hi = scale_bounds
    elif scale is None:
        # λ_max of a PSD matrix lies in [max(max diag, ‖M‖_F/√m), ‖M‖_F].
        fro = _fro(Ms)
        lo, hi = max(float(Ms.diagonal().max()), fro / np.sqrt(m)), fro
    else:
        lo = hi = float(scale)
    got = _certified_pinv(Ms, rank_tol * max(lo, 0.0), rank_tol * max(hi, 0.0))
    if got is not None:
        return PsdInverse(got[0], got[1], None, rank_tol * hi, None, Ms)
    if callable(scale):
        scale = scale()
    return _eigen_pinv(Ms, scale, rank_tol)


def spectral_norm_sym(M: np.ndarray) -> float:
    """‖M‖₂ of a symmetric PSD matrix (its largest eigenvalue); 0 for empty matrices."""
    if M.size == 0:
        return 0.0
    if M.shape[0] == 1:
        return float(abs(M[0, 0]))
    return float(eigvals_desc(0.5 * (M + M.T))[0])


def psd_norm_bounds(M: np.ndarray) -> tuple[float, float]:
    """(lo, hi) with lo ≤ ‖M‖₂ ≤ hi for a symmetric PSD matrix: max(max diag, ‖M‖_F/√m) and
    ‖M‖_F (no decomposition)."""
    m = M.shape[0]
    if m == 0:
        return 0.0, 0.0
    fro = _fro(M)
    return max(float(M.diagonal().max()), fro / np.sqrt(m)), fro


def condition_top(sigma: np.ndarray, rank: int) -> float:
    """σ₁/σ_rank of descending singular values (eq. 3.41 over the kept ones)."""
    if rank <= 0 or sigma.size == 0:
        return float("inf")
    s_min = float(sigma[min(rank, sigma.size) - 1])
    return float(sigma[0] / s_min) if s_min > 0 else float("inf")
