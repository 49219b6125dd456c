"""Compiled kernels on inequality rows about a point (:mod:`hqp.hierarchy`): the rows
``l ≤ C x ≤ u`` in the coordinates δ of ``x = x_c + B₀ δ`` and their violation at ``x_c``,
what each level asks, and the rows of the one-call solver (:mod:`hqp.hidaqp`) (numba, cached
on disk: :func:`scenarios.compiled.njit`). A violation is scaled by ``1 + |bound|``, as
:meth:`hqp.inequalities.Inequalities.violation`."""

from __future__ import annotations

import math

import numpy as np

from scenarios.compiled import njit

from .records import FILLED, Shifted


@njit(error_model="numpy")
def _worst(y, lower, upper):
    """The largest violation of ``l ≤ y ≤ u`` scaled by ``1 + |bound|`` (−inf without
    rows)."""
    worst = -np.inf
    for i in range(y.shape[0]):
        if np.isfinite(upper[i]):
            worst = max(worst, (y[i] - upper[i]) / (1.0 + abs(upper[i])))
        if np.isfinite(lower[i]):
            worst = max(worst, (lower[i] - y[i]) / (1.0 + abs(lower[i])))
    return worst


@njit(error_model="numpy")
def level_norms(b, offsets, levels, deferred):
    """``‖b[offsets[i]:offsets[i+1]]‖`` of each level ``i < levels`` but the one left
    unfilled (``deferred``, an :class:`hqp.records.Deferred`; 0 for the others): what each
    level asks (:attr:`hqp.hierarchy.Reduced.scales`)."""
    out = np.zeros(offsets.shape[0] - 1)
    for i in range(levels):
        if i == deferred.level:
            continue
        s = 0.0
        for j in range(offsets[i], offsets[i + 1]):
            s += b[j] * b[j]
        out[i] = math.sqrt(s)
    return out


@njit(error_model="numpy")
def violation(C, lower, upper, x):
    """The largest violation of ``l ≤ C x ≤ u`` at ``x`` (as :func:`shift_inequalities`)."""
    return _worst(C @ x, lower, upper)


@njit(error_model="numpy")
def shift_inequalities(C, lower, upper, x, B0):
    """The rows ``l ≤ C x ≤ u`` about ``x`` in the coordinates δ of ``x + B₀ δ``, with their
    largest violation at ``x``: an :class:`hqp.records.Shifted`."""
    lo, up, worst = shift_bounds(C, lower, upper, x)
    return Shifted(C @ B0, lo, up, worst)


@njit(error_model="numpy")
def shift_stacked(C, CB, lower, upper, D, d_lower, d_upper, x, B0):
    """Two row sets about ``x`` in δ, stacked: ``l ≤ C x ≤ u``, whose ``C B₀ = CB`` is
    known (:func:`shift_bounds`), then ``l_D ≤ D x ≤ u_D`` (:func:`shift_inequalities`):
    an :class:`hqp.records.Shifted` of ``[C B₀; D B₀]``, the largest violation of either at
    ``x``."""
    lo_c, up_c, worst_c = shift_bounds(C, lower, upper, x)
    d = shift_inequalities(D, d_lower, d_upper, x, B0)
    m = C.shape[0]
    rows = np.empty((m + D.shape[0], B0.shape[1]))
    rows[:m] = CB
    rows[m:] = d.C
    return Shifted(
        rows,
        np.concatenate((lo_c, d.lower)),
        np.concatenate((up_c, d.upper)),
        max(worst_c, d.violation),
    )


@njit(error_model="numpy")
def shift_bounds(C, lower, upper, x):
    """The bounds of :func:`shift_inequalities` alone, ``(l − C x, u − C x, violation)``: for
    rows whose ``C B₀`` is already known (the same rows about another point of the same null
    space)."""
    y = C @ x
    m = C.shape[0]
    lo = np.empty(m)
    up = np.empty(m)
    for i in range(m):
        lo[i] = lower[i] - y[i]
        up[i] = upper[i] - y[i]
    return lo, up, _worst(y, lower, upper)


