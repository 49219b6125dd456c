"""Errors raised by the analytic controller (all derive from :class:`ControllerError`)."""

from __future__ import annotations

from scenarios.errors import ControllerError, StackMismatch

__all__ = ["NumericalFailure", "StackMismatch"]  # StackMismatch lives in scenarios.errors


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
