"""Goals of tasks: a target (absolute or relative to the start value) and an optional
trajectory about it (sine, piecewise-linear waypoints).

A goal yields, at time t (s), the desired value, velocity and acceleration offsets in the
task's tangent coordinates (m, rad; m/s; m/s²).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidInput


@dataclass(frozen=True)
class Target:
    """Where a task should go: ``absolute`` coordinates or an offset ``relative`` to the value
    at the task's start (for orientations: a rotation vector applied in the world frame)."""

    absolute: tuple[float, ...] | None = None
    relative: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if (self.absolute is None) == (self.relative is None):
            raise InvalidInput("a Target needs exactly one of absolute= or relative=")
        values = self.absolute if self.absolute is not None else self.relative
        if not np.all(np.isfinite(np.asarray(values, dtype=float))):
            raise InvalidInput(f"target values must be finite, got {values}")

    @classmethod
    def hold(cls, dim: int) -> Target:
        """Stay at the start value."""
        return cls(relative=(0.0,) * dim)

    @property
    def values(self) -> np.ndarray:
        return np.asarray(self.absolute if self.absolute is not None else self.relative, float)

    @property
    def dim(self) -> int:
        return len(self.values)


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
        if self.frequency < 0:
            raise InvalidInput(f"sine frequency must be >= 0, got {self.frequency}")
        if self.ramp < 0:
            raise InvalidInput(f"sine ramp must be >= 0, got {self.ramp}")
        if self.centre is not None and len(self.centre) != len(self.amplitude):
            raise InvalidInput("sine centre and amplitude must have the same length")
        values = [*self.amplitude, *(self.centre or ()), self.frequency, self.phase, self.ramp]
        if not np.all(np.isfinite(np.asarray(values, float))):
            raise InvalidInput(f"sine parameters must be finite, got {self}")

    @property
    def dim(self) -> int:  # type: ignore[override]
        return len(self.amplitude)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = np.asarray(self.amplitude, float)
        c = np.zeros_like(a) if self.centre is None else np.asarray(self.centre, float)
        w = 2.0 * np.pi * self.frequency
        s, co = np.sin(w * t + self.phase), np.cos(w * t + self.phase)
        r, dr, ddr = 1.0, 0.0, 0.0
        if self.ramp > 0 and t < self.ramp:
            u = max(t, 0.0) / self.ramp
            r, dr, ddr = (
                3 * u**2 - 2 * u**3,
                (6 * u - 6 * u**2) / self.ramp,
                (6 - 12 * u) / self.ramp**2,
            )
        x = a * s
        v = a * w * co
        acc = -a * w * w * s
        return c + r * x, r * v + dr * x, r * acc + 2 * dr * v + ddr * x


@dataclass(frozen=True)
class Waypoints(Trajectory):
    """Piecewise-linear offsets through ``points`` at ``times`` (held before/after)."""

    times: tuple[float, ...]
    points: tuple[tuple[float, ...], ...]

    def __post_init__(self) -> None:
        if len(self.times) != len(self.points) or len(self.times) < 1:
            raise InvalidInput("waypoints need as many times as points (at least one)")
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise InvalidInput(f"waypoint times must increase strictly, got {self.times}")
        if len({len(p) for p in self.points}) != 1:
            raise InvalidInput("all waypoints must have the same length")
        if not np.all(np.isfinite(np.asarray(self.points, float))) or not np.all(
            np.isfinite(np.asarray(self.times, float))
        ):
            raise InvalidInput("waypoint times and points must be finite")

    @property
    def dim(self) -> int:  # type: ignore[override]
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
