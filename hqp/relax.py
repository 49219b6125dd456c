"""Level 0 made feasible again: the least violation of its inequality families, in order.

When the hard rows of a control step have no common solution (a foot that already rocks, a
joint moving too fast toward its limit for the viability bound, a torque limit below what the
contact needs), dropping every inequality throws away the ones that could still hold. Instead
the families are taken in :data:`ORDER` (kept hardest first) and each one is made as feasible
as the families before it allow: with ``x = x₀ + B₀ w`` on the equalities,

.. math::  \\min_{w, s \\ge 0} \\|s\\|^2 + ε\\|w\\|^2 \\quad\\text{s.t.}\\quad
           l_g − s \\le \\hat C_g x \\le u_g + s, \\qquad l_h \\le C_h x \\le u_h \\;(h \\text{ before } g),

with the rows ``\\hat C_g`` normalized in the reduced space. The achieved values become the
family's bounds where they lie outside them, so the cascade then runs on a feasible level 0
that differs from the original only where it had to (the elastic mode of Gill, Murray,
Saunders, "SNOPT", SIAM Review 2005, applied family by family as the inequality levels of
Escande, Mansard, Wieber, IJRR 2014).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .inequalities import Inequalities
from .kernels import equality_elimination
from .solvers import Backend

# Kept hardest first: an actuator cannot exceed its limit, a sole that leaves its wrench cone
# slips or tips, an obstacle distance is a safety margin, and the joint bounds at the
# acceleration level are conservative (viability with a chosen deceleration), as are the
# support's rows (the contacts at nominal load, without angular momentum: hqp.families.support).
ORDER = ("torque", "contact", "obstacle", "joint", "support")
_EPS = 1e-8  # weight of ‖w‖² (makes the QP strictly convex; tiny against unit slacks)


@dataclass(frozen=True)
class Relaxation:
    """The relaxed inequalities of one step and what had to give.

    Attributes:
        ineq: The rows with relaxed bounds (names and families unchanged).
        relaxed: ``(row name, amount)`` per relaxed row side, largest first; amounts in the
            row's own units (N·m for torques, rad/s² for joint bounds, N for forces scaled
            by the robot mass as in :mod:`hqp.layout`).
    """

    ineq: Inequalities
    relaxed: tuple[tuple[str, float], ...]

    def summary(self, count: int = 3) -> str:
        """The largest relaxations, e.g. ``"right_knee_joint:viability_upper by 12.3"``."""
        shown = [f"{name} by {amount:.3g}" for name, amount in self.relaxed[:count]]
        more = len(self.relaxed) - count
        return ", ".join(shown) + (f" and {more} more" if more > 0 else "")


def least_violation(
    E: np.ndarray,
    e: np.ndarray,
    ineq: Inequalities,
    backend: Backend,
    *,
    rank_tol: float = 1e-9,
    margin: float = 1e-4,
    tol: float = 1e-9,
) -> Relaxation | None:
    """Relax level 0's inequality families in :data:`ORDER` until it is feasible.

    Args:
        E, e: Level-0 equalities ``E x = e``.
        ineq: Its inequalities, with ``groups`` naming the families.
        backend: QP backend (the controller's).
        rank_tol: Rank threshold of ``E`` (relative to ``‖E‖_F``).
        margin: Relaxed bounds lie ``margin·(1 + |bound|)`` beyond the achieved values, so the
            cascade's QPs start strictly feasible (a relaxed level 0 is often a thin set
            around a vertex; 1e-6 left quadprog declaring its task levels infeasible).
        tol: Rows violated by less than ``tol·(1 + |bound|)`` count as satisfied.

    Returns:
        The :class:`Relaxation`, or None when a slack QP fails (the caller then falls back).
    """
    x0, B0, _, _ = equality_elimination(E, e, rank_tol)  # an Elimination
    lower, upper = ineq.lower.copy(), ineq.upper.copy()
    C = ineq.C
    r = B0.shape[1]
    held = np.zeros(C.shape[0], dtype=bool)  # rows of the families already settled
    amounts_lo = np.zeros(C.shape[0])
    amounts_up = np.zeros(C.shape[0])
    # The rows in the reduced space, normalized there; rows the equalities fix are left out.
    CB = C @ B0
    Cx0 = C @ x0
    norms = np.sqrt(np.einsum("ij,ij->i", CB, CB))
    live = norms > 1e-12 * max(1.0, float(norms.max(initial=0.0)))
    for family in ORDER:
        rows = ineq.groups.get(family)
        if rows is None or rows.stop <= rows.start:
            continue
        idx = np.arange(rows.start, rows.stop)
        g = idx[live[idx]]
        h = np.flatnonzero(held & live)
        m = g.size
        # Variables z = [w (r); s (m)].
        inv_g, inv_h = 1.0 / norms[g], 1.0 / norms[h]
        Cg = CB[g] * inv_g[:, None]
        lo_g, up_g = (lower[g] - Cx0[g]) * inv_g, (upper[g] - Cx0[g]) * inv_g
        Ch = CB[h] * inv_h[:, None]
        lo_h, up_h = (lower[h] - Cx0[h]) * inv_h, (upper[h] - Cx0[h]) * inv_h
        A = np.block(
            [
                [Cg, np.eye(m)],
                [Cg, -np.eye(m)],
                [np.zeros((m, r)), np.eye(m)],
                [Ch, np.zeros((h.size, m))],
            ]
        )
        inf = np.full(m, np.inf)
        lo = np.concatenate([lo_g, -inf, np.zeros(m), lo_h])
        up = np.concatenate([inf, up_g, inf, up_h])
        H = np.diag(np.concatenate([np.full(r, _EPS), np.ones(m)]))
        qp = backend.solve(("least_violation", family), H, np.zeros(r + m), A, lo, up, None)
        if not qp.ok:
            return None
        x = x0 + B0 @ qp.x[:r]
        y = C[idx] @ x
        pad_lo = margin * (1.0 + np.abs(lower[idx]))
        pad_up = margin * (1.0 + np.abs(upper[idx]))
        with np.errstate(invalid="ignore"):  # beyond the solvers' tolerance: relaxed
            below = lower[idx] - y > tol * (1.0 + np.abs(lower[idx]))
            above = y - upper[idx] > tol * (1.0 + np.abs(upper[idx]))
        amounts_lo[idx[below]] = lower[idx[below]] - y[below]
        amounts_up[idx[above]] = y[above] - upper[idx[above]]
        lower[idx[below]] = y[below] - pad_lo[below]
        upper[idx[above]] = y[above] + pad_up[above]
        held[idx] = True
    relaxed = ineq.with_bounds(lower, upper)
    out = [(ineq.lower_names[i], float(amounts_lo[i])) for i in np.flatnonzero(amounts_lo)]
    out += [(ineq.upper_names[i], float(amounts_up[i])) for i in np.flatnonzero(amounts_up)]
    out.sort(key=lambda item: -item[1])
    return Relaxation(relaxed, tuple(out))
