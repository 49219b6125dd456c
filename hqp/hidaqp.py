"""The lexicographic hierarchy in one call: DAQP's hierarchical mode.

DAQP (Arnström, Bemporad, Axehill, "A dual active-set solver for embedded quadratic
programming using recursive LDLᵀ updates", IEEE TAC 2022; hierarchical mode after Escande,
Mansard, Wieber, IJRR 2014) solves a lexicographic problem whose levels are marked by
``break_points``: the rows before the first break point are hard, each later range is a soft
level whose slacks it minimizes, then fixes, before the next. The problem passed here is the
step's :class:`hqp.hierarchy.Reduced` form in δ (``x = x_c + B₀ δ``): level 0's inequalities
hard, then one soft level per level with its reduced rows ``R_k δ = t_k`` (t = 0: its
unconstrained optimum) and its soft inequality rows ``l_k ≤ G_k δ ≤ u_k`` (its bound tasks).
DAQP minimizes the slacks of a soft level's rows — for an inequality row, its violation — and
keeps their optimal values for the levels below: with uniform weights a level minimizes
``‖R_k δ − t_k‖² + ‖violation‖²``, the objective of Escande et al.'s inequality levels.

Two properties of DAQP 0.11 shape the call:

* it normalizes rows; with per-row soft weights ``ρ`` (``Model.soft_weights``) a level
  minimizes ``Σ (R_k δ)ᵢ² / ρ`` on the rows as given — without them it would minimize the
  residuals of the normalized rows, another objective;
* every level also sees the base cost (``½‖δ‖²``) with weight ``ρ``: a level is met up to
  ``O(ρ)`` relative, a bias the controller then removes by polishing the point on its active
  set (:meth:`hqp.hierarchy.Reduced.polish`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from . import reduced_rows
from .hierarchy import Reduced
from .results import SolverResult

_INF = 1e30  # DAQP's infinity


def _failure(status: str, iterations: int, t_start: float) -> SolverResult:
    """The one-call solver found no point (``status`` says why)."""
    return SolverResult(
        None,
        status,
        failure_status=status,
        iterations=iterations,
        time=time.perf_counter() - t_start,
        polished=False,
    )


class HierarchicalDaqp:
    """DAQP's hierarchical QP, one model per problem shape, updated and warm-started.

    Args:
        settings: DAQP settings (``primal_tol``, ``iter_limit``, ``rho_soft``...).
    """

    name = "hidaqp"
    DEFAULTS: Mapping[str, float] = {"rho_soft": 1e-6, "iter_limit": 2000}

    def __init__(self, settings: Mapping[str, float] | None = None) -> None:
        import daqp

        self._daqp = daqp
        self.settings = {**self.DEFAULTS, **(settings or {})}
        self._models: dict = {}

    ATTEMPTS = 3

    def reset(self) -> None:
        """Drop the models and their working sets (the next solve starts from scratch)."""
        self._models.clear()

    def solve(
        self,
        red: Reduced,
        *,
        weight: float = 1.0,
        attempt: int = 0,
    ) -> SolverResult:
        """The lexicographic optimum δ of ``red`` (its levels driven to their targets).

        Args:
            red: The step's reduced hierarchy.
            weight: Multiplies ``rho_soft`` (a second try with another bias, when the first
                point's active set is not the optimum's).
            attempt: Internal (the retry with larger weights).

        The first attempt starts from the previous step's working set with the strict weight
        ``rho_soft`` (a level is met up to ``rho_soft`` relative). Where DAQP's levels fail
        with it (its LDP gets ill-conditioned on thin feasible sets, docs/backends.md), the
        next attempts start from scratch with the weight 100 and 10⁴ times larger; the controller then polishes the point on its active
        set (:meth:`hqp.hierarchy.Reduced.polish`), which removes that bias."""
        t_start = time.perf_counter()
        ineq = red.ineq
        ranks = red.ranks
        key = (ineq.size, red.n, tuple(ranks.tolist()), tuple(red.soft_stack.counts.tolist()))
        entry = self._models.get(key)
        if entry is None:
            entry = self._setup(key, red)
            if entry is None:  # DAQP refused the problem (e.g. a dependent start)
                return _failure("setup failed", 0, t_start)
        model, A, bl, bu, weights = entry
        _fill(red, A, bl, bu)
        # The base cost ½‖δ‖² (toward the closed form), set up with the model, decides what
        # the levels leave free: only the rows change.
        if model.update(A=A, bupper=bu, blower=bl) < 0:
            self._models.pop(key, None)
            if attempt + 1 < self.ATTEMPTS:
                return self.solve(red, weight=weight, attempt=attempt + 1)
            return _failure("update failed", 0, t_start)
        weights[:] = self.settings["rho_soft"] * weight * 100.0**attempt
        model.soft_weights(rho_l=weights, rho_u=weights)
        delta, _, flag, info = model.solve()
        iterations = int(info["iterations"])
        if flag not in (1, 2) and attempt + 1 < self.ATTEMPTS:
            self._models.pop(key, None)
            retry = self.solve(red, weight=weight, attempt=attempt + 1)
            return replace(retry, iterations=retry.iterations + iterations)
        # Flag 3: a level failed and DAQP restored an earlier point — which level is not
        # reported, so the step is not trusted (the controller falls back to the cascade).
        ok = flag in (1, 2) and bool(np.all(np.isfinite(delta)))
        status = _STATUS.get(flag, f"exitflag {flag}")
        if not ok:
            self._models.pop(key, None)  # a failed warm start must not poison the next step
        if not ok:
            return _failure(status, iterations, t_start)
        return SolverResult(
            delta, status, iterations=iterations, time=time.perf_counter() - t_start, polished=False
        )

    def _setup(self, key, red: Reduced):
        """A DAQP model and its row buffers for one problem shape (the inequality rows, then
        each level's reduced rows; the break points mark the levels), or None when DAQP
        refuses it."""
        m, n = red.ineq.size, red.n
        breaks = [m]
        for r in red.ranks + red.soft_stack.counts:
            if r:
                breaks.append(breaks[-1] + int(r))
        rows = breaks[-1]
        A = np.zeros((rows, n))
        bl = np.zeros(rows)
        bu = np.zeros(rows)
        _fill(red, A, bl, bu)
        model = self._daqp.Model()
        flag, _ = model.setup(
            np.eye(n),
            np.zeros(n),
            A,
            bu,
            bl,
            np.zeros(rows, dtype=np.intc),
            break_points=np.array(breaks, np.intc),
        )
        if flag < 0:  # an unusable model: soft_weights or solve on it would crash DAQP
            return None
        model.settings = dict(self.settings)
        weights = np.full(rows, self.settings["rho_soft"])
        entry = (model, A, bl, bu, weights)
        if len(self._models) >= 8:  # a few shapes alternate (robust solves): keep 8
            self._models.pop(next(iter(self._models)))
        self._models[key] = entry
        return entry


def _fill(red: Reduced, A: np.ndarray, bl: np.ndarray, bu: np.ndarray) -> None:
    """DAQP's rows of ``red`` into the model's buffers (:func:`hqp.reduced_rows.hierarchy_rows`)."""
    ineq, b = red.ineq, red.soft_stack
    reduced_rows.hierarchy_rows(
        ineq.C,
        ineq.lower,
        ineq.upper,
        red.rows,
        red.targets,
        red.offsets,
        red.ranks,
        b.C,
        b.lower,
        b.upper,
        b.offsets,
        b.counts,
        A,
        bl,
        bu,
        _INF,
    )


_STATUS = {
    1: "optimal",
    2: "optimal (soft rows violated)",
    3: "a level failed: kept the point of the levels above",
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration limit",
    -5: "nonconvex",
    -6: "overdetermined initial working set",
    -7: "time limit",
}
