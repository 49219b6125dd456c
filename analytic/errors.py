"""Errors raised by the analytic controller (all derive from :class:`ControllerError`)."""

from __future__ import annotations

from scenarios.errors import ControllerError


class NumericalFailure(ControllerError):
    """A quantity of the control law is not finite (NaN/inf).

    Attributes:
        what: The quantity, e.g. ``"Γ"`` or ``"level 2 (hand)"``.
    """

    def __init__(self, what: str, hint: str = "") -> None:
        self.what = what
        message = f"analytic controller: {what} is not finite"
        message += f"; {hint}" if hint else "; check the state (q, v) and the task gains"
        super().__init__(message)


class StackMismatch(ControllerError):
    """The stack was built for another robot than the controller's."""

    def __init__(self, controller_robot: str, stack_robot: str) -> None:
        self.controller_robot = controller_robot
        self.stack_robot = stack_robot
        super().__init__(
            f"the stack is bound to robot {stack_robot!r} but the controller to "
            f"{controller_robot!r}; build the Stack with the controller's robot"
        )
