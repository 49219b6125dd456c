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

The recursion runs in one compiled kernel (:func:`analytic.kernels.recursion_kernel`) over the
levels stacked in one array (:class:`StackedLevels`); the controller keeps that array across
steps (:mod:`analytic.layout`) and only refills its numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from scenarios.feasibility import condition, unit_scaling

from .errors import NumericalFailure
from .kernels import recursion_kernel
from .linalg import PsdInverse, eigvals_desc, spectral_norm_sym
from .support import Support

_EMPTY = np.zeros(0)
_EMPTY.setflags(write=False)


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
        blocks: Row counts of the level's unit blocks, in row order (each task's
            :attr:`~scenarios.tasks.Task.unit_blocks`), for the feasibility diagnostics;
            empty: one block per ``rows`` part (or one for the whole level).
        operational: Whether the level holds an operational-space task: the feasibility
            cutoff on κ applies to it (a posture level and the constraint level are judged
            by their rank alone, :mod:`scenarios.feasibility`).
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
    blocks: tuple[int, ...] = ()
    operational: bool = True

    @property
    def dim(self) -> int:
        """Number of rows of the level."""
        return self.J.shape[0]

    @property
    def unit_blocks(self) -> tuple[int, ...]:
        """The row counts the feasibility diagnostics scale on their own
        (:func:`scenarios.feasibility.unit_scaling`)."""
        if self.blocks:
            return self.blocks
        if self.rows:
            return tuple(m for _, m in self.rows)
        return (self.dim,)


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
        cond_J: κ(D J*_{k|prec(k)}) over the kept rank (3.41), rows scaled per unit block
            (:mod:`scenarios.feasibility`: the thesis's κ for a level of one unit).
        cond_Lambda_inv: κ(D Λ*⁻¹_{k|prec(k)} D) over the kept rank (3.42, 5.25), the
            same scaling.
        scale: ‖J_k A⁻¹ J_kᵀ‖₂, the reference of the rank threshold (without diagnostics an
            upper bound, ‖A⁻¹‖_F ‖J_k‖_F², unless the exact value was needed).
        N: N*_{k|prec(k)} = I − J̄* J* (3.33), kept only on request.

    The arrays are views of the step's stacked results (one allocation per step).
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


class PrioritizedSolution:
    """Γ and the per-level quantities of one step.

    Attributes:
        Gamma: Γ (n, N·m).
        qdd: q̈ = B Γ + q̈_passive (2.24).
        achieved: The levels' task accelerations J q̈ + J̇v, rows stacked as the levels.
        N_prec: N*_prec after the last level (4.3), n × n, formed on first access as
            I − Σ_k J̄*_k J*_{k|prec(k)} (3.40).
        levels: One :class:`LevelSolution` per level, built on first access (with the
            spectra when the solution was computed with ``diagnostics``).
    """

    def __init__(self, support, stacked, raw, *, rank_tol: float, diagnostics: bool) -> None:
        _, self.Gamma, self.qdd, self.achieved, *self._raw = raw
        self._support, self._stacked = support, stacked
        self._rank_tol, self._diagnostics = rank_tol, diagnostics
        self._levels: list[LevelSolution] | None = None
        self._N_prec: np.ndarray | None = None

    @property
    def N_prec(self) -> np.ndarray:
        if self._N_prec is None:
            JJ, LL = self._raw[0], self._raw[2]
            JbarT = JJ[2].copy()
            off = self._stacked.offsets
            r1 = int(off[-1])
            if r1:  # the last non-empty level's J̄*ᵀ = Λ* J*_{k|prec} Φ* (not kept by the kernel)
                r0 = int(off[off < r1].max())
                JbarT[r0:r1] = LL[0, r0:r1, r0:r1] @ JJ[1, r0:r1] @ self._support.Phi
            self._N_prec = np.eye(self._support.n) - JbarT.T @ JJ[1]
        return self._N_prec

    @property
    def levels(self) -> list[LevelSolution]:
        if self._levels is None:
            self._levels = _level_solutions(
                self._stacked, self._raw, self._support.Ainv, self._rank_tol, self._diagnostics
            )
        return self._levels


@dataclass
class StackedLevels:
    """Levels stacked row-wise for the compiled recursion: level k owns the rows
    ``offsets[k]:offsets[k+1]`` of ``J``, ``drift``, ``a_ref`` and ``f_extra``.

    ``a_ref`` holds the motion part Ωm a_ref of hybrid levels and ``f_extra`` their force part
    Ωf F_ref (2.68); both are the plain reference and 0 for the others. The controller fills
    the arrays of one instance in place at every step (:mod:`analytic.layout`); the
    ``specs`` then are views of them.
    """

    specs: tuple[LevelSpec, ...]
    J: np.ndarray
    drift: np.ndarray
    a_ref: np.ndarray
    f_extra: np.ndarray
    offsets: np.ndarray

    @classmethod
    def of(cls, levels: Sequence[LevelSpec], nv: int) -> StackedLevels:
        """Stack ``levels`` (highest priority first) into new arrays."""
        specs = tuple(levels)
        offsets = np.zeros(len(specs) + 1, dtype=np.int64)
        offsets[1:] = np.cumsum([s.dim for s in specs])
        if not specs:
            z = np.zeros(0)
            return cls(specs, np.zeros((0, nv)), z, z, z, offsets)
        a_ref, f_extra = [], []
        for s in specs:
            if s.Omega_f is None:
                a_ref.append(np.atleast_1d(s.a_ref))
                f_extra.append(np.zeros(s.dim))
            else:  # hybrid force/position control (2.68)
                a_ref.append(s.a_ref - s.Omega_f @ s.a_ref)
                f_extra.append(s.Omega_f @ s.F_ref)
        return cls(
            specs,
            np.ascontiguousarray(np.vstack([s.J for s in specs]), dtype=float),
            np.concatenate([np.atleast_1d(s.drift) for s in specs]).astype(float),
            np.concatenate(a_ref).astype(float),
            np.concatenate(f_extra).astype(float),
            offsets,
        )

    def with_top(self, top: LevelSpec) -> StackedLevels:
        """A new stack with ``top`` (the constraint level, no hybrid part) above these."""
        m = top.dim
        return StackedLevels(
            (top, *self.specs),
            np.vstack([top.J, self.J]),
            np.concatenate([top.drift, self.drift]),
            np.concatenate([top.a_ref, self.a_ref]),
            np.concatenate([np.zeros(m), self.f_extra]),
            np.concatenate([[0], self.offsets + m]).astype(np.int64),
        )


def prioritized_torques(
    support: Support,
    levels: Sequence[LevelSpec] | StackedLevels,
    *,
    rank_tol: float = 1e-10,
    keep_null_spaces: bool = False,
    diagnostics: bool = True,
) -> PrioritizedSolution:
    """Γ = Σ_k J*ᵀ_{k|prec(k)} F_k (3.30) for levels given from the highest priority down.

    Args:
        support: The support quantities at this state.
        levels: Levels, highest priority first (or already stacked).
        rank_tol: Eigenvalues of Λ*⁻¹_{k|prec(k)} ≤ rank_tol·‖J_k A⁻¹ J_kᵀ‖₂ count as zero.
        keep_null_spaces: Store N*_{k|prec(k)} (3.33) in each level (for checks of A.1).
        diagnostics: Compute each level's spectrum (κ(Λ*⁻¹), κ(J*) with the rows scaled per
            unit block as :mod:`scenarios.feasibility` defines them, eigenvalues and the
            exact rank threshold for the reports). When False, Γ and the ranks are the same (the
            rank is certified by a Cholesky factor, falling back to the eigen decomposition)
            but ``cond_J`` and ``cond_Lambda_inv`` are NaN, ``scale`` and the threshold are
            upper bounds unless the eigen route was taken, and the eigenvalues are computed
            only if accessed.

    Returns:
        The :class:`PrioritizedSolution` (Γ in N·m, actuated-joint order); its ``qdd`` and
        ``achieved`` are q̈ = B Γ + q̈_passive and the levels' J q̈ + J̇v (stacked rows).

    Raises:
        NumericalFailure: A level's control force is not finite.
    """
    stacked = levels if isinstance(levels, StackedLevels) else StackedLevels.of(levels, support.nv)
    raw = recursion_kernel(
        support._K,
        support.Ainv,
        support.Phi,
        support.Phi_inv.inverse,
        stacked.J,
        stacked.offsets,
        stacked.drift,
        stacked.a_ref,
        stacked.f_extra,
        float(rank_tol),
        bool(keep_null_spaces),
    )
    failed = raw[0]
    if failed == len(stacked.specs):
        raise NumericalFailure("Γ or q̈")
    if failed >= 0:
        spec = stacked.specs[failed]
        raise NumericalFailure(
            f"the control force of level {spec.priority} ({', '.join(spec.tasks)})",
            "check the task's reference acceleration and gains",
        )
    return PrioritizedSolution(support, stacked, raw, rank_tol=rank_tol, diagnostics=diagnostics)


def _level_solutions(
    stacked: StackedLevels, raw: list, Ainv: np.ndarray, rank_tol: float, diagnostics: bool
) -> list[LevelSolution]:
    """The :class:`LevelSolution` s of the recursion's stacked outputs ``raw`` (views)."""
    JJ, F, LL, G, info, N_levels = raw
    Jstar, Jprio, Lam, Lam_inv = JJ[0], JJ[1], LL[0], LL[1]
    ranks, thresholds, scales = info[0].astype(int).tolist(), info[1], info[2]
    out: list[LevelSolution] = []
    off = stacked.offsets.tolist()
    nan = math.nan
    keep = N_levels.shape[0] > 0
    for k, spec in enumerate(stacked.specs):
        r0, r1 = off[k], off[k + 1]
        rank = ranks[k]
        block = Lam_inv[r0:r1, r0:r1]
        if diagnostics:
            J = spec.J
            Lambda, scale, sigma, cond_J, cond_Lambda_inv = _spectrum(
                Lam[r0:r1, r0:r1],
                block,
                J @ Ainv @ J.T,
                Jprio[r0:r1],
                rank,
                rank_tol,
                spec.unit_blocks,
            )
        else:
            Lambda = PsdInverse(Lam[r0:r1, r0:r1], rank, None, float(thresholds[k]), None, block)
            scale, sigma, cond_J, cond_Lambda_inv = float(scales[k]), _EMPTY, nan, nan
        out.append(
            LevelSolution(
                spec=spec,
                Jstar=Jstar[r0:r1],
                Jprio=Jprio[r0:r1],
                Lambda=Lambda,
                F=F[r0:r1],
                Gamma=G[k],
                cond_J=cond_J,
                cond_Lambda_inv=cond_Lambda_inv,
                scale=scale,
                singular_values=sigma,
                N=N_levels[k] if keep else None,
            )
        )
    return out


def _spectrum(Lam, Lambda_inv, JAJ, Jprio, rank: int, rank_tol: float, blocks):
    """A level's diagnostics: (the :class:`PsdInverse` with eigenvalues and the exact
    threshold rank_tol·‖J A⁻¹ Jᵀ‖₂, that scale, σ(J*_{k|prec(k)}), then κ(D J*_{k|prec(k)})
    (3.41) and κ(D Λ*⁻¹_{k|prec(k)} D) (3.42) with D the unit-block scaling of
    :func:`scenarios.feasibility.unit_scaling` from J A⁻¹ Jᵀ)."""
    m = Lambda_inv.shape[0]
    if m == 0:
        empty = PsdInverse(Lam, 0, _EMPTY, 0.0, np.zeros((0, 0)), Lambda_inv)
        return empty, 0.0, _EMPTY, math.inf, math.inf
    eigenvalues = np.maximum(eigvals_desc(Lambda_inv), 0.0)
    scale = spectral_norm_sym(JAJ)
    threshold = rank_tol * max(scale, 0.0)
    if not threshold > 0.0:
        threshold = np.finfo(float).tiny
    Lambda = PsdInverse(Lam, rank, eigenvalues, threshold, None, Lambda_inv)
    if not rank:
        return Lambda, scale, _EMPTY, math.inf, math.inf
    # Singular values of J*_{k|prec(k)} from the eigenvalues of J* J*ᵀ (m × m).
    gram = Jprio @ Jprio.T
    sigma2 = np.maximum(eigvals_desc(gram), 0.0)
    d = unit_scaling(JAJ, blocks)
    cond_J = condition(gram, d, rank, root=True, eigenvalues=sigma2)
    cond_Lambda_inv = condition(Lambda_inv, d, rank, eigenvalues=eigenvalues)
    return Lambda, scale, np.sqrt(sigma2), cond_J, cond_Lambda_inv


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
        blocks=tuple(b for s in levels for b in s.unit_blocks),
        operational=any(s.operational for s in levels),
    )


def residual_null_space(solution: PrioritizedSolution) -> np.ndarray:
    """N*_t, the null space left by all levels of ``solution`` (4.3), n × n (torque space:
    torques N*_tᵀ Γ_p produce no acceleration in any level)."""
    return solution.N_prec
