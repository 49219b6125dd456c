"""One step's hierarchy after its closed-form pass, in the coordinates the solvers use.

:func:`reduce` solves the equality hierarchy in closed form (:func:`hqp.kernels.closed_form`:
level 0's equalities, then each level in the null space of the levels above) and rewrites the
problem about that solution ``x_c``: ``x = x_c + B₀ δ`` with ``B₀`` an orthonormal basis of the
null space of the equalities. In δ every equality level ``k`` becomes ``R_k δ ≈ 0`` with ``R_k``
its reduced rows (full row rank, no row implied by the levels above: the implied part of a
level is constant on the optimal set of the levels above, whatever the inequalities do), and
the inequalities ``l − C x_c ≤ C B₀ δ ≤ u − C x_c``. A level may also hold soft inequality rows
(its bound tasks, :mod:`hqp.families.bounds`), ``l_k − G_k x_c ≤ G_k B₀ δ ≤ u_k − G_k x_c``: the level then
minimizes ``‖R_k δ − t_k‖² + ‖v_k‖²`` over the slacks ``v_k`` that bring its rows inside their
intervals (their squared violation), and the levels below keep its optimal set — ``R_k δ`` at
its achieved value, each bound row's interval widened to the value it reached where it is
violated (Escande, Mansard, Wieber, IJRR 2014, §III: on a level's optimal set the equality
values and the violation of each row are constant, since both terms are strictly convex in
them outside the interval). When ``x_c`` satisfies every inequality, soft rows included, it is
the lexicographic optimum (each level reached its unconstrained optimum): the *fast path*.

This is what makes a one-call hierarchical solver usable: a row that is implied by the levels
above but passed explicitly reaches the solver as rounding noise, which its independence tests
(e.g. DAQP's) may take for a direction, fixing internal forces at noise values.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from . import passes, reduced_rows
from .inequalities import Inequalities, reached, stacked_labels
from .layout import Step
from .passes import ClosedForm, PassState
from .records import Deferred


class SoftStack(NamedTuple):
    """Every level's soft rows stacked in level order, as the compiled kernels read them:
    level k's are the ``counts[k]`` rows from ``offsets[k]`` of ``l ≤ C δ ≤ u``."""

    C: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    offsets: np.ndarray
    counts: np.ndarray


