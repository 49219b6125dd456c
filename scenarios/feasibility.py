"""A priority level's feasibility from its condition numbers (dissertation 3.41–3.42,
5.25–5.26): one definition, used by both controllers' level reports.

Sentis measures how feasible level k is under the supports and the levels above with
κ(J*_{k|prec(k)}) = σ₁/σ_dim(k) of its prioritized Jacobian (3.41) or κ(Λ*⁻¹_{k|prec(k)}) of
its prioritized inverse inertia (3.42; under constraints 5.25, balance 5.26; cutoff 20 on
the latter, §5.1.4): both grow without bound as the level loses a direction. That reads
feasibility only for a level in one unit. Where a level stacks rows of different units (the
COG in m with the centroidal angular momentum in kg·m²/s, a pose's m and rad, two tasks of
one priority), changing a unit (rows J_b → c J_b) scales that block of Λ*⁻¹ by c², so κ
measures the units (``docs/outputs.md`` has the numbers of the README's balance level).

**Scaling.** Each *unit block* b of a level — a task, or the rows of one unit within it
(:attr:`scenarios.tasks.Task.unit_blocks`) — is scaled by ``d_b = ‖J_b A⁻¹ J_bᵀ‖₂^{-1/2}``,
the inverse square root of its own *unconstrained* inverse inertia's norm (A the joint-space
inertia; 1 for a block of zero rows), and the condition numbers are those of ``D J*`` and
``D Λ*⁻¹ D`` with ``D = diag(d_b I_b)`` (:func:`unit_scaling`, :func:`condition`):

- a change of a block's units, J_b → c J_b, gives d_b/|c|, so ``D J*`` and ``D Λ*⁻¹ D`` —
  both κ, and the flags — do not change; nor does a rotation of the world frame (one norm
  per block, not per row); a task's weight is such a scaling too;
- a level of one block gets one scalar: its κ is the thesis's κ, unchanged;
- the reference is the unconstrained quantity, which §5.1.4 observes to "stay within
  bounds" while the prioritized one grows: the scaled κ still grows when the level's own
  Jacobian turns singular (a stretched leg) or when the supports or the levels above take a
  direction from it. Only the dependence on units goes.

**Rank.** A level of ``m`` rows can have at most ``available`` = rank Φ* − Σ_{i<k} rank_i
directions: what the supports and the levels above leave (their ranks). A rank below ``m``
is then either

- *structural*, when ``rank = available < m`` (a whole-body posture under the supports and
  the higher levels): the level has every
  direction it can have, σ_dim(k) of 3.41 is zero by construction and the measure does not
  apply — :attr:`LevelStatus.RANK_DEFICIENT`, feasible, with κ reported over the kept rank;
- a *lost direction*, when ``rank < min(m, available)``: the level's own Jacobian is
  singular, or it conflicts with the supports or the levels above (a task on a support
  foot, a task repeated below itself, COG acceleration in free flight) —
  :attr:`LevelStatus.INFEASIBLE`.

A level with every row (``rank = m``) is infeasible when its κ exceeds the cutoff — if it
holds an operational-space task. The thesis applies the measure to tasks and balance (5.25,
5.26); a joint-space level (a posture, the effort criterion: :attr:`Task.joint_space
<scenarios.tasks.Task.joint_space>`) is controllable in every direction it has rank in, and
its κ only spreads the joints' inertias (hips against wrists, far beyond any cutoff where
nothing is infeasible) — so such a level, like the analytic controller's constraint level,
is judged by its rank alone (its κ is reported).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .command import LevelStatus


def unit_scaling(reference: np.ndarray, blocks: Sequence[int]) -> np.ndarray:
    """The row scaling ``d`` (m) of a level: ``‖R_bb‖₂^{-1/2}`` on each unit block b of the
    unconstrained inverse inertia ``R = J A⁻¹ Jᵀ`` (m × m, task units² per N or N·m),
    blocks given by their row counts in row order (they sum to m); 1 on a block whose
    ``R_bb`` is zero (zero rows: nothing to scale). A level of one block gets ones: one
    scalar changes no κ."""
    m = reference.shape[0]
    if sum(blocks) != m:
        raise ValueError(f"unit blocks {tuple(blocks)} do not cover {m} rows")
    d = np.ones(m)
    if len(blocks) == 1:
        return d
    start = 0
    for size in blocks:
        block = reference[start : start + size, start : start + size]
        if size == 1:
            value = abs(float(block[0, 0]))
        else:
            value = float(np.linalg.eigvalsh(0.5 * (block + block.T))[-1])
        if value > 0.0 and math.isfinite(value):
            d[start : start + size] = 1.0 / math.sqrt(value)
        start += size
    return d


def condition(
    gram: np.ndarray,
    d: np.ndarray,
    rank: int,
    *,
    root: bool = False,
    eigenvalues: np.ndarray | None = None,
) -> float:
    """κ of ``D G D`` over its ``rank`` largest eigenvalues: κ(D Λ*⁻¹ D) for ``G = Λ*⁻¹``
    (3.42), or with ``root`` κ(D J*) = √(λ₁/λ_rank) for ``G = J* J*ᵀ`` (3.41). inf when the
    rank is 0 or the rank-th eigenvalue is not positive. ``eigenvalues``: G's own,
    descending, when known — they give κ directly where D is one scalar (one unit block)."""
    if rank <= 0 or gram.shape[0] == 0:
        return math.inf
    if eigenvalues is not None and d.size and float(d.max()) == float(d.min()):
        w = eigenvalues
    else:
        scaled = gram * np.outer(d, d)
        w = np.linalg.eigvalsh(0.5 * (scaled + scaled.T))[::-1]
    low = float(w[min(rank, w.size) - 1])
    if not low > 0.0:
        return math.inf
    ratio = float(w[0]) / low
    return math.sqrt(ratio) if root else ratio


@dataclass(frozen=True)
class Assessment:
    """A level's structural verdict: ``status`` (``SOLVED``, ``RANK_DEFICIENT`` or
    ``INFEASIBLE``; a controller overrides it with what its solve did), ``feasible`` and a
    ``note`` saying why (empty when solved)."""

    status: LevelStatus
    feasible: bool
    note: str = ""


def assess(
    *,
    rows: int,
    rank: int,
    available: int,
    kappa: float,
    cutoff: float,
    kappa_name: str = "Λ*⁻¹",
    supports_remove: int = 0,
    above: int = 0,
    operational: bool = True,
) -> Assessment:
    """Classify a level (see the module docstring).

    Args:
        rows: The level's equality rows m.
        rank: Its rank under the supports and the levels above.
        available: The directions those leave it (rank Φ* − Σ ranks above).
        kappa: Its scaled condition number (the one the cutoff applies to).
        cutoff: κ above which a full-rank level is infeasible (thesis: 20 on κ(Λ*⁻¹)).
        kappa_name: What ``kappa`` is of, for the note (``"Λ*⁻¹"`` or ``"J*"``).
        supports_remove: Directions the supports remove from the actuated space (n − rank
            Φ*; 6 in double support, 0 in single support and free flight), for the note.
        above: Σ ranks of the levels above, for the note.
        operational: Whether the level holds an operational-space task (the κ cutoff
            applies); False for a level of joint-space tasks or constraints (rank only).
    """
    if rows == 0:
        return Assessment(LevelStatus.SOLVED, True)
    expected = max(0, min(rows, available))
    if rank < expected:
        if rank == 0:
            why = (
                f"rank 0 of {rows}: uncontrollable under the supports and the levels above "
                f"({expected} directions expected; no torque is applied for it)"
            )
        else:
            why = (
                f"rank {rank} of {rows}, {expected} expected: a direction lost (its Jacobian "
                "is singular, or it conflicts with the supports or the levels above)"
            )
        return Assessment(LevelStatus.INFEASIBLE, False, why)
    if rank < rows:
        if not above:
            cause = "supports"
        elif not supports_remove:
            cause = "levels above"
        else:
            cause = "supports and levels above"
        left = "no direction left" if rank == 0 else f"met in the {rank} directions left"
        return Assessment(
            LevelStatus.RANK_DEFICIENT, True, f"rank {rank} of {rows} ({cause}): {left}"
        )
    if operational and kappa > cutoff:
        note = f"κ({kappa_name}) = {kappa:.3g} exceeds the cutoff {cutoff:g}"
        return Assessment(LevelStatus.INFEASIBLE, False, note)
    return Assessment(LevelStatus.SOLVED, True)
