"""Goal-based acceleration policies of the dissertation (§3.2.5).

Gains are per task: ``kp`` (s⁻²), ``kv`` (s⁻¹, default 2√kp: critically damped), optional
``vmax`` and ``amax`` saturations in task units per s and per s².

``kp`` and ``kv`` are bounded by :data:`MAX_KP` and :data:`MAX_KV`: past them an explicit PD
loop is unstable at any control rate up to 10 kHz (``kp·dt² > 1``, ``kv·dt > 10``), and the
reference accelerations would overflow the solvers long before a run could show anything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInput, InvalidParameter

MAX_KP = 1e8  # s⁻²
MAX_KV = 1e5  # s⁻¹


@dataclass(frozen=True)
class Gains:
    """The gains of a goal policy (eq. 3.43–3.50, :func:`reference_acceleration`).

    Args:
        kp: Stiffness, in [0, 1e8] s⁻².
        kv: Damping, in [0, 1e5] s⁻¹; ``None``: critical, ``2√kp`` (:attr:`damping`).
        vmax: Velocity saturation (task units/s, > 0), or ``None``.
        amax: Acceleration saturation (task units/s², > 0), or ``None``.

    Raises:
        InvalidParameter: A gain out of its range, not a number, or not finite.
    """

    kp: float
    kv: float | None = None
    vmax: float | None = None
    amax: float | None = None

    def __post_init__(self) -> None:
        for name, expected, most in (
            ("kp", f"a number in [0, {MAX_KP:g}] (s⁻²)", MAX_KP),
            ("kv", f"a number in [0, {MAX_KV:g}] (s⁻¹)", MAX_KV),
            ("vmax", "a finite number > 0", math.inf),
            ("amax", "a finite number > 0", math.inf),
        ):
            value = getattr(self, name)
            if value is None and name != "kp":
                continue
            if (
                not isinstance(value, int | float)
                or isinstance(value, bool)
                or not math.isfinite(value)
                or value < 0
                or value > most
                or (value == 0 and name in ("vmax", "amax"))
            ):
                raise InvalidParameter("gains", name, expected, value)

    @property
    def damping(self) -> float:
        """``kv``, or the critical damping ``2√kp`` when it is not given (s⁻¹)."""
        return 2.0 * math.sqrt(self.kp) if self.kv is None else self.kv


def reference_acceleration(
    error: np.ndarray,
    velocity_error: np.ndarray,
    feedforward: np.ndarray,
    gains: Gains,
    velocity: np.ndarray,
) -> np.ndarray:
    """Reference task acceleration a_ref (task units / s²).

    Without saturation: PD with feed-forward, ``a = ẍ_des + kp e + kv ė`` (eq. 3.45).
    With ``vmax`` (eq. 3.43–3.44): ``v_des = ẋ_des + (kp/kv) e``, ``ν_v = min(1, vmax/‖v_des‖)``,
    ``a = ẍ_des + kv (ν_v v_des − ẋ)``. With ``amax`` too (eq. 3.47–3.50): ``a_ref = ν_a a``,
    ``ν_a = min(1, amax/‖a‖)``.

    Args:
        error: e = x_des − x in tangent coordinates.
        velocity_error: ė = ẋ_des − ẋ.
        feedforward: ẍ_des.
        gains: The task's gains.
        velocity: ẋ (needed by the saturated laws).
    """
    kp, kv = gains.kp, gains.damping
    if gains.vmax is None and gains.amax is None:
        return feedforward + kp * error + kv * velocity_error
    if kv <= 0:
        raise InvalidInput("saturated policies need kv > 0")
    v_des = (velocity + velocity_error) + (kp / kv) * error  # ẋ_des + (kp/kv) e
    if gains.vmax is not None:
        norm = float(np.linalg.norm(v_des))
        if norm > gains.vmax:
            v_des = v_des * (gains.vmax / norm)
    a = feedforward + kv * (v_des - velocity)
    if gains.amax is not None:
        norm = float(np.linalg.norm(a))
        if norm > gains.amax:
            a = a * (gains.amax / norm)
    return a
