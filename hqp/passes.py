"""The closed-form pass of the compiled kernels (:func:`hqp.kernels.closed_form`,
:func:`hqp.kernels.closed_levels`) as named records: numba returns positional tuples,
:func:`closed_form` and :func:`closed_levels` here name their fields and the state flag.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np

from . import kernels
from .records import FILLED, Deferred


class PassState(IntEnum):
    """How the closed-form pass (:func:`hqp.kernels.closed_form`) treated the level left
    unfilled (``implied``, the Gauss level, :attr:`hqp.layout.Step.pending`)."""

    COMPLETE = 0
    """Every level decomposed (none was left unfilled, or it came after the freedom ran out)."""
    IMPLIED = 1
    """The unfilled level certified of rank 0 without its rows; everything else as with them
    (its threshold left 0)."""
    INCOMPLETE = 2
    """The unfilled level may have rank > 0: the rest is incomplete, pass again with its rows
    filled."""


class LevelsPass(NamedTuple):
    """The levels' closed-form pass on an elimination of level 0
    (:func:`hqp.kernels.closed_levels`).

    Attributes:
        x: The solution ``x = x₀ + B₀ w``.
        w: Its coordinates in ``B₀``.
        rows: Per level, its first ``ranks[i]`` rows hold the reduced rows ``Qᵀ A_k B₀``
            (the others zero; 0 rows when they were not asked for).
        ranks: Each level's rank in the null space of the levels above.
        thresholds: Each level's rank threshold ``rank_tol·‖A_k‖_F``.
        singular_values: Per level its singular values in the null space above (descending,
            zero-padded; zero unless asked for).
        state: :class:`PassState`.
    """

    x: np.ndarray
    w: np.ndarray
    rows: np.ndarray
    ranks: np.ndarray
    thresholds: np.ndarray
    singular_values: np.ndarray
    state: PassState


class ClosedForm(NamedTuple):
    """The equality hierarchy in closed form (:func:`hqp.kernels.closed_form`): the levels'
    pass (:class:`LevelsPass`) and level 0's elimination ``x₀``, ``B₀`` (orthonormal basis of
    ``null(E)``), its rank and residual ``‖E x₀ − e‖``."""

    x: np.ndarray
    x0: np.ndarray
    B0: np.ndarray
    w: np.ndarray
    rows: np.ndarray
    ranks: np.ndarray
    thresholds: np.ndarray
    singular_values: np.ndarray
    rank0: int
    residual0: float
    state: PassState


def closed_form(
    E: np.ndarray,
    e: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    offsets: np.ndarray,
    rank_tol: float,
    *,
    spectra: bool = False,
    reduced: bool = False,
    deferred: Deferred = FILLED,
) -> ClosedForm:
    """:func:`hqp.kernels.closed_form` as a :class:`ClosedForm` (``deferred``: its
    ``implied`` and ``ncols``)."""
    out = kernels.closed_form(
        E, e, A, b, offsets, rank_tol, spectra, reduced, deferred.level, deferred.columns
    )
    return ClosedForm(*out[:-1], PassState(out[-1]))


def closed_levels(
    x0: np.ndarray,
    B0: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    offsets: np.ndarray,
    rank_tol: float,
    *,
    skip: int,
    reduced: bool = True,
    deferred: Deferred = FILLED,
) -> LevelsPass:
    """:func:`hqp.kernels.closed_levels` as a :class:`LevelsPass` (without spectra;
    ``deferred``: its ``implied`` and ``ncols``; ``skip``: the level left out)."""
    out = kernels.closed_levels(
        x0, B0, A, b, offsets, rank_tol, False, reduced, deferred.level, deferred.columns, skip
    )
    return LevelsPass(*out[:-1], PassState(out[-1]))