@dataclass
class Reduced:
    """The hierarchy of one step about its closed-form solution.

    Attributes:
        x_closed: The closed-form (equality-only) solution ``x_c``.
        B0: Orthonormal basis of the null space of level 0's equalities (nx × n₀).
        x0: Their least-norm solution (``x₀ ⊥ B₀``; ``x_c = x₀ + B₀ w``).
        rows: Reduced rows of every level (first ``ranks[k]`` rows of each level's range).
        offsets: Row range of each level in ``rows`` (as the step's ``A``).
        ranks: Rank of each level in the null space of the levels above.
        thresholds: Rank threshold of each level (``rank_tol·‖A_k‖_F``).
        singular_values: Each level's singular values in the null space above (diagnostics).
        rank0, residual0: Rank and residual of level 0's equalities.
        ineq: The inequalities in δ (names and groups of the step's).
        soft: Per level, its soft inequality rows in δ (``G_k B₀``, bounds minus ``G_k x_c``;
            names of the step's): none for the levels out of play (:meth:`above`).
        scales: ``‖b_k‖`` of each level: the magnitude of what it asks (task units).
        closed_violation: The largest violation of ``ineq`` at ``x_c`` (relative, as
            :meth:`Inequalities.violation`; −inf without rows).
        soft_violation: The largest violation at ``x_c`` of the step's soft rows (relative;
            −inf without rows).
    """

    x_closed: np.ndarray
    B0: np.ndarray
    x0: np.ndarray
    rows: np.ndarray
    offsets: np.ndarray
    ranks: np.ndarray
    thresholds: np.ndarray
    singular_values: np.ndarray
    rank0: int
    residual0: float
    ineq: Inequalities
    soft: tuple[Inequalities, ...]
    scales: np.ndarray
    closed_violation: float = -np.inf
    soft_violation: float = -np.inf

    @property
    def soft_counts(self) -> np.ndarray:
        """Rows of each level's soft rows in play."""
        return np.array([s.size for s in self.soft], dtype=np.int64)

    @functools.cached_property
    def soft_stack(self) -> SoftStack:
        """The levels' soft rows stacked (:class:`SoftStack`)."""
        none, stack = _no_soft(self.n, len(self.soft))
        if self.soft == none:  # no soft rows (the common case): shared empty arrays
            return stack
        counts = self.soft_counts
        offsets = np.zeros(len(counts) + 1, dtype=np.int64)
        offsets[1:] = np.cumsum(counts)
        parts = [s for s in self.soft if s.size]
        if len(parts) == 1:
            (p,) = parts
            return SoftStack(p.C, p.lower, p.upper, offsets, counts)
        return SoftStack(
            np.vstack([p.C for p in parts]),
            np.concatenate([p.lower for p in parts]),
            np.concatenate([p.upper for p in parts]),
            offsets,
            counts,
        )

    @functools.cached_property
    def targets(self) -> np.ndarray:
        """The value each reduced row is driven to: 0, the level's unconstrained optimum
        (the kernels take it as the rows' right-hand side)."""
        return np.zeros(self.rows.shape[0])

    @functools.cached_property
    def compact(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, targets, offsets)`` with each level's reduced rows alone (``rows`` keeps
        every level's row range, zero past its rank): the same closed form, without the
        rank decisions on zero rows."""
        blocks = [self.level_rows(k) for k in range(len(self.ranks))]
        values = [self.level_targets(k) for k in range(len(self.ranks))]
        offsets = np.zeros(len(self.ranks) + 1, dtype=np.int64)
        offsets[1:] = np.cumsum([b.shape[0] for b in blocks])
        rows = np.vstack(blocks) if offsets[-1] else np.zeros((0, self.n))
        targets = np.concatenate(values) if offsets[-1] else np.zeros(0)
        return np.ascontiguousarray(rows), targets, offsets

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
        """The targets of ``R_k``."""
        start = self.offsets[k]
        return self.targets[start : start + self.ranks[k]]

    def residual(self, k: int, delta: np.ndarray) -> float:
        """``‖R_k δ − t_k‖``: how far level k's equality rows are from their target — their
        unconstrained optimum (task units)."""
        R = self.level_rows(k)
        if not R.shape[0]:
            return 0.0
        r = R @ delta - self.level_targets(k)
        return math.sqrt(float(r @ r))

    def excess(self, k: int, delta: np.ndarray) -> np.ndarray:
        """How far each of level k's soft rows is outside its interval at δ (≥ 0)."""
        soft = self.soft[k]
        if not soft.size:
            return np.zeros(0)
        y = soft.C @ delta
        return np.maximum(y - soft.upper, 0.0) + np.maximum(soft.lower - y, 0.0)

    def level_cost(self, k: int, delta: np.ndarray) -> float:
        """Level k's whole residual ``√(‖R_k δ − t_k‖² + ‖excess‖²)``: its equality rows'
        residual and its soft rows' violation (task units; 0 at its unconstrained
        optimum)."""
        if not self.soft[k].size:
            return self.residual(k, delta)
        excess = self.excess(k, delta)
        return float(np.hypot(self.residual(k, delta), np.linalg.norm(excess)))

    def has_rows(self, k: int) -> bool:
        """Whether level k has anything to solve (reduced equality rows or soft rows)."""
        return bool(self.ranks[k] or self.soft[k].size)

    def above(self, k: int) -> Reduced:
        """Only the levels before k (their equality and soft rows)."""
        ranks = self.ranks.copy()
        ranks[k:] = 0
        none = _no_rows(self.n)
        return replace(self, ranks=ranks, soft=self.soft[:k] + (none,) * (len(self.soft) - k))

    def with_inequalities(self, ineq_x: Inequalities) -> Reduced:
        """The same hierarchy with other level-0 inequalities (in x; e.g. relaxed bounds)."""
        ineq, worst = _in_delta(ineq_x, self.x_closed, self.B0)
        return replace(self, ineq=ineq, closed_violation=worst)

    def violation(self) -> float:
        """Largest violation of an inequality at ``x_c``, soft rows included (relative, see
        Inequalities)."""
        return max(self.closed_violation, self.soft_violation)

    def hold_active(
        self, delta: np.ndarray, *, rank_tol: float, tol: float = 1e-6
    ) -> np.ndarray | None:
        """The equality hierarchy (every level driven to its target) with the rows active at
        ``delta`` held, in closed form (:func:`hqp.kernels.closed_form` in δ): a hard row at a
        bound (within ``tol·(1 + |bound|)``) and a soft row at a bound are held at it; a soft
        row beyond its bound is one more least-squares row of its level, driven to that bound
        (its squared violation is then part of the level's objective, exactly); a soft row
        inside its interval is free. Rows that point violates join the held rows, up to three
        rounds. None when no such point satisfies every hard row and every held soft row
        (within ``tol·1e-3`` relative).

        Args:
            delta: The point whose active rows are held.
            rank_tol: As the closed-form pass.
        """
        ineq = self.ineq
        soft = _SoftHold(self, delta, tol) if any(s.size for s in self.soft) else None
        if not ineq.size and soft is None:
            rows, targets, offsets = self.compact
            return passes.closed_form(
                np.zeros((0, self.n)), np.zeros(0), rows, targets, offsets, rank_tol
            ).x
        up, lo = _active(ineq.C @ delta, ineq.lower, ineq.upper, tol)
        scale = 1e-3 * tol
        rows, targets, offsets = self.compact
        for _ in range(3):
            E = np.ascontiguousarray(ineq.C[up | lo])
            e = np.where(up, ineq.upper, ineq.lower)[up | lo]
            if soft is not None:
                E, e = soft.held_rows(E, e)
                rows, targets, offsets = soft.levels(self)
            point = passes.closed_form(E, e, rows, targets, offsets, rank_tol).x
            over, under = _outside(ineq.C @ point, ineq.lower, ineq.upper, scale)
            changed = soft.update(point, scale) if soft is not None else False
            if changed is None:
                return None  # the held soft rows have no common point
            if not (over.any() or under.any() or changed):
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
        (:meth:`hold_active`) is the optimum to rounding — when the active set is the
        optimum's, which the certificate tells (:func:`hqp.certificate.certify`).

        Args:
            delta: The approximate optimum.
            rank_tol: As the closed-form pass.
            tol: Rows within ``tol·(1 + |bound|)`` of a bound are active; the polished point
                may exceed a bound by ``tol·1e-3`` relative.

        Returns:
            ``(delta, held)``: the polished point and whether one held the active rows
            (else ``delta`` itself).
        """
        polished = self.hold_active(delta, rank_tol=rank_tol, tol=tol)
        return (delta, False) if polished is None else (polished, True)


def closed_form(step: Step, *, rank_tol: float, reduced: bool, spectra: bool = False) -> ClosedForm:
    """:func:`hqp.kernels.closed_form` of a step's levels (``reduced``: with the reduced
    rows, which only :func:`reduce` needs). A level the step left unfilled (its Gauss
    level, :attr:`Step.pending`) is certified of rank 0 without its rows, or filled and the
    closed form run again — the same ``x`` either way. With ``reduced`` or ``spectra``
    (:func:`reduce` will want every level's rows) it is filled first."""
    if spectra or reduced:
        step.complete()
    rows = (step.E, step.e, step.A, step.b, step.offsets, rank_tol)
    out = passes.closed_form(*rows, spectra=spectra, reduced=reduced, deferred=_deferred(step))
    if out.state == PassState.INCOMPLETE:
        step.complete()
        out = passes.closed_form(*rows, spectra=spectra, reduced=reduced)
    return out


def closed_violation(step: Step, x: np.ndarray) -> float:
    """The largest violation at ``x`` of the step's inequalities, soft rows included
    (relative, as :meth:`Reduced.violation` of :func:`reduce` at ``x = x_c``): the fast path
    holds when it is within the feasibility tolerance."""
    ineq = step.ineq
    worst = reduced_rows.violation(ineq.C, ineq.lower, ineq.upper, x)
    for soft in step.soft:
        if soft.size:
            worst = max(worst, reduced_rows.violation(soft.C, soft.lower, soft.upper, x))
    return float(worst)


def reduce(
    step: Step, *, rank_tol: float, spectra: bool = False, closed: ClosedForm | None = None
) -> Reduced:
    """The closed-form pass of a step (see the module docstring); ``spectra`` also fills
    every level's singular values (diagnostics: :mod:`hqp.reports` asks for them).
    ``closed``: the step's :func:`closed_form` when already computed, reused when it holds
    the reduced rows and every level's threshold (without spectra)."""
    step.complete()  # the solvers and the reports read every level's rows
    if (
        closed is None
        or spectra
        or closed.state != PassState.COMPLETE
        or closed.rows.shape[0] != step.A.shape[0]
    ):
        closed = closed_form(step, rank_tol=rank_tol, reduced=True, spectra=spectra)
    c = closed
    return _reduced(
        step,
        (c.x, c.B0, c.x0, c.rows, c.ranks, c.thresholds, c.singular_values),
        (int(c.rank0), float(c.residual0)),
        _scales(step),
        *_in_delta(step.ineq, c.x, c.B0),
    )


def reduce_above(step: Step, k: int, *, rank_tol: float) -> Reduced:
    """The closed-form pass of the levels before ``k`` alone (their rows and soft rows; the
    levels from ``k`` on are left out: rank 0, no rows in play), as :func:`reduce` of the
    step without them. Its ``x_c`` is the closed form of those levels only, so the step's
    fast path cannot be read from it; its elimination of level 0 (``x₀``, ``B₀``) and its
    inequality rows in δ (``C B₀``) are the step's, which is what
    :func:`reduce_without` reuses. The rows of the levels from ``k`` on are not read: the
    Gauss level (:attr:`Step.pending`) stays unfilled when it comes after them (it is
    filled when it comes before ``k``). The robust hierarchy's screen (:mod:`hqp.robust`)
    on a step that is expected to be blocked."""
    if 0 <= step.pending < k:
        step.complete()
    top = int(step.offsets[k])
    c = passes.closed_form(
        step.E, step.e, step.A[:top], step.b[:top], step.offsets[: k + 1], rank_tol, reduced=True
    )
    levels = len(step.offsets) - 1
    rows = np.zeros((step.A.shape[0], c.B0.shape[1]))
    rows[:top] = c.rows
    ranks = np.zeros(levels, dtype=c.ranks.dtype)
    ranks[:k] = c.ranks
    thresholds = np.zeros(levels)
    thresholds[:k] = c.thresholds
    return _reduced(
        step,
        (c.x, c.B0, c.x0, rows, ranks, thresholds, np.zeros(step.A.shape[0])),
        (int(c.rank0), float(c.residual0)),
        _scales(step, k),
        *_in_delta(step.ineq, c.x, c.B0),
        levels=k,
    )


def _deferred(step: Step) -> Deferred:
    """The level the step left unfilled (:attr:`Step.pending`), for the closed-form pass."""
    return Deferred(step.pending, step.pending_columns)


def _scales(step: Step, k: int | None = None) -> np.ndarray:
    """``‖b_k‖`` of each level whose rows are filled (the levels before ``k`` only when
    given; 0 for the others and for an unfilled Gauss level, :attr:`Step.pending`)."""
    levels = len(step.offsets) - 1 if k is None else k
    return reduced_rows.level_norms(step.b, step.offsets, levels, _deferred(step))


def reduce_without(
    red: Reduced, step: Step, k: int, box: Inequalities, *, rank_tol: float
) -> Reduced:
    """The step's hierarchy without level k's objective rows (its soft rows stay) and with the
    rows ``box`` (in x) added to level 0's inequalities: the closed-form pass of the levels on
    ``red``'s elimination of level 0's equalities, which are the same
    (:func:`hqp.kernels.closed_levels` with level k left out). The robust hierarchy's relaxed
    levels (:mod:`hqp.robust`).

    ``red`` is the step's own :func:`reduce` or :func:`reduce_above`: its inequality rows in
    δ (``C B₀``) are the step's, and only their bounds move with the new ``x_c``. An unfilled
    Gauss level (:attr:`Step.pending`) is certified of rank 0 without its rows where it can
    be (:func:`hqp.kernels.closed_form`), else filled first."""
    rows = (red.x0, red.B0, step.A, step.b, step.offsets, rank_tol)
    out = passes.closed_levels(*rows, skip=k, deferred=_deferred(step))
    if out.state == PassState.INCOMPLETE:  # the unfilled Gauss level may have rank > 0 here
        step.complete()
        out = passes.closed_levels(*rows, skip=k)
    x = out.x
    scales = _scales(step)
    scales[k] = 0.0  # the level asks nothing any more
    ineq = step.ineq
    shifted = reduced_rows.shift_stacked(
        ineq.C, red.ineq.C, ineq.lower, ineq.upper, box.C, box.lower, box.upper, x, red.B0
    )
    labels = stacked_labels([ineq, box])
    rows_delta = Inequalities(shifted.C, shifted.lower, shifted.upper, *labels)
    passed = (x, red.B0, red.x0, out.rows, out.ranks, out.thresholds, out.singular_values)
    level0 = (red.rank0, red.residual0)
    return _reduced(step, passed, level0, scales, rows_delta, shifted.violation)


def _in_delta(ineq_x: Inequalities, x: np.ndarray, B0: np.ndarray) -> tuple[Inequalities, float]:
    """The rows ``ineq_x`` (in x) about ``x`` in δ (:func:`hqp.reduced_rows.shift_inequalities`),
    with their largest violation at ``x``."""
    s = reduced_rows.shift_inequalities(ineq_x.C, ineq_x.lower, ineq_x.upper, x, B0)
    return ineq_x.with_rows(s.C, s.lower, s.upper), float(s.violation)


def _reduced(
    step: Step,
    passed: tuple,
    level0: tuple[int, float],
    scales,
    ineq: Inequalities,
    worst,
    *,
    levels: int | None = None,
) -> Reduced:
    """The :class:`Reduced` of a closed-form pass ``passed = (x_c, B₀, x₀, rows, ranks,
    thresholds, sv)`` of the step's levels (``level0``: rank and residual of level 0's
    equalities), its level-0 inequalities ``ineq`` in δ (``worst``: their largest violation
    at x_c) and the step's soft rows shifted to ``x_c`` and written in δ, those of the levels
    before ``levels`` alone in play when given (as :meth:`Reduced.above`; the violation at
    x_c is that of every level's). Built in one go: the solvers build two per blocked step."""
    x, B0, x0, rows, ranks, thresholds, sv = passed
    soft, soft_worst = _soft_in_delta(step.soft, x, B0)
    if levels is not None:
        soft = soft[:levels] + (_no_rows(B0.shape[1]),) * (len(soft) - levels)
    return Reduced(
        x,
        B0,
        x0,
        rows,
        step.offsets,
        ranks,
        thresholds,
        sv,
        *level0,
        ineq,
        soft,
        scales,
        closed_violation=float(worst),
        soft_violation=soft_worst,
    )


def _soft_in_delta(
    soft: tuple[Inequalities, ...], x: np.ndarray, B0: np.ndarray
) -> tuple[tuple[Inequalities, ...], float]:
    """Each level's soft rows (in x) about ``x`` in δ, shifted in one compiled call
    (:func:`hqp.reduced_rows.shift_inequalities`), and their largest violation at ``x``."""
    parts = [s for s in soft if s.size]
    if not parts:
        return _no_soft(B0.shape[1], len(soft))[0], -np.inf
    if len(parts) == 1:
        (p,) = parts
        C, lower, upper = p.C, p.lower, p.upper
    else:
        C = np.vstack([p.C for p in parts])
        lower = np.concatenate([p.lower for p in parts])
        upper = np.concatenate([p.upper for p in parts])
    shifted = reduced_rows.shift_inequalities(C, lower, upper, x, B0)
    out, row = [], 0
    for s in soft:
        if not s.size:
            out.append(_no_rows(B0.shape[1]))
            continue
        rows = slice(row, row + s.size)
        out.append(s.with_rows(shifted.C[rows], shifted.lower[rows], shifted.upper[rows]))
        row += s.size
    return tuple(out), float(shifted.violation)


@functools.lru_cache(maxsize=32)
def _no_rows(n: int) -> Inequalities:
    """No inequality rows on n coordinates (one shared object per n: nothing writes it)."""
    return Inequalities(np.zeros((0, n)), np.zeros(0), np.zeros(0), _no_names)


@functools.lru_cache(maxsize=32)
def _no_soft(n: int, levels: int) -> tuple[tuple[Inequalities, ...], SoftStack]:
    """``levels`` levels without soft rows on n coordinates, and their :class:`SoftStack`
    (shared: nothing writes them)."""
    none = _no_rows(n)
    offsets = np.zeros(levels + 1, dtype=np.int64)
    return (none,) * levels, SoftStack(none.C, none.lower, none.upper, offsets, offsets[1:])


def _no_names() -> tuple[list[str], list[str]]:
    return [], []


class _SoftHold:
    """The soft rows of :meth:`Reduced.hold_active`: which are held at a bound (``s_up``,
    ``s_lo``), which are least-squares rows of their level driven to the bound they cross
    (``over``, ``under``), the others free."""

    def __init__(self, red: Reduced, delta: np.ndarray, tol: float) -> None:
        stack = red.soft_stack
        self.G, self.lower, self.upper = stack.C, stack.lower, stack.upper
        self.level = np.repeat(np.arange(len(red.ranks)), stack.counts)
        y = self.G @ delta
        self.s_up, self.s_lo = _at_bounds(y, self.lower, self.upper, tol)
        held = self.s_up | self.s_lo
        with np.errstate(invalid="ignore"):
            self.over = (y > self.upper) & ~held
            self.under = (y < self.lower) & ~held & ~self.over

    def held_rows(self, E: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The held equalities ``E, e`` with the held soft rows appended."""
        held = self.s_up | self.s_lo
        if not held.any():
            return E, e
        value = np.where(self.s_up, self.upper, self.lower)[held]
        return np.ascontiguousarray(np.vstack([E, self.G[held]])), np.concatenate([e, value])

    def levels(self, red: Reduced) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, targets, offsets)`` of the levels with the least-squares soft rows
        appended to their level."""
        chosen = self.over | self.under
        if not chosen.any():
            return red.rows, red.targets, red.offsets
        bound = np.where(self.over, self.upper, self.lower)
        blocks, values, offsets = [], [], [0]
        for k in range(len(red.ranks)):
            extra = chosen & (self.level == k)
            blocks += [red.level_rows(k), self.G[extra]]
            values += [red.level_targets(k), bound[extra]]
            offsets.append(offsets[-1] + int(red.ranks[k]) + int(extra.sum()))
        return (
            np.ascontiguousarray(np.vstack(blocks)),
            np.concatenate(values),
            np.array(offsets, dtype=np.int64),
        )

    def update(self, point: np.ndarray, scale: float) -> bool | None:
        """After a closed-form point: a free row pushed outside, or a least-squares one that
        ended inside, is held at the bound it crossed (or was driven to). Returns whether
        anything changed, None when a held row is violated (no common point)."""
        y = self.G @ point
        out_up, out_lo = _outside(y, self.lower, self.upper, scale)
        held = self.s_up | self.s_lo
        if ((out_up | out_lo) & held).any():
            return None
        free = ~(held | self.over | self.under)
        with np.errstate(invalid="ignore"):
            inside = (self.over & (y < self.upper - scale * (1.0 + np.abs(self.upper)))) | (
                self.under & (y > self.lower + scale * (1.0 + np.abs(self.lower)))
            )
        out_up, out_lo = out_up & free, out_lo & free
        if not (out_up.any() or out_lo.any() or inside.any()):
            return False
        self.s_up = self.s_up | out_up | (inside & self.over)
        self.s_lo = (self.s_lo | out_lo | (inside & self.under)) & ~self.s_up
        self.over, self.under = self.over & ~inside, self.under & ~inside
        return True


def _active(y, lower, upper, tol):
    """Rows at or beyond their upper bound, and at or beyond their lower bound (not the upper),
    within ``tol·(1 + |bound|)`` (:func:`hqp.inequalities.reached`)."""
    up, lo = reached(y, lower, upper, tol)
    return up, lo & ~up


def _at_bounds(y, lower, upper, tol):
    """Rows at their upper bound, and at their lower bound (not the upper), within
    ``tol·(1 + |bound|)`` on either side."""
    with np.errstate(invalid="ignore"):
        up = (np.abs(y - upper) <= tol * (1.0 + np.abs(upper))) & np.isfinite(upper)
        lo = (np.abs(y - lower) <= tol * (1.0 + np.abs(lower))) & np.isfinite(lower) & ~up
    return up, lo


def _outside(y, lower, upper, scale):
    """Rows beyond their upper bound, and below their lower bound, by more than
    ``scale·(1 + |bound|)``."""
    with np.errstate(invalid="ignore"):
        over = y - upper > scale * (1.0 + np.abs(upper))
        under = lower - y > scale * (1.0 + np.abs(lower))
    return over, under
