"""Goals of tasks: a target (absolute or relative to the start value) and an optional
trajectory about it (sine, piecewise-linear waypoints), or a bound instead of both.

A goal yields, at time t (s), the desired value, velocity and acceleration offsets in the
task's tangent coordinates (m, rad; m/s; m/s²). A :class:`Bound` is an interval of the task's
coordinates instead: an inequality task (Escande, Mansard, Wieber, "Hierarchical quadratic
programming", IJRR 2014), kept at the task's priority by the QP controller.
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInput, InvalidParameter

# A goal coordinate beyond this (m, rad, kg·m²/s) is no goal for a humanoid but a numerical
# hazard: an amplitude of 1e300 overflows the feed-forward and stalls the QP backends.
MAX_COORDINATE = 1e3
# Hz: a sine faster than this is no motion at a 2 ms control step (it aliases), and its
# feed-forward acceleration A·(2πf)² overflows for large f.
MAX_FREQUENCY = 100.0


@dataclass(frozen=True)
class Target:
    """Where a task should go: ``absolute`` coordinates or an offset ``relative`` to the value
    at the task's start (for orientations: a rotation vector applied in the world frame)."""

    absolute: tuple[float, ...] | None = None
    relative: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if (self.absolute is None) == (self.relative is None):
            raise InvalidInput("a Target needs exactly one of absolute= or relative=")
        key = "absolute" if self.absolute is not None else "relative"
        values = coordinates("target", key, getattr(self, key))
        object.__setattr__(self, key, values)

    @classmethod
    def hold(cls, dim: int) -> Target:
        """Stay at the start value."""
        return cls(relative=(0.0,) * dim)

    @property
    def values(self) -> np.ndarray:
        """The target's coordinates: ``absolute`` if given, else ``relative`` (task units)."""
        return np.asarray(self.absolute if self.absolute is not None else self.relative, float)

    @property
    def dim(self) -> int:
        """Number of coordinates the target gives."""
        return len(self.values)


