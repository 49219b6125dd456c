"""The exception family of crosswbc.

Every error raised on purpose by crosswbc derives from :class:`CrossWBCError`. Subclasses carry
the data needed to act on them (the unknown name and the closest valid ones, the file and the
key, the level and its tasks) and their message says what to do.

An error about one argument or key of an object (a task's ``priority``, an obstacle sphere's
``radius``) carries that key in :attr:`CrossWBCError.key`, so that a scenario file's parser
can name the file and the dotted key (``tasks[2].priority``) without checking the value a
second time.
"""

from __future__ import annotations

import difflib
import numbers
from collections.abc import Iterable

ALL_NAMES = 16  # up to this many valid names are all listed; more: the closest ones
SHOWN_NAMES = 8  # names listed when none is close


class CrossWBCError(Exception):
    """Root of all crosswbc errors.

    Attributes:
        key: The argument or key the error is about (``"priority"``, ``"frame"``), or None.
    """

    key: str | None = None

    def at(self, key: str) -> CrossWBCError:
        """The same error, about argument/key ``key`` (returns ``self``)."""
        self.key = key
        return self


def is_number(value: object) -> bool:
    """A real number (int, float, numpy scalar), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def closest_names(name: str, valid: Iterable[str], n: int = 5) -> list[str]:
    """The valid names closest to ``name`` (difflib), best first; names that contain ``name``
    (or that it contains) come next, so ``knee`` finds ``left_knee_joint``."""
    valid = list(valid)
    close = difflib.get_close_matches(name, valid, n=n, cutoff=0.6)
    low = name.lower()
    for candidate in valid:
        if len(close) >= n:
            break
        if (
            candidate not in close
            and low
            and (low in candidate.lower() or candidate.lower() in low)
        ):
            close.append(candidate)
    return close


def plural(kind: str) -> str:
    """``body`` → ``bodies``, ``QP solver`` → ``QP solvers``, ``variant of hqp`` →
    ``variants of hqp``: the plural of a name's kind (its noun: the word before "of", else
    the last)."""
    head, sep, tail = kind.partition(" of ")
    front, _, word = head.rpartition(" ")
    if word.endswith("y") and word[-2:-1] not in "aeiou":
        word = word[:-1] + "ie"
    return f"{front} " * bool(front) + f"{word}s{sep}{tail}"


class UnknownNameError(CrossWBCError, KeyError):
    """A name (robot, frame, joint, scenario, solver, pose, ...) that does not exist.

    The message lists every valid name when there are few, else the closest ones (difflib).

    Attributes:
        kind: What was looked up, e.g. ``"frame"``.
        name: The name that was asked for.
        valid: Every name that would have been accepted (sorted).
        closest: The valid names closest to ``name``, best first.
    """

    all_names = ALL_NAMES  # up to this many valid names, the message lists them all

    def __init__(self, kind: str, name: str, valid: Iterable[str], hint: str = "") -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(sorted(valid))
        self.hint = hint
        self.closest = tuple(closest_names(str(name), self.valid))
        super().__init__(f"unknown {kind} {name!r}; {self.suggestion}")

    @property
    def suggestion(self) -> str:
        """``valid Xs: a, b`` when there are few, else the closest ones and how many exist
        (then the hint, if any)."""
        return self._names() + (f". {self.hint}" if self.hint else "")

    def _names(self) -> str:
        kinds = plural(self.kind)
        if len(self.valid) <= self.all_names:
            return f"valid {kinds}: " + (", ".join(self.valid) or "none")
        if self.closest:
            return (
                f"closest valid {kinds}: {', '.join(self.closest)} (of {len(self.valid)} {kinds})"
            )
        return (
            f"no {self.kind} has a similar name; valid {kinds} include "
            f"{', '.join(self.valid[:SHOWN_NAMES])}, ... ({len(self.valid)} in all)"
        )

    def __str__(self) -> str:  # KeyError would quote the whole message
        return str(self.args[0])


class UnknownRobot(UnknownNameError):
    def __init__(self, name: str, valid: Iterable[str]) -> None:
        super().__init__("robot", name, valid, "Or pass urdf=PATH (a URDF file).")


class UnknownFrame(UnknownNameError):
    def __init__(self, name: str, valid: Iterable[str], hint: str = "") -> None:
        super().__init__("frame", name, valid, hint)


class UnknownBody(UnknownNameError):
    def __init__(self, name: str, valid: Iterable[str]) -> None:
        super().__init__("body", name, valid)


class UnknownJoint(UnknownNameError):
    def __init__(self, name: str, valid: Iterable[str]) -> None:
        super().__init__("joint", name, valid)


class UnknownPose(UnknownNameError):
    def __init__(self, name: str, valid: Iterable[str]) -> None:
        super().__init__("pose", name, valid)


class UnknownScenario(UnknownNameError):
    all_names = 100  # the library is the command line's menu: listed whole

    def __init__(self, name: str, valid: Iterable[str]) -> None:
        super().__init__("scenario", name, valid, "Or pass the path of a .toml file.")


class RobotFilesNotFound(CrossWBCError):
    """The robot description files are missing from the installation (or a user URDF path
    does not exist)."""


class ScenarioError(CrossWBCError):
    """A scenario file that cannot be used.

    Attributes:
        file: The file (or ``"<dict>"`` for in-memory scenarios).
        key: The dotted key, e.g. ``"tasks[2].kp"``.
        expected: What the key should hold.
        got: The value found (None when the key is missing).
        hint: What else may help (the closest valid names).
    """

    def __init__(
        self, file: str, key: str, expected: str, got: object = None, *, hint: str = ""
    ) -> None:
        self.file = file
        self.key = key
        self.expected = expected
        self.got = got
        self.hint = hint
        message = f"{file}: key {key!r}: expected {expected}"
        if got is not None:
            message += f", got {_short(got)}"
        if hint:
            message += f"; {hint}"
        super().__init__(message)


def _short(value: object, limit: int = 120) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 5] + " ...>"


class ShapeError(CrossWBCError, ValueError):
    """An array of the wrong shape was passed (e.g. a state of the wrong size)."""

    def __init__(self, what: str, expected: tuple[int, ...], got: tuple[int, ...]) -> None:
        self.what = what
        self.expected = expected
        self.got = got
        super().__init__(f"{what} must have shape {expected}, got {got}")


class InvalidInput(CrossWBCError, ValueError):
    """A value that is not usable (NaN target, non-integer priority, negative gain, ...)."""


class InvalidParameter(InvalidInput):
    """One argument of an object that is not usable.

    Attributes:
        owner: What it belongs to, e.g. ``"task 'hand'"``.
        key: The argument, e.g. ``"priority"``.
        expected: What it should be, e.g. ``"an integer >= 1"``.
        got: The value given.
    """

    def __init__(self, owner: str, key: str, expected: str, got: object) -> None:
        self.owner = owner
        self.key = key
        self.expected = expected
        self.got = got
        super().__init__(f"{owner}: {key} must be {expected}, got {_short(got)}")


class ControllerError(CrossWBCError):
    """A controller cannot produce a command for this state and stack."""


class StackMismatch(ControllerError):
    """The stack was built for another robot than the controller's."""

    def __init__(self, controller_robot: str, stack_robot: str) -> None:
        self.controller_robot = controller_robot
        self.stack_robot = stack_robot
        super().__init__(
            f"the stack is bound to robot {stack_robot!r} but the controller to "
            f"{controller_robot!r}; build the Stack with the controller's robot"
        )


class RenderingUnavailable(CrossWBCError):
    """MuJoCo's offscreen rendering cannot start with the OpenGL backend in ``MUJOCO_GL``."""
