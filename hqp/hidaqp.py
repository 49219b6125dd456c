"""The strict (or damped) hierarchy in one call: DAQP's hierarchical mode.

DAQP (Arnström, Bemporad, Axehill, "A dual active-set solver for embedded quadratic
programming using recursive LDLᵀ updates", IEEE TAC 2022; hierarchical mode after Escande,
Mansard, Wieber, IJRR 2014) solves a lexicographic problem whose levels are marked by
``break_points``: the rows before the first break point are hard, each later range is a soft
level whose slacks it minimizes, then fixes, before the next. The problem passed here is the
step's :class:`hqp.hierarchy.Reduced` form in δ (``x = x_c + B₀ δ``): level 0's inequalities
hard, then one soft level per equality level with its reduced rows ``R_k δ = 0``.

Two properties of DAQP 0.11 shape the call:

* it normalizes rows; with per-row soft weights ``ρ`` (``Model.soft_weights``) a level
  minimizes ``Σ (R_k δ)ᵢ² / ρ`` on the rows as given — without them it would minimize the
  residuals of the normalized rows, another objective;
* every level also sees the base cost ``½‖δ‖²`` with weight ``ρ``: a strict level is met up to
  ``O(ρ)`` (``ρ = 1e-6``, far below the controllers' comparison tolerance), and a level given
  a large ``ρ = λ²`` is the damped least squares ``min ‖R_k δ‖² + λ²‖δ‖²`` of the robust
  hierarchy (:mod:`hqp.robust`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .hierarchy import Reduced

_INF = 1e30  # DAQP's infinity


@dataclass
class HierarchyResult:
    """A hierarchical solve: ``delta`` (None on failure), ``ok``, the solver's ``status``,
    ``iterations`` and wall ``time`` (s). ``levels`` is empty: one call solves them all."""

    delta: np.ndarray | None
    ok: bool
    status: str
    iterations: int
    time: float
    levels: list = field(default_factory=list)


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

    def solve(self, red: Reduced, damping: Mapping[int, float] | None = None) -> HierarchyResult:
        """The lexicographic optimum δ of ``red``; ``damping`` maps a level index to the λ²
        of its damped least squares (the strict level otherwise)."""
        t_start = time.perf_counter()
        damping = damping or {}
        ineq = red.ineq
        norms = np.sqrt(np.einsum("ij,ij->i", ineq.C, ineq.C))
        keep = norms > 1e-12 * max(1.0, float(norms.max(initial=0.0)))
        blocks = [ineq.C[keep]]
        lower = [np.maximum(ineq.lower[keep], -_INF)]
        upper = [np.minimum(ineq.upper[keep], _INF)]
        rho = self.settings["rho_soft"]
        weights = [np.full(int(keep.sum()), rho)]
        breaks = [int(keep.sum())]
        for k in range(len(red.ranks)):
            R = red.level_rows(k)
            if not R.shape[0]:
                continue
            blocks.append(R)
            zero = np.zeros(R.shape[0])
            lower.append(zero)
            upper.append(zero)
            weights.append(np.full(R.shape[0], damping.get(k, rho)))
            breaks.append(breaks[-1] + R.shape[0])
        A = np.vstack(blocks)
        bl, bu, w = np.concatenate(lower), np.concatenate(upper), np.concatenate(weights)
        key = (A.shape, tuple(breaks))
        model = self._models.get(key)
        n = red.n
        if model is None:
            model = self._daqp.Model()
            sense = np.zeros(A.shape[0], dtype=np.intc)
            model.setup(
                np.eye(n), np.zeros(n), A, bu, bl, sense, break_points=np.array(breaks, np.intc)
            )
            model.settings = dict(self.settings)
            self._models = {key: model}  # structures rarely change: keep the latest
        else:
            model.update(A=A, bupper=bu, blower=bl)
        model.soft_weights(rho_l=w, rho_u=w)
        delta, _, flag, info = model.solve()
        # Flag 3: a level failed and DAQP restored an earlier point — which level is not
        # reported, so the step is not trusted (the controller falls back to the cascade).
        ok = flag in (1, 2) and bool(np.all(np.isfinite(delta)))
        ok = ok and not ineq.violation(delta) > 1e-6  # the hard rows hold
        status = _STATUS.get(flag, f"exitflag {flag}")
        if not ok:
            self._models.pop(key, None)  # a failed warm start must not poison the next step
        return HierarchyResult(
            delta if ok else None,
            ok,
            status,
            int(info["iterations"]),
            time.perf_counter() - t_start,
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
