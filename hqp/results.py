"""The results of hqp's solvers and kernels, as typed records.

A strict solve of a reduced hierarchy, whichever solver made it — the one-call solver
(:mod:`hqp.hidaqp`) or the level-by-level cascade (:mod:`hqp.cascade`) — is a
:class:`SolverResult`; the controller makes it exact (:meth:`hqp.hierarchy.Reduced.polish`,
:func:`hqp.certificate.certify`) by building new results from it
(:func:`dataclasses.replace`), never by changing one in place.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .certificate import Certificate


@dataclass(frozen=True)
class LevelResult:
    """How the cascade solved one level.

    Attributes:
        rank: The level's rank in the null space of the levels above.
        singular_values: Those of its rows in that null space.
        threshold: The rank threshold they were compared with.
        status: The level's outcome (``"degraded: …"`` when a regularization QP failed and
            the point of the level above was kept).
        iterations: Solver iterations.
        time: Wall time (s).
        method: What solved it (``"closed_form"``, ``"active set …"``, ``"qp …"``).
        x: The point δ after this level.
    """

    rank: int
    singular_values: np.ndarray
    threshold: float
    status: str
    iterations: int = 0
    time: float = 0.0
    method: str = "closed_form"
    x: np.ndarray | None = None


@dataclass(frozen=True)
class SolverResult:
    """A strict solve of a :class:`hqp.hierarchy.Reduced` hierarchy: its point ``delta`` (δ,
    ``x = x_c + B₀ δ``).

    Attributes:
        delta: The point; None when the one-call solver found none. After a cascade level
            failed: the point of the levels above it.
        status: The solver's own status (the one-call solver's exit flag, in words).
        failed_level: Index of the level the cascade could not solve (-1: level 0, its
            inequalities have no common point), None when every level was solved.
        failure_status: Why the hierarchy was not solved (empty when it was).
        levels: The cascade's per-level results (empty for the one-call solver).
        iterations: Solver iterations, all levels.
        time: Wall time (s; the one-call solver's).
        polished: Exact on its active set; False for the one-call solver's raw point, met
            only up to its soft weights' bias.
        certificate: Whether ``delta`` is the lexicographic optimum (:mod:`hqp.certificate`),
            once the controller took one.
        fallback: Why the cascade replaced the one-call solver's answer (empty otherwise).
    """

    delta: np.ndarray | None
    status: str = ""
    failed_level: int | None = None
    failure_status: str = ""
    levels: tuple[LevelResult, ...] = field(default=())
    iterations: int = 0
    time: float = 0.0
    polished: bool = True
    certificate: Certificate | None = None
    fallback: str = ""

    @property
    def ok(self) -> bool:
        """Whether every level was solved (a point, and no failed level)."""
        return self.delta is not None and self.failed_level is None
