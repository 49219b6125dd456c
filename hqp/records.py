"""The named records at the boundary of the compiled kernels (:mod:`hqp.kernels`,
:mod:`hqp.reduced_rows`): numba
builds and returns them as it does tuples, and the callers read their fields by name."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Deferred(NamedTuple):
    """A level whose rows the step left unfilled (the Gauss level, :mod:`hqp.levels`;
    :attr:`hqp.layout.Step.pending`), of the form ``[Lᵀ 0]`` with L square and nonsingular
    on the first ``columns`` columns: the closed-form pass certifies it of rank 0 without
    its rows where it can (:func:`hqp.kernels.closed_form`, ``implied`` and ``ncols``), and
    what a level asks (:func:`hqp.reduced_rows.level_norms`) is not read from its rows."""

    level: int = -1
    """Its index (−1: every level is filled)."""
    columns: int = 0
    """The columns its rows act on (q̈)."""


FILLED = Deferred()
"""No level left unfilled."""


class Elimination(NamedTuple):
    """Level 0's equalities ``E x = e`` eliminated (:func:`hqp.kernels.equality_elimination`):
    ``x = x₀ + B₀ w``."""

    x0: np.ndarray
    """The min-norm least-squares solution of ``E x = e``."""
    B0: np.ndarray
    """An orthonormal basis of ``null(E)`` (nx × n₀)."""
    rank: int
    """The rank of E (singular values above ``rank_tol·‖E‖_F``)."""
    residual: float
    """``‖E x₀ − e‖``."""


class Shifted(NamedTuple):
    """Rows ``l ≤ C x ≤ u`` about a point ``x`` in the coordinates δ of ``x + B₀ δ``
    (:func:`hqp.reduced_rows.shift_inequalities`): ``l − C x ≤ C B₀ δ ≤ u − C x``."""

    C: np.ndarray
    """``C B₀``."""
    lower: np.ndarray
    """``l − C x``."""
    upper: np.ndarray
    """``u − C x``."""
    violation: float
    """The largest violation at ``x``, scaled by ``1 + |bound|`` (as
    :meth:`hqp.inequalities.Inequalities.violation`; −inf without rows)."""