@dataclass(frozen=True)
class Bound:
    """An interval ``lower ≤ x ≤ upper`` of a task's coordinates (task units: m, rad).

    Either side may be left out (no bound on that side) and any entry may be ``±inf``; NaN is
    refused, and ``lower ≤ upper`` entry by entry. A task with a bound has no target or
    trajectory: it asks for nothing while inside its interval.
    """

    lower: tuple[float, ...] | None = None
    upper: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if self.lower is None and self.upper is None:
            raise InvalidParameter("bound", "lower", "lower, upper or both (a list each)", None)
        for key in ("lower", "upper"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, _number_tuple("bound", key, getattr(self, key)))
        if self.lower is not None and self.upper is not None:
            if len(self.lower) != len(self.upper):
                raise InvalidParameter(
                    "bound", "upper", f"{len(self.lower)} values (as lower)", self.upper
                )
            if any(lo > up for lo, up in zip(self.lower, self.upper, strict=True)):
                raise InvalidParameter(
                    "bound", "upper", "values >= lower, entry by entry", self.upper
                )

    @property
    def dim(self) -> int:
        """Number of bounded coordinates."""
        return len(self.lower if self.lower is not None else self.upper)  # type: ignore[arg-type]

    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` as arrays, a missing side ``∓inf``."""
        n = self.dim
        lower = np.full(n, -np.inf) if self.lower is None else np.asarray(self.lower, float)
        upper = np.full(n, np.inf) if self.upper is None else np.asarray(self.upper, float)
        return lower, upper


def _number_tuple(owner: str, key: str, values: object) -> tuple[float, ...]:
    """A non-empty tuple of floats, ±inf allowed, NaN refused."""
    try:
        out = tuple(float(x) for x in values)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise InvalidParameter(owner, key, "a list of numbers (±inf allowed)", values) from None
    if not out or any(np.isnan(out)):
        raise InvalidParameter(owner, key, "a non-empty list of numbers, no NaN", values)
    return out


def _finite_tuple(owner: str, key: str, values: object, most: float = np.inf) -> tuple[float, ...]:
    """A non-empty tuple of finite floats of magnitude at most ``most`` (raises
    :class:`InvalidParameter` naming ``key``)."""
    try:
        out = tuple(float(x) for x in values)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise InvalidParameter(owner, key, "a list of finite numbers", values) from None
    if not out or not np.all(np.isfinite(out)):
        raise InvalidParameter(owner, key, "a non-empty list of finite numbers", values)
    if max(abs(x) for x in out) > most:
        raise InvalidParameter(owner, key, f"numbers of magnitude at most {most:g}", values)
    return out


def coordinates(owner: str, key: str, values: object) -> tuple[float, ...]:
    """Goal coordinates: finite, of magnitude at most :data:`MAX_COORDINATE`."""
    return _finite_tuple(owner, key, values, MAX_COORDINATE)


def _finite(
    owner: str, key: str, value: object, minimum: float | None = None, most: float = np.inf
) -> float:
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        out = float("nan")
    if not np.isfinite(out) or (minimum is not None and out < minimum) or out > most:
        bound = "" if minimum is None else f" >= {minimum:g}"
        bound += "" if most == np.inf else f" and <= {most:g}"
        raise InvalidParameter(owner, key, f"a finite number{bound}", value)
    return out


class Trajectory:
    """Base of time-varying offsets about a task's target."""

    dim: int

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Offset, velocity and acceleration at time ``t`` (s)."""
        raise NotImplementedError


@dataclass(frozen=True)
class Sine(Trajectory):
    """``centre + r(t) · amplitude · sin(2π f t + phase)`` per coordinate.

    ``ramp`` (s, optional): the amplitude grows with the smoothstep ``r = 3u² − 2u³``,
    ``u = t / ramp``, so that position, velocity and acceleration all start continuous
    (a plain sine starting at rest still starts with its peak acceleration A ω²).
    """

    amplitude: tuple[float, ...]
    frequency: float
    centre: tuple[float, ...] | None = None
    phase: float = 0.0
    ramp: float = 0.0

    def __post_init__(self) -> None:
        set_ = functools.partial(object.__setattr__, self)
        set_("amplitude", coordinates("sine", "amplitude", self.amplitude))
        set_("frequency", _finite("sine", "frequency", self.frequency, 0.0, MAX_FREQUENCY))
        set_("phase", _finite("sine", "phase", self.phase))
        set_("ramp", _finite("sine", "ramp", self.ramp, 0.0))
        if self.centre is not None:
            set_("centre", coordinates("sine", "centre", self.centre))
            if len(self.centre) != len(self.amplitude):
                raise InvalidParameter(
                    "sine", "centre", f"{len(self.amplitude)} values (as amplitude)", self.centre
                )

    @property
    def dim(self) -> int:  # type: ignore[override]
        """Number of coordinates the sine moves."""
        return len(self.amplitude)

    @functools.cached_property
    def _arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``(amplitude, centre)`` as arrays (sampled every control step)."""
        a = np.asarray(self.amplitude, float)
        return a, np.zeros_like(a) if self.centre is None else np.asarray(self.centre, float)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, c = self._arrays
        w = 2.0 * math.pi * self.frequency
        s, co = math.sin(w * t + self.phase), math.cos(w * t + self.phase)
        r, dr, ddr = 1.0, 0.0, 0.0
        if self.ramp > 0 and t < self.ramp:
            u = max(t, 0.0) / self.ramp
            r, dr, ddr = (
                3 * u**2 - 2 * u**3,
                (6 * u - 6 * u**2) / self.ramp,
                (6 - 12 * u) / self.ramp**2,
            )
        # x = a s, v = a ω cos, acc = −a ω² s: each output is a scalar times a
        # (one array operation each, the products of scalars in Python floats).
        return (
            c + (r * s) * a,
            (r * w * co + dr * s) * a,
            (-r * w * w * s + 2.0 * dr * w * co + ddr * s) * a,
        )


@dataclass(frozen=True)
class Waypoints(Trajectory):
    """Piecewise-linear offsets through ``points`` at ``times`` (held before/after)."""

    times: tuple[float, ...]
    points: tuple[tuple[float, ...], ...]

    def __post_init__(self) -> None:
        times = _finite_tuple("waypoints", "times", self.times)
        points = tuple(
            coordinates("waypoints", f"points[{j}]", p) for j, p in enumerate(self.points)
        )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "points", points)
        if len(times) != len(points):
            raise InvalidParameter(
                "waypoints", "points", f"one point per time ({len(times)})", len(points)
            )
        if any(b <= a for a, b in itertools.pairwise(times)):
            raise InvalidParameter("waypoints", "times", "strictly increasing times", times)
        if len({len(p) for p in points}) != 1:
            raise InvalidParameter(
                "waypoints", "points", "points of the same length", [len(p) for p in points]
            )

    @property
    def dim(self) -> int:  # type: ignore[override]
        """Number of coordinates of each waypoint."""
        return len(self.points[0])

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        times = np.asarray(self.times, float)
        pts = np.asarray(self.points, float)
        zero = np.zeros(pts.shape[1])
        if t <= times[0]:
            return pts[0].copy(), zero, zero
        if t >= times[-1]:
            return pts[-1].copy(), zero, zero.copy()
        k = int(np.searchsorted(times, t, side="right") - 1)
        rate = (pts[k + 1] - pts[k]) / (times[k + 1] - times[k])
        return pts[k] + rate * (t - times[k]), rate, zero
