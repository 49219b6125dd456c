"""Sentis's prioritized quantities of each task level, from the QP's own step (diagnostics).

The level reports give κ(J*_{k|prec(k)}) and κ(Λ*⁻¹_{k|prec(k)}) as the thesis defines them
(3.14, 3.19, 3.41–3.42) so that both controllers report the same numbers for the same level;
the QP's own null-space bases are Euclidean in ``x = [q̈; y]``, a different metric, so they are
rebuilt here in the dynamically consistent one from the step's level-0 equalities alone (no
pseudo-inverse of Φ*):

- The q̈ part of the null space of level 0's equalities (the unactuated dynamics and the
  contact accelerations, :mod:`hqp.layout`), ``V₀ = range(B₀[:nv])``, is the set of
  accelerations torques can produce under the supports: range(A⁻¹ (S Ns)ᵀ), of dimension
  rank Φ*. ``Z₀`` is a basis of it orthonormal in the inertia metric (``Z₀ᵀ A Z₀ = I``),
  so that ``A⁻¹ (S Ns)ᵀ Φ*⁺ (S Ns) A⁻¹ = Z₀ Z₀ᵀ``.
- The torque that produces an acceleration of V₀ with the least norm (no internal-force
  component: in range Φ*) is ``C⁺`` of ``C = A⁻¹ (S Ns)ᵀ``: here the torques ``T x`` of the
  null-space directions, minus their projection on those of pure internal forces (q̈ = 0).
- Level k's directions ``Z_k`` (inertia-orthonormal) are those of ``Z_{k−1}`` its predecessor
  does not use: ``G_k = J_k Z_k`` and, removing the level's first ``rank_k`` right singular
  vectors, the next level's. Then ``Λ*⁻¹_{k|prec(k)} = G_k G_kᵀ`` and
  ``J*_{k|prec(k)} = G_k (C⁺ Z_k)ᵀ`` (m × n, the torque-space prioritized Jacobian).

The ranks are the QP's own (``Reduced.ranks``), so ``available`` — the directions left to a
level: rank Φ* − Σ ranks above — follows its rank decisions. The κ's are then formed with
the unit-block scaling of :mod:`scenarios.feasibility` (from ``J_k A⁻¹ J_kᵀ``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenarios.feasibility import condition, unit_scaling


@dataclass(frozen=True)
class LevelConditioning:
    """One task level's feasibility inputs (:func:`scenarios.feasibility.assess`).

    Attributes:
        cond_J: κ(D J*_{k|prec(k)}) over the level's rank (3.41), rows scaled per unit block.
        cond_Lambda_inv: κ(D Λ*⁻¹_{k|prec(k)} D) over its rank (3.42), the same scaling.
        available: Directions the supports and the levels above leave it.
        above: Σ ranks of the task levels above.
    """

    cond_J: float
    cond_Lambda_inv: float
    available: int
    above: int


class PrioritizedSpaces:
    """The supports' acceleration space of a step, consumed level by level (see the module
    docstring).

    Args:
        M: Joint-space inertia (nv × nv).
        B0: Orthonormal basis of the null space of level 0's equalities (nx × n₀).
        T: Torques of x, ``τ = T x + t0`` (n × nx).
        rank_tol: Relative threshold of the q̈ part of ``B0``'s rank (rank Φ*).

    Attributes:
        phi_rank: rank Φ*, the dimension of the acceleration space.
        removed: The directions the supports take from the actuated space (n − rank Φ*).
    """

    def __init__(self, M: np.ndarray, B0: np.ndarray, T: np.ndarray, *, rank_tol: float):
        nv, n = M.shape[0], T.shape[0]
        U, s, Vt = np.linalg.svd(B0[:nv], full_matrices=True)  # Vt: every δ direction
        r = int(np.count_nonzero(s > rank_tol * max(float(s[0]), 1e-300))) if s.size else 0
        self.phi_rank, self.removed = r, n - r
        torques = T @ B0  # n × n₀
        per_coordinate = torques @ (Vt[:r].T / s[:r])  # τ of the q̈ = U[:, :r] a directions
        internal = torques @ Vt[r:].T  # τ of the directions with q̈ = 0 (internal forces)
        if internal.shape[1]:  # their range, then the part of τ orthogonal to it
            Ui, si, _ = np.linalg.svd(internal, full_matrices=False)
            basis = Ui[:, si > rank_tol * max(float(si[0]), 1e-300)] if si.size else Ui[:, :0]
            per_coordinate -= basis @ (basis.T @ per_coordinate)
        V = U[:, :r]
        if r:
            Linv_t = np.linalg.inv(np.linalg.cholesky(V.T @ M @ V)).T
            self._Z = V @ Linv_t  # V L⁻ᵀ: Zᵀ M Z = I
            self._Tz = per_coordinate @ Linv_t  # C⁺ Z
        else:  # the supports fix every acceleration
            self._Z, self._Tz = np.zeros((nv, 0)), np.zeros((n, 0))
        self._Minv = np.linalg.inv(M)
        self._above = 0

    def level(self, J: np.ndarray, rank: int, blocks) -> LevelConditioning:
        """Level k's κ's from its rows ``J`` (m × nv, task units) and its rank, with its unit
        ``blocks``; then its directions are removed for the levels below."""
        Z, Tz = self._Z, self._Tz
        available, above = Z.shape[1], self._above
        if J.shape[0] == 0:
            return LevelConditioning(float("nan"), float("nan"), available, above)
        G = J @ Z  # Λ*⁻¹_{k|prec(k)} = G Gᵀ
        rank = min(rank, *G.shape)
        Jstar = G @ Tz.T  # J*_{k|prec(k)}
        d = unit_scaling(J @ self._Minv @ J.T, blocks)
        _, s, Vt = np.linalg.svd(G, full_matrices=True)
        lam = np.zeros(G.shape[0])
        lam[: s.size] = s * s  # the eigenvalues of G Gᵀ
        out = LevelConditioning(
            condition(Jstar @ Jstar.T, d, rank, root=True),
            condition(G @ G.T, d, rank, eigenvalues=lam),
            available,
            above,
        )
        if rank:
            keep = Vt[rank:].T
            self._Z, self._Tz = Z @ keep, Tz @ keep
            self._above += rank
        return out
