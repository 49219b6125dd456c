"""One strict solve of a step's hierarchy with its inequalities, made exact.

The one-call solver (:mod:`hqp.hidaqp`) meets its levels only up to the bias of its soft
weights; its point is polished on its active set (:meth:`hqp.hierarchy.Reduced.polish`) and
certified (:func:`hqp.certificate.certify`). Where the certificate refuses it, the same call
with a smaller bias, then the exact cascade (:mod:`hqp.cascade`) started from that point
(``HQPOptions.exact_fallback``). Without a one-call solver, or where it fails, the cascade
solves the hierarchy.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, replace

from .cascade import Cascade
from .certificate import certify
from .hidaqp import HierarchicalDaqp
from .hierarchy import Reduced
from .results import SolverResult

RETRY_WEIGHT = 1e-3  # the one-call solver's second try: rho_soft times this


@dataclass(frozen=True)
class StrictSolver:
    """The strict solves of one step's hierarchies (the step's own, its screened levels, a
    relaxed one of :mod:`hqp.robust`).

    Attributes:
        hierarchical: The one-call solver, or None (the cascade alone).
        cascade: The exact level-by-level solver.
        kinds: Each level's kind (:meth:`hqp.cascade.Cascade.solve`).
        rank_tol: ``HQPOptions.rank_tol`` (the polish's rank decisions).
        feasibility_tol: ``HQPOptions.feasibility_tol`` (the certificate's).
        exact_fallback: ``HQPOptions.exact_fallback``: a point the certificate refuses is
            solved again (else it is kept, polished).
        notes: Where the INFO notes of the step go (None: not collected).
    """

    hierarchical: HierarchicalDaqp | None
    cascade: Cascade
    kinds: Sequence[str]
    rank_tol: float
    feasibility_tol: float
    exact_fallback: bool
    notes: dict[str, tuple[int, str]] | None = None

    def solve(self, reduced: Reduced) -> SolverResult:
        """One strict hierarchical solve of ``reduced``; a one-call result is left
        unpolished (:meth:`finish` makes it exact)."""
        if self.hierarchical is not None:
            res = self.hierarchical.solve(reduced)
            if res.ok:
                return res
            if self.notes is not None:
                self.notes[f"{self.hierarchical.name} failed"] = (
                    logging.INFO,
                    f"{self.hierarchical.name} failed ({res.status}): the cascade "
                    f"({self.cascade.backend.name}) solved the step",
                )
        return self.cascade.solve(reduced, self.kinds)

    def screen(self, reduced: Reduced) -> SolverResult | None:
        """The screened levels (:func:`hqp.robust.solve_robust`) in one call, unpolished;
        None without a one-call solver (the screen does not pay for the cascade)."""
        if self.hierarchical is None:
            return None
        return self.hierarchical.solve(reduced)

    def finish(self, res: SolverResult, reduced: Reduced) -> SolverResult:
        """``res`` exact: polished on its active set and certified; where the certificate
        refuses it (and ``exact_fallback``), the one-call solver with a smaller bias, then the
        cascade from that point, its certificate and the reason it ran kept in the result.
        A result already exact (the cascade's) is returned as it is."""
        if res.polished:
            return res
        res = self.polished(res, reduced)
        if res.certificate.ok or not self.exact_fallback:
            return res
        # The same call with a 1000 times smaller bias often finds the optimum's active set
        # where the first did not (its soft levels gave way to the base cost).
        again = self.hierarchical.solve(reduced, weight=RETRY_WEIGHT)
        if again.ok:
            again = self.polished(again, reduced)
            if again.certificate.ok:
                return again
        exact = self.cascade.solve(reduced, self.kinds, hint=res.delta)
        if not exact.ok:  # the polished point is feasible: better than a failed cascade
            return res
        exact = replace(
            exact,
            certificate=certify(reduced, exact.delta, feasibility_tol=self.feasibility_tol),
            fallback=f"{self.hierarchical.name} {res.certificate.describe()}",
        )
        if self.notes is not None:
            self.notes["exact fallback"] = (
                logging.INFO,
                f"the one-call point is not certified ({exact.fallback}): solved again with "
                f"the cascade ({self.cascade.backend.name}; HQPOptions.exact_fallback)",
            )
        return exact

    def polished(self, res: SolverResult, reduced: Reduced) -> SolverResult:
        """The one-call solver's point made exact on its active set
        (:meth:`hqp.hierarchy.Reduced.polish`) and certified."""
        delta, _ = reduced.polish(res.delta, rank_tol=self.rank_tol)
        certificate = certify(reduced, delta, feasibility_tol=self.feasibility_tol)
        return replace(res, delta=delta, polished=True, certificate=certificate)
