"""One step's hierarchy after its closed-form pass, in the coordinates the solvers use.

:func:`reduce` solves the equality hierarchy in closed form (:func:`hqp.kernels.closed_form`:
level 0's equalities, then each level in the null space of the levels above) and rewrites the
problem about that solution ``x_c``: ``x = x_c + B₀ δ`` with ``B₀`` an orthonormal basis of the
null space of the equalities. In δ every equality level ``k`` becomes ``R_k δ ≈ 0`` with ``R_k``
its reduced rows (full row rank, no row implied by the levels above: the implied part of a
level is constant on the optimal set of the levels above, whatever the inequalities do), and
the inequalities ``l − C x_c ≤ C B₀ δ ≤ u − C x_c``. When ``x_c`` satisfies every inequality it
is the lexicographic optimum (each level reached its unconstrained optimum): the *fast path*.

This is what makes a one-call hierarchical solver usable: a row that is implied by the levels
above but passed explicitly reaches the solver as rounding noise, which its independence tests
(e.g. DAQP's) may take for a direction, fixing internal forces at noise values.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import kernels
from .inequalities import Inequalities
from .layout import Step


@dataclass
class Reduced:
    """The hierarchy of one step about its closed-form solution.

    Attributes:
        x_closed: The closed-form (equality-only) solution ``x_c``.
        B0: Orthonormal basis of the null space of level 0's equalities (nx × n₀).
        rows: Reduced rows of every level (first ``ranks[k]`` rows of each level's range).
        offsets: Row range of each level in ``rows`` (as the step's ``A``).
        ranks: Rank of each level in the null space of the levels above.
        thresholds: Rank threshold of each level (``rank_tol·‖A_k‖_F``).
        singular_values: Each level's singular values in the null space above (diagnostics).
        rank0, residual0: Rank and residual of level 0's equalities.
        ineq: The inequalities in δ (names and groups of the step's).
        ineq_x: The inequalities in x (the step's own).
        closed_violation: Their largest violation at ``x_c`` (relative, as
            :meth:`Inequalities.violation`; −inf without rows).
    """

    x_closed: np.ndarray
    B0: np.ndarray
    rows: np.ndarray
    offsets: np.ndarray
    ranks: np.ndarray
    thresholds: np.ndarray
    singular_values: np.ndarray
    rank0: int
    residual0: float
    ineq: Inequalities
    ineq_x: Inequalities
    closed_violation: float = -np.inf

    @property
    def n(self) -> int:
        """Number of reduced coordinates δ."""
        return self.B0.shape[1]

    def level_rows(self, k: int) -> np.ndarray:
        """``R_k`` (rank × n₀)."""
        start = self.offsets[k]
        return self.rows[start : start + self.ranks[k]]

    def x(self, delta: np.ndarray) -> np.ndarray:
        """``x_c + B₀ δ``."""
        return self.x_closed + self.B0 @ delta

    def residual(self, k: int, delta: np.ndarray) -> float:
        """``‖R_k δ‖``: how far level k is from its unconstrained optimum (task units)."""
        R = self.level_rows(k)
        return float(np.linalg.norm(R @ delta)) if R.shape[0] else 0.0

    def with_inequalities(self, ineq_x: Inequalities) -> Reduced:
        """The same hierarchy with other level-0 inequalities (in x; e.g. relaxed bounds)."""
        CB, lo, up, worst = kernels.shift_inequalities(
            ineq_x.C, ineq_x.lower, ineq_x.upper, self.x_closed, self.B0
        )
        return replace(
            self, ineq=ineq_x.with_rows(CB, lo, up), ineq_x=ineq_x, closed_violation=worst
        )

    def violation(self) -> float:
        """Largest violation of an inequality at ``x_c`` (relative, see Inequalities)."""
        return self.closed_violation


def reduce(step: Step, *, rank_tol: float, spectra: bool) -> Reduced:
    """The closed-form pass of a step (see the module docstring)."""
    x, _, B0, _, rows, ranks, thresholds, sv, rank0, residual0 = kernels.closed_form(
        step.E, step.e, step.A, step.b, step.offsets, rank_tol, spectra
    )
    red = Reduced(
        x,
        B0,
        rows,
        step.offsets,
        ranks,
        thresholds,
        sv,
        int(rank0),
        float(residual0),
        step.ineq,
        step.ineq,
    )
    return red.with_inequalities(step.ineq)
