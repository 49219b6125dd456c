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
        targets: The value each reduced row is driven to (0: the level's unconstrained
            optimum; a robust step fixes a damped level at its achieved value).
        scales: ``‖b_k‖`` of each level: the magnitude of what it asks (task units).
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
    targets: np.ndarray | None = None
    scales: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.targets is None:
            self.targets = np.zeros(self.rows.shape[0])
        if self.scales is None:
            self.scales = np.zeros(len(self.ranks))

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

    def level_targets(self, k: int) -> np.ndarray:
        """The targets of ``R_k`` (0 unless :meth:`with_target`)."""
        start = self.offsets[k]
        return self.targets[start : start + self.ranks[k]]

    def residual(self, k: int, delta: np.ndarray) -> float:
        """``‖R_k δ − t_k‖``: how far level k is from its target — its unconstrained optimum
        unless :meth:`with_target` moved it (task units)."""
        R = self.level_rows(k)
        return float(np.linalg.norm(R @ delta - self.level_targets(k))) if R.shape[0] else 0.0

    def with_target(self, k: int, value: np.ndarray) -> Reduced:
        """The same hierarchy with level k driven to ``value`` (its reduced rows' values)."""
        targets = self.targets.copy()
        start = self.offsets[k]
        targets[start : start + self.ranks[k]] = value
        return replace(self, targets=targets)

    def above(self, k: int) -> Reduced:
        """Only the levels before k."""
        ranks = self.ranks.copy()
        ranks[k:] = 0
        return replace(self, ranks=ranks)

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

    def hold_active(
        self, delta: np.ndarray, *, rank_tol: float, tol: float = 1e-6
    ) -> np.ndarray | None:
        """The equality hierarchy (every level driven to its target) with the rows active at
        ``delta`` held at their bounds, in closed form (:func:`hqp.kernels.closed_form` in δ);
        rows that point violates join the active set, up to three rounds. None when no such
        point satisfies every row (within ``tol·1e-3`` relative).

        Args:
            delta: The point whose active rows (within ``tol·(1 + |bound|)``) are held.
            rank_tol: As the closed-form pass.
        """
        ineq = self.ineq
        if not ineq.size:
            return kernels.closed_form(
                np.zeros((0, self.n)),
                np.zeros(0),
                self.rows,
                self.targets,
                self.offsets,
                rank_tol,
                False,
            )[0]
        y = ineq.C @ delta
        with np.errstate(invalid="ignore"):
            up = y >= ineq.upper - tol * (1.0 + np.abs(ineq.upper))
            lo = (y <= ineq.lower + tol * (1.0 + np.abs(ineq.lower))) & ~up
        for _ in range(3):
            active = up | lo
            E = np.ascontiguousarray(ineq.C[active])
            e = np.where(up, ineq.upper, ineq.lower)[active]
            point = kernels.closed_form(
                E, e, self.rows, self.targets, self.offsets, rank_tol, False
            )[0]
            y = ineq.C @ point
            scale = 1e-3 * tol
            with np.errstate(invalid="ignore"):
                over = y - ineq.upper > scale * (1.0 + np.abs(ineq.upper))
                under = ineq.lower - y > scale * (1.0 + np.abs(ineq.lower))
            if not (over.any() or under.any()):
                return point
            up, lo = up | over, (lo | under) & ~(up | over)
        return None

    def polish(
        self, delta: np.ndarray, *, rank_tol: float, tol: float = 1e-6
    ) -> tuple[np.ndarray, bool]:
        """The exact strict optimum on the active set of an approximate one.

        A hierarchical solver that meets its levels up to a bias (DAQP's soft weights) finds
        the active rows; with those rows held at their bounds, the equality hierarchy has the
        same optimum (at the true optimum the active rows are at their bounds, and near it
        the others do not matter: the problem is convex), so its closed form
        (:meth:`hold_active`) is the optimum to rounding.

        Args:
            delta: The approximate optimum.
            rank_tol: As the closed-form pass.
            tol: Rows within ``tol·(1 + |bound|)`` of a bound are active; the polished point
                may exceed a bound by ``tol·1e-3`` relative.

        Returns:
            ``(delta, trusted)``. The comparison with ``delta`` is lexicographic, level by
            level: a level may come out a little worse (``100·tol`` relative) without
            deciding — the approximation met the levels above it only up to its bias, which
            left that level a little more room. When the polished point is clearly worse the
            approximation is kept; when it is clearly *better* — by 1 % of what the level asks,
            ``‖b_k‖``, far beyond the solver's bias — the approximation had missed a level, so
            its active set is not to be trusted either: ``trusted`` is False and the caller
            should solve the step another way.
        """
        polished = self.hold_active(delta, rank_tol=rank_tol, tol=tol)
        if polished is None:
            return delta, True
        for k in range(len(self.ranks)):  # lexicographic: the first clear difference decides
            before, after = self.residual(k, delta), self.residual(k, polished)
            if after < before - 1e-2 * (1.0 + self.scales[k]):
                return polished, False
            if after < before - tol * (1.0 + before):
                break
            if after > before + 100.0 * tol * (1.0 + before):
                return delta, True
        return polished, True


def reduce(step: Step, *, rank_tol: float, spectra: bool = False) -> Reduced:
    """The closed-form pass of a step (see the module docstring); ``spectra`` also fills
    every level's singular values (diagnostics: :mod:`hqp.reports` asks for them)."""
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
        scales=np.array(
            [
                np.linalg.norm(step.b[a:b])
                for a, b in zip(step.offsets[:-1], step.offsets[1:], strict=True)
            ]
        ),
    )
    return red.with_inequalities(step.ineq)