@njit(error_model="numpy")
def _inequality_rows(C, lo, up, first, count, A, bl, bu, row, big):
    """Rows ``first … first + count`` of ``l ≤ C δ ≤ u`` into ``A, bl, bu`` from ``row`` on
    (see :func:`hierarchy_rows`); returns the next row."""
    n = C.shape[1]
    scale = 0.0
    for i in range(first, first + count):
        s = 0.0
        for j in range(n):
            s += C[i, j] * C[i, j]
        scale = max(scale, s)
    floor = 1e-24 * max(1.0, scale)
    for i in range(first, first + count):
        s = 0.0
        for j in range(n):
            s += C[i, j] * C[i, j]
        if s > floor:
            A[row] = C[i]
            bl[row] = max(lo[i], -big)
            bu[row] = min(up[i], big)
            gap = 1e-9 * (1.0 + abs(bl[row]))
            if bu[row] - bl[row] < gap:
                mid = 0.5 * (bl[row] + bu[row])
                bl[row] = mid - gap
                bu[row] = mid + gap
        else:
            A[row] = 0.0
            A[row, 0] = 1.0
            bl[row] = -big
            bu[row] = big
        row += 1
    return row


@njit(error_model="numpy")
def hierarchy_rows(
    CB, lo, up, rows, targets, offsets, ranks, GB, glo, gup, boffsets, bcounts, A, bl, bu, big
):
    """Fill DAQP's rows (preallocated ``A``, ``bl``, ``bu``): the hard inequalities (a row
    with no component in δ — fixed by the equalities — becomes a free dummy row, so that the
    row count never changes), then each level's reduced rows with their targets followed by
    its soft rows ``l ≤ G δ ≤ u`` (``bcounts[k]`` rows from ``boffsets[k]``; dummies alike).
    Bounds are clipped to ``±big`` (the solver's infinity). A degenerate interval (a joint
    whose position bound meets its viability bound, Del Prete §IV) is opened by 1e-9
    relative: DAQP takes equal bounds for an equality and refuses a start with dependent
    ones."""
    row = _inequality_rows(CB, lo, up, 0, CB.shape[0], A, bl, bu, 0, big)
    for k in range(ranks.shape[0]):
        r = ranks[k]
        for i in range(r):
            A[row] = rows[offsets[k] + i]
            bl[row] = targets[offsets[k] + i]
            bu[row] = targets[offsets[k] + i]
            row += 1
        if bcounts[k]:
            row = _inequality_rows(GB, glo, gup, boffsets[k], bcounts[k], A, bl, bu, row, big)
    return row


def warm_up() -> None:
    """Call every kernel once on a small problem: numba loads (or compiles) them here, not
    inside the first control step (:func:`scenarios.compiled.warm_up`)."""
    rng = np.random.default_rng(0)
    C = rng.standard_normal((3, 5))
    CB, lo, up, _ = shift_inequalities(C, -np.ones(3), np.ones(3), np.zeros(5), np.eye(5))
    shift_bounds(C, -np.ones(3), np.ones(3), np.zeros(5))
    shift_stacked(
        C, CB, -np.ones(3), np.ones(3), C, -np.ones(3), np.ones(3), np.zeros(5), np.eye(5)
    )
    violation(C, -np.ones(3), np.ones(3), np.zeros(5))
    offsets = np.array([0, 2, 4], dtype=np.int64)
    level_norms(np.ones(3), np.array([0, 1, 3], dtype=np.int64), 2, FILLED)
    ranks = np.array([1, 1], dtype=np.int64)
    boffsets = np.array([0, 1, 1], dtype=np.int64)
    hierarchy_rows(
        CB,
        lo,
        up,
        np.zeros((4, 5)),
        np.zeros(4),
        offsets,
        ranks,
        CB[:1],
        lo[:1],
        up[:1],
        boffsets,
        np.diff(boffsets),
        np.zeros((6, 5)),
        np.zeros(6),
        np.zeros(6),
        1e30,
    )
