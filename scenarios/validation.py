"""The argument checks of tasks and constraints.

Each check returns the value it accepts (normalised: a tuple of names, axes in x, y, z order, a
float) or raises :class:`~scenarios.errors.InvalidParameter` naming the owner (``task 'name'``,
``constraint 'name'``) and the argument's key, which scenario files report as
``tasks[i].<key>``; a name the robot lacks raises the unknown-name error at that key.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np

from .errors import InvalidParameter, UnknownJoint, is_number
from .goals import coordinates
from .robot import Robot

# Index of each axis name in a world-aligned 3-vector.
AXES = {"x": 0, "y": 1, "z": 2}


def check_name(kind: str, name: object) -> str:
    """A task or constraint name: a non-empty string."""
    if not isinstance(name, str) or not name:
        raise InvalidParameter(kind, "name", "a non-empty string", name)
    return name


# Weights are relative inside a level and the QP scales a task's rows by √w, so its Hessian
# holds w itself: past 1e6 against the default 1, a lighter task of the level keeps fewer than
# 10 of double precision's 16 digits.
MAX_WEIGHT = 1e6


def check_priority(owner: str, priority: object) -> int:
    """A priority: an integer >= 1 (1 = highest)."""
    if not isinstance(priority, numbers.Integral) or isinstance(priority, bool) or priority < 1:
        raise InvalidParameter(owner, "priority", "an integer >= 1", priority)
    return int(priority)


def check_positive(owner: str, key: str, value: object, *, zero: bool = False) -> float:
    """A finite number > 0 (>= 0 with ``zero``)."""
    if not is_number(value) or not math.isfinite(value) or value < 0 or (value == 0 and not zero):
        raise InvalidParameter(owner, key, "a finite number " + (">= 0" if zero else "> 0"), value)
    return float(value)


def check_axes(name: object, axes: object) -> str:
    """A subset of "xyz", each axis once, returned in x, y, z order."""
    if (
        not isinstance(axes, str)
        or not axes
        or any(a not in AXES for a in axes)
        or len(set(axes)) != len(axes)
    ):
        raise InvalidParameter(f"task {name!r}", "axes", "a subset of 'xyz'", axes)
    return "".join(sorted(axes, key=AXES.__getitem__))


def check_type(owner: str, key: str, value: object, kind: type, expected: str) -> None:
    """Refuse a ``value`` that is neither None nor a ``kind`` (``expected`` says what it must be)."""
    if value is not None and not isinstance(value, kind):
        raise InvalidParameter(owner, key, expected, value)


def check_names(owner: str, key: str, names: object, *, allow_empty: bool = True) -> tuple:
    """A list (not a string) of names, returned as a tuple; non-empty unless ``allow_empty``."""
    if (
        isinstance(names, str)
        or not isinstance(names, Sequence)
        or not all(isinstance(n, str) for n in names)
        or (not allow_empty and not names)
    ):
        what = "a list of names" if allow_empty else "a non-empty list of names"
        raise InvalidParameter(owner, key, what, names)
    return tuple(names)


def joint_indices(robot: Robot, names: Sequence[str] | None, key: str) -> np.ndarray:
    """Indices in the actuated vector of ``names`` (every joint when None)."""
    if names is None:
        return np.arange(robot.n)
    try:
        return np.array([robot.joint_index(j) for j in names], dtype=int)
    except UnknownJoint as err:
        raise err.at(key) from None


def joint_unit_blocks(robot: Robot, idx: np.ndarray) -> tuple[int, ...]:
    """Runs of consecutive joints of one unit among the actuated joints ``idx``: revolute
    (rad) or prismatic (m), from the pinocchio joint models (actuated joint i is joint i + 2,
    after the universe and the free flyer)."""
    joints = robot.pin_model.joints
    # "JointModelPX", "JointModelPrismaticUnaligned"... against "JointModelRY", "…RUBX"...
    units = [joints[int(i) + 2].shortname().removeprefix("JointModel")[:1] for i in idx]
    blocks: list[int] = []
    for k, unit in enumerate(units):  # "P" (prismatic) or "R" (revolute)
        if k and unit == units[k - 1]:
            blocks[-1] += 1
        else:
            blocks.append(1)
    return tuple(blocks)


def vector3(owner: str, key: str, value: object) -> tuple[float, float, float]:
    """Three finite numbers (m), as a tuple."""
    out = coordinates(owner, key, value)
    if len(out) != 3:
        raise InvalidParameter(owner, key, "3 finite numbers (m)", value)
    return out  # type: ignore[return-value]
