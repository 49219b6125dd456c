"""Errors raised by :mod:`hqp` (all derive from :class:`scenarios.errors.CrossWBCError`)."""

from __future__ import annotations

from collections.abc import Iterable

from scenarios.errors import ControllerError, UnknownNameError


class SolverNotFound(UnknownNameError):
    """A QP backend name that is not installed (or does not exist).

    Attributes:
        kind: ``"QP solver"``.
        name: The requested name.
        valid: The installed backends (:func:`hqp.available_solvers`).
    """

    def __init__(self, name: str, valid: Iterable[str]) -> None:
        super().__init__(
            "QP solver",
            name,
            valid,
            "Install another qpsolvers backend with `pip install qpsolvers[NAME]` "
            "(e.g. qpsolvers[osqp], qpsolvers[daqp], qpsolvers[clarabel]); 'proxqp' "
            "also selects the direct ProxSuite path",
        )


class LevelInfeasible(ControllerError):
    """A level of the cascade that the QP backend could not solve.

    Attributes:
        level: Priority of the failing level (0: the hard constraints alone).
        tasks: Names of the tasks of that level.
        status: The backend's status string.
    """

    def __init__(self, level: int, tasks: tuple[str, ...], status: str, detail: str = "") -> None:
        self.level = level
        self.tasks = tuple(tasks)
        self.status = status
        message = (
            f"level {level} ({', '.join(self.tasks) or 'constraints'}) could not be solved: "
            f"{status}"
        )
        if detail:
            message += f". {detail}"
        message += (
            ". Loosen the inequality families (HQPOptions), check the contacts and torque "
            "limits, or use on_failure='keep_higher' to get the last solved level's command"
        )
        super().__init__(message)
