"""The exception family of crosswbc.

Every error raised on purpose by crosswbc derives from :class:`CrossWBCError`. Subclasses carry
the data needed to act on them (the unknown name and the valid ones, the file and the key, the
level and its tasks) and their message says what to do.
"""

from __future__ import annotations

from collections.abc import Iterable


class CrossWBCError(Exception):
    """Root of all crosswbc errors."""


class UnknownNameError(CrossWBCError, KeyError):
    """A name (robot, frame, joint, scenario, solver, pose, ...) that does not exist.

    Attributes:
        kind: What was looked up, e.g. ``"frame"``.
        name: The name that was asked for.
        valid: The names that would have been accepted.
    """

    def __init__(self, kind: str, name: str, valid: Iterable[str], hint: str = "") -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(sorted(valid))
        self.hint = hint
        shown = ", ".join(self.valid[:60]) + (", ..." if len(self.valid) > 60 else "")
        message = f"unknown {kind} {name!r}; valid {kind}s: {shown}"
        if hint:
            message += f". {hint}"
        super().__init__(message)

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class UnknownRobot(UnknownNameError):
    def __init__(self, name: str, valid: Iterable[str]) -> None:
        super().__init__("robot", name, valid, "Or pass urdf=PATH and base_link=NAME.")


class UnknownFrame(UnknownNameError):
    def __init__(self, name: str, valid: Iterable[str]) -> None:
        super().__init__("frame", name, valid)


class UnknownJoint(UnknownNameError):
    def __init__(self, name: str, valid: Iterable[str]) -> None:
        super().__init__("joint", name, valid)


class UnknownPose(UnknownNameError):
    def __init__(self, name: str, valid: Iterable[str]) -> None:
        super().__init__("pose", name, valid)


class UnknownScenario(UnknownNameError):
    def __init__(self, name: str, valid: Iterable[str]) -> None:
        super().__init__("scenario", name, valid, "Or pass the path of a .toml file.")


class RobotFilesNotFound(CrossWBCError):
    """The robot description files are missing from the installation."""


class ScenarioError(CrossWBCError):
    """A scenario file that cannot be used.

    Attributes:
        file: The file (or ``"<dict>"`` for in-memory scenarios).
        key: The dotted key, e.g. ``"tasks[2].kp"``.
        expected: What the key should hold.
    """

    def __init__(self, file: str, key: str, expected: str, got: object = None) -> None:
        self.file = file
        self.key = key
        self.expected = expected
        self.got = got
        message = f"{file}: key {key!r}: expected {expected}"
        if got is not None:
            message += f", got {got!r}"
        super().__init__(message)


class ShapeError(CrossWBCError, ValueError):
    """An array of the wrong shape was passed (e.g. a state of the wrong size)."""

    def __init__(self, what: str, expected: tuple[int, ...], got: tuple[int, ...]) -> None:
        self.what = what
        self.expected = expected
        self.got = got
        super().__init__(f"{what} must have shape {expected}, got {got}")


class InvalidInput(CrossWBCError, ValueError):
    """A value that is not usable (NaN target, empty stack, negative gain, ...)."""


class ControllerError(CrossWBCError):
    """A controller cannot produce a command for this state and stack."""
