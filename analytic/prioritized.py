"""Prioritized multi-task control under the support (dissertation §3.2, eq. 3.5–3.42).

Each level k (one task, or several of equal priority stacked as a macro task, eq. 3.7) is
given by its Jacobian J_k (m × nv, rows as in ``scenarios`` tasks), its drift J̇_k v and a
reference acceleration a_ref_k. The torque is Γ = Σ_k J*ᵀ_{k|prec(k)} F_k (3.30) with

* J*_{k|prec(k)} = J*_k N*_prec(k)                                   (3.14)
* Λ*_{k|prec(k)} = (J*_{k|prec(k)} Φ* J*ᵀ_{k|prec(k)})⁺               (3.19)
* F_k = Λ* a_ref + μ* + p* − Λ* J_k A⁻¹ (S Ns)ᵀ Σ_{i<k} Γ_i           (3.26)
  with μ* + p* = Λ* (J_k A⁻¹ Nsᵀ h − J̇_k v + J_k A⁻¹ Jsᵀ Λs J̇s v)     (3.27, 3.28)
* N*_prec(k) = I − Σ_{i<k} J̄*_{i|prec(i)} J*_{i|prec(i)}             (3.40)
  with J̄*_{i|prec(i)} = Φ* J*ᵀ_{i|prec(i)} Λ*_{i|prec(i)}             (3.36)

The pseudo-inverse drops eigenvalues of Λ*⁻¹ at or below ``rank_tol·‖J_k A⁻¹ J_kᵀ‖₂``: a level
partly or fully determined by higher ones then gets the Euclidean least-squares acceleration
in its reachable directions, and higher levels are untouched.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import NumericalFailure
from .linalg import (
    SMALL_EIGEN,
    PsdInverse,
    condition_top,
    eigvals_desc,
    psd_norm_bounds,
    psd_pinv,
    spectral_norm_sym,
)
from .support import Support


@dataclass
class LevelSpec:
    """One priority level, ready for the control law.

    Attributes:
        priority: 0 for the constraint level, then the stack's priorities.
        tasks: Names of the tasks stacked in the level (macro task, eq. 3.7).
        J: Stacked Jacobian (m × nv).
        drift: Stacked J̇ v (m).
        a_ref: Stacked reference accelerations (m).
        active: Names of active constraints in the level (locked joints, obstacles).
        rows: ``(label, row count)`` per stacked part (for residuals), in row order.
        Omega_f: Optional force-control projector Ωf (m × m, task coordinates) of hybrid
            force/position control (2.68); the motion projector is Ωm = I − Ωf.
        F_ref: Force reference (m; N, N·m) for the Ωf directions.
    """

    priority: int
    tasks: tuple[str, ...]
    J: np.ndarray
    drift: np.ndarray
    a_ref: np.ndarray
    active: tuple[str, ...] = ()
    rows: tuple[tuple[str, int], ...] = ()
    Omega_f: np.ndarray | None = None
    F_ref: np.ndarray | None = None

    @property
    def dim(self) -> int:
        return self.J.shape[0]


@dataclass
class LevelSolution:
    """The control law's quantities for one level.

    Attributes:
        spec: The level.
        Jstar: Constrained Jacobian J*_k (3.5), m × n.
        Jprio: Prioritized Jacobian J*_{k|prec(k)} (3.14), m × n.
        Lambda: Pseudo-inverse of Λ*⁻¹_{k|prec(k)} (3.19) with rank and eigenvalues.
        F: Control force F_k (3.26).
        Gamma: Γ_k = J*ᵀ_{k|prec(k)} F_k (3.20), n.
        cond_J: κ(J*_{k|prec(k)}) over the kept rank (3.41).
        cond_Lambda_inv: κ(Λ*⁻¹_{k|prec(k)}) over the kept rank (3.42, 5.25).
        scale: ‖J_k A⁻¹ J_kᵀ‖₂, the reference of the rank threshold (without diagnostics an
            upper bound, ‖J_k A⁻¹ J_kᵀ‖_F, unless the exact value was needed).
        N: N*_{k|prec(k)} = I − J̄* J* (3.33), kept only on request.
    """

    spec: LevelSpec
    Jstar: np.ndarray
    Jprio: np.ndarray
    Lambda: PsdInverse
    F: np.ndarray
    Gamma: np.ndarray
    cond_J: float
    cond_Lambda_inv: float
    scale: float
    singular_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    N: np.ndarray | None = None

    @property
    def rank(self) -> int:
        return self.Lambda.rank


@dataclass
class PrioritizedSolution:
    """Γ and the per-level quantities; ``N_prec`` is N*_prec after the last level (4.3)."""

    Gamma: np.ndarray
    levels: list[LevelSolution]
    N_prec: np.ndarray


def prioritized_torques(
    support: Support,
    levels: Sequence[LevelSpec],
    *,
    rank_tol: float = 1e-10,
    keep_null_spaces: bool = False,
    diagnostics: bool = True,
) -> PrioritizedSolution:
    """Γ = Σ_k J*ᵀ_{k|prec(k)} F_k (3.30) for levels given from the highest priority down.

    Args:
        support: The support quantities at this state.
        levels: Levels, highest priority first.
        rank_tol: Eigenvalues of Λ*⁻¹_{k|prec(k)} ≤ rank_tol·‖J_k A⁻¹ J_kᵀ‖₂ count as zero.
        keep_null_spaces: Store N*_{k|prec(k)} (3.33) in each level (for checks of A.1).
        diagnostics: Compute each level's spectrum now (κ(Λ*⁻¹), κ(J*), eigenvalues for the
            reports). When False, Γ is the same (the rank is certified by a pivoted Cholesky
            factor, falling back to the eigen decomposition) but ``cond_J`` and
            ``cond_Lambda_inv`` are NaN and the eigenvalues are computed only if accessed.

    Returns:
        The :class:`PrioritizedSolution` (Γ in N·m, actuated-joint order).
    """
    n = support.n
    Phi = support.Phi
    N_prec = None  # N*_prec(1) = I (not formed: products with it are skipped)
    Gamma = np.zeros(n)
    out: list[LevelSolution] = []
    # One product J @ [SNs-bar | B | q̈_passive | A⁻¹] per level instead of four.
    K = np.hstack([support.SNs_bar, support.B, support.qdd_passive[:, None], support.Ainv])
    for spec in levels:
        J = spec.J
        JK = J @ K
        Jstar = JK[:, :n]  # (3.5)
        JB = JK[:, n : 2 * n]
        Jqdd_passive = JK[:, 2 * n]
        JAJ = JK[:, 2 * n + 1 :] @ J.T  # J A⁻¹ Jᵀ
        Jprio = Jstar if N_prec is None else Jstar @ N_prec  # (3.14)
        JpPhi = Jprio @ Phi
        Lambda_inv = JpPhi @ Jprio.T  # (3.19)
        if diagnostics or spec.dim <= SMALL_EIGEN:
            scale = spectral_norm_sym(JAJ) if spec.dim else 0.0
            Lam = psd_pinv(Lambda_inv, scale, rank_tol)
        else:
            bounds = psd_norm_bounds(JAJ)
            Lam = psd_pinv(
                Lambda_inv,
                lambda JAJ=JAJ: spectral_norm_sym(JAJ),
                rank_tol,
                spectrum=False,
                scale_bounds=bounds,
            )
            scale = Lam.threshold / rank_tol if rank_tol > 0 else bounds[1]
        # (3.26)–(3.28): Λ*(a_ref − J̇v − J q̈_passive − J A⁻¹(SNs)ᵀ Σ Γ_i)
        comp = -spec.drift - Jqdd_passive - JB @ Gamma  # μ*, p*, higher Γ_i
        if spec.Omega_f is None:
            F = Lam.inverse @ (spec.a_ref + comp)
        else:  # hybrid force/position control (2.68)
            a_m = spec.a_ref - spec.Omega_f @ spec.a_ref
            F = Lam.inverse @ (a_m + comp) + spec.Omega_f @ spec.F_ref
        Gk = Jprio.T @ F  # (3.20)
        if not np.isfinite(Gk.sum()):  # one reduction: NaN/inf anywhere propagates
            raise NumericalFailure(
                f"the control force of level {spec.priority} ({', '.join(spec.tasks)})",
                "check the task's reference acceleration and gains",
            )
        Gamma = Gamma + Gk
        Jbar = JpPhi.T @ Lam.inverse  # (3.36)
        Nk_term = Jbar @ Jprio
        N_prec = (np.eye(n) if N_prec is None else N_prec) - Nk_term  # (3.40)
        if not diagnostics:
            sigma = np.zeros(0)
            cond_J = float("nan")
        elif spec.dim and Lam.rank:
            # Singular values of J*_{k|prec(k)} from the eigenvalues of J* J*ᵀ (m × m).
            ev = eigvals_desc(Jprio @ Jprio.T)
            sigma = np.sqrt(np.maximum(ev, 0.0))
            cond_J = condition_top(sigma, Lam.rank)
        else:
            sigma = np.zeros(0)
            cond_J = float("inf")
        out.append(
            LevelSolution(
                spec=spec,
                Jstar=Jstar,
                Jprio=Jprio,
                Lambda=Lam,
                F=F,
                Gamma=Gk,
                cond_J=cond_J,
                cond_Lambda_inv=Lam.condition if diagnostics else float("nan"),
                scale=scale,
                singular_values=sigma,
                N=(np.eye(n) - Nk_term) if keep_null_spaces else None,
            )
        )
    return PrioritizedSolution(Gamma, out, np.eye(n) if N_prec is None else N_prec)


def macro_torques(support: Support, levels: Sequence[LevelSpec], *, rank_tol: float = 1e-10):
    """Non-prioritized whole-body control of all tasks as one macro task (2.71, 3.7).

    Returns:
        The :class:`PrioritizedSolution` of the single stacked level.
    """
    if not levels:
        return prioritized_torques(support, [], rank_tol=rank_tol)
    return prioritized_torques(support, [stack_levels(levels)], rank_tol=rank_tol)


def stack_levels(levels: Sequence[LevelSpec]) -> LevelSpec:
    """All levels as one macro task (2.71, 3.7): rows, references and names concatenated."""
    return LevelSpec(
        priority=min(s.priority for s in levels),
        tasks=tuple(t for s in levels for t in s.tasks),
        J=np.vstack([s.J for s in levels]),
        drift=np.concatenate([s.drift for s in levels]),
        a_ref=np.concatenate([s.a_ref for s in levels]),
        active=tuple(a for s in levels for a in s.active),
        rows=tuple(r for s in levels for r in s.rows),
    )


def residual_null_space(solution: PrioritizedSolution) -> np.ndarray:
    """N*_t, the null space left by all levels of ``solution`` (4.3), n × n (torque space:
    torques N*_tᵀ Γ_p produce no acceleration in any level)."""
    return solution.N_prec
