"""crosswbc's loggers: ``crosswbc`` and a child per package (``crosswbc.hqp``,
``crosswbc.analytic``), silent unless the application configures :mod:`logging`.

Importing this module adds a :class:`logging.NullHandler` to the ``crosswbc`` logger, the
library's side of the standard library's convention: no handler, level or ``basicConfig`` is
set anywhere else, so nothing is printed until the application asks for it, e.g.
``logging.basicConfig(level=logging.INFO)`` or ``crosswbc compare -v``.

What is logged are the events of a control step that change what the command means: a level
the robust hierarchy relaxed, level 0 relaxed by its least violation or its inequalities
ignored, a level left unsolved, a fallback solver, a rank-deficient or ill-conditioned level.
Such conditions last many control steps (a relaxed balance level, a posture that the supports
leave rank-deficient), so :class:`Episodes` logs each one when it begins and when it ends,
with how many steps it lasted — not at every step, which at 1 kHz would be a thousand lines a
second; every step of it goes to DEBUG. The controllers ask :meth:`logging.Logger.isEnabledFor`
before they gather anything, so with logging off a step costs one cached lookup.
"""

from __future__ import annotations

import logging
from collections.abc import Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .command import LevelReport

ROOT = "crosswbc"

logging.getLogger(ROOT).addHandler(logging.NullHandler())


def get_logger(package: str) -> logging.Logger:
    """The logger of a crosswbc package: ``crosswbc.<package>``."""
    return logging.getLogger(f"{ROOT}.{package}")


@dataclass
class _Episode:
    since: float
    steps: int
    level: int


class Episodes:
    """Conditions that hold over runs of control steps, logged when they begin and end.

    Each step, :meth:`update` gets the conditions that hold: ``{what: (level, message)}``
    (``what`` names the condition, e.g. ``"level 1 (balance, momentum) relaxed"``; the
    message says why). A condition that was not holding is logged with its message at its
    level; one that stops holding is logged at the same level with the steps it lasted; the
    steps in between go to DEBUG.
    """

    def __init__(self, logger: logging.Logger) -> None:
        self.logger = logger
        self._open: dict[Hashable, _Episode] = {}

    def update(self, t: float, now: Mapping[Hashable, tuple[int, str]]) -> None:
        """Record the conditions holding at time ``t`` (s)."""
        if not now and not self._open:
            return
        log = self.logger
        for what in [w for w in self._open if w not in now]:
            ep = self._open.pop(what)
            log.log(
                ep.level,
                "t=%.4f s: %s: over, after %d step%s from t=%.4f s",
                t,
                what,
                ep.steps,
                "" if ep.steps == 1 else "s",
                ep.since,
            )
        for what, (level, message) in now.items():
            ep = self._open.get(what)
            if ep is None:
                self._open[what] = _Episode(t, 1, level)
                log.log(level, "t=%.4f s: %s", t, message)
            else:
                ep.steps += 1
                if log.isEnabledFor(logging.DEBUG):
                    log.debug("t=%.4f s: %s (step %d)", t, message, ep.steps)

    @property
    def open(self) -> tuple[Hashable, ...]:
        """The conditions holding at the last update."""
        return tuple(self._open)

    def reset(self) -> None:
        """Forget the open conditions (a new run starts: they are logged again)."""
        self._open.clear()


def level_conditions(
    reports: Sequence[LevelReport], tasks: Iterable[str]
) -> dict[str, tuple[int, str]]:
    """The INFO conditions of a step's level reports, for :meth:`Episodes.update`: each
    level of the stack's ``tasks`` flagged infeasible (:attr:`LevelReport.feasible`: a lost
    direction, or κ beyond the cutoff; :mod:`scenarios.feasibility`), or else with fewer
    directions than rows (``rank r of m``: rank deficient by construction, e.g. a posture).
    Levels of other rows (level 0, the QP's regularization levels) are left out: their rank
    is what their construction gives."""
    names = set(tasks)
    out: dict[str, tuple[int, str]] = {}
    for report in reports:
        if report.priority < 1 or not names.issuperset(report.tasks):
            continue
        level = f"level {report.priority} ({', '.join(report.tasks)})"
        dim = len(report.a_ref)
        if not report.feasible:
            why = report.note or (
                f"κ(J*) = {report.cond_J:.3g}, κ(Λ*⁻¹) = {report.cond_Lambda_inv:.3g}"
            )
            out[f"{level} flagged infeasible"] = (
                logging.INFO,
                f"{level}: flagged infeasible: {why}",
            )
        elif report.rank < dim:
            why = report.note or f"rank {report.rank} of {dim}"
            out[f"{level} rank-deficient"] = (logging.INFO, f"{level}: {report.status}: {why}")
    return out
