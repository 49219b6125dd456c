"""Joint position and velocity limits at the acceleration level, in discrete time (Del Prete,
"Joint Position and Velocity Bounds in Discrete-Time Acceleration/Torque Control of Robot
Manipulators", IEEE RA-L 2018): bounds on q̈ that keep the joints inside their limits after
one control period and able to stop before them (viability). Rows act on the actuated
columns of q̈ (rad/s²)."""

from __future__ import annotations

import numpy as np

from scenarios.compiled import njit
from scenarios.constraints import JointLimitsTask
from scenarios.limits import JointBounds as JointBoundsItem

from .base import INF, Family, StepData
from .registry import LoweringContext, declines, lowers

FAMILY_NAMES = ("position", "velocity", "viability")


def joint_acceleration_bounds(
    q: np.ndarray,
    v: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    v_max: np.ndarray,
    *,
    dt: float,
    max_deceleration: float,
    position_factor: float = 1.0,
    position: bool = True,
    velocity: bool = True,
    viability: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Acceleration bounds keeping joints inside position and velocity limits (Del Prete 2018).

    With one step of horizon ``dt`` (s) and the integrator ``v⁺ = v + dt q̈``,
    ``q⁺ = q + dt v + c dt² q̈`` (``c = position_factor``: ½ for Del Prete's exact
    integration, 1 for the semi-implicit Euler of MuJoCo):

    * position: ``(q_min − q − dt v)/(c dt²) ≤ q̈ ≤ (q_max − q − dt v)/(c dt²)``;
    * velocity: ``(−v_max − v)/dt ≤ q̈ ≤ (v_max − v)/dt``;
    * viability: from ``q⁺, v⁺`` the joint can still stop before its limit with the maximum
      deceleration ``ā`` (rad/s²): ``(v⁺)² ≤ 2 ā (q_max − q⁺)`` — the larger root of that
      quadratic in q̈ (mirrored for the lower limit).

    When the bounds conflict the position bounds win (Del Prete, §IV): the others are clipped
    into the position interval.

    Args:
        q, v: Joint positions (rad) and velocities (rad/s).
        q_min, q_max: Position limits (rad; ±inf for none).
        v_max: Velocity limits (rad/s; inf for none).
        dt: Horizon (s), normally the control period.
        max_deceleration: ā (rad/s²).

    Returns:
        ``(lower, upper, lower_family, upper_family)`` — bounds on q̈ (rad/s²) and, per
        joint, which family binds (0 position, 1 velocity, 2 viability, -1 none).
    """
    return _joint_bounds(
        q,
        v,
        q_min,
        q_max,
        v_max,
        dt,
        max_deceleration,
        position_factor * dt * dt,
        position,
        velocity,
        viability,
    )


@njit(error_model="numpy")
def _joint_bounds(q, v, q_min, q_max, v_max, dt, a, c, position, velocity, viability):
    """:func:`joint_acceleration_bounds`, compiled, one joint at a time (``a``: ā, ``c``:
    ``position_factor·dt²``). The families binding each side are 0 position, 1 velocity,
    2 viability in that order of precedence on ties, -1 for an infinite bound."""
    n = q.shape[0]
    lower = np.empty(n)
    upper = np.empty(n)
    fam_lo = np.empty(n, dtype=np.int64)
    fam_hi = np.empty(n, dtype=np.int64)
    dt2 = 2.0 * dt * dt
    for i in range(n):
        dtv = dt * v[i]
        p_lo, p_hi = -np.inf, np.inf
        if position:
            p_lo = (q_min[i] - q[i] - dtv) / c
            p_hi = (q_max[i] - q[i] - dtv) / c
        lo, hi = p_lo, p_hi
        f_lo, f_hi = 0, 0
        if velocity:
            bound = (-v_max[i] - v[i]) / dt
            if bound > lo:
                lo, f_lo = bound, 1
            bound = (v_max[i] - v[i]) / dt
            if bound < hi:
                hi, f_hi = bound, 1
        if viability:
            # Upper: dt² q̈² + (2 dt v + 2 ā c) q̈ + v² − 2 ā (q_max − q − dt v) ≤ 0.
            D = q_max[i] - q[i] - dtv
            if np.isfinite(D):
                b = 2.0 * dtv + 2.0 * a * c
                disc = b * b - 4.0 * dt * dt * (v[i] * v[i] - 2.0 * a * D)
                bound = (-b + np.sqrt(disc)) / dt2 if disc >= 0 else -v[i] / dt
                if bound < hi:
                    hi, f_hi = bound, 2
            # Lower: the mirror (q → −q).
            D = q[i] - q_min[i] + dtv
            if np.isfinite(D):
                b = -2.0 * dtv + 2.0 * a * c
                disc = b * b - 4.0 * dt * dt * (v[i] * v[i] - 2.0 * a * D)
                h = (-b + np.sqrt(disc)) / dt2 if disc >= 0 else v[i] / dt
                if -h > lo:
                    lo, f_lo = -h, 2
        if not np.isfinite(lo):
            f_lo = -1
        if not np.isfinite(hi):
            f_hi = -1
        if lo > hi:  # position wins (Del Prete §IV)
            mid = min(max(0.5 * (lo + hi), p_lo), p_hi)
            lo = hi = mid
            f_lo = f_hi = 0
        lower[i] = lo
        upper[i] = hi
        fam_lo[i] = f_lo
        fam_hi[i] = f_hi
    return lower, upper, fam_lo, fam_hi


def warm_up() -> None:
    """Load (or compile) :func:`_joint_bounds` before the first control step."""
    z = np.zeros(1)
    _joint_bounds(z, z, z - 1.0, z + 1.0, z + 1.0, 0.002, 20.0, 4e-6, True, True, True)


class JointBounds(Family):
    """Del Prete bounds on every actuated joint's acceleration.

    Args:
        robot: The robot (limits ``q_min``, ``q_max``, ``v_max``).
        item: The :class:`scenarios.limits.JointBounds` item (which bounds are on, ā).
        dt: Horizon of the discrete-time bounds (s), normally the control period.
        position_factor: c in ``q⁺ = q + dt v + c dt² q̈``.
    """

    group = "joint"

    def __init__(self, robot, item: JointBoundsItem, *, dt: float, position_factor: float) -> None:
        n = robot.n
        self._names = robot.joint_names
        self._item = item
        self._dt, self._c = dt, position_factor
        position = item.position
        self._q_min = robot.q_min if position else np.full(n, -INF)
        self._q_max = robot.q_max if position else np.full(n, INF)
        self._v_max = robot.v_max if item.velocity else np.full(n, INF)
        self._cols = 6 + np.arange(n)
        self._args = None

    @property
    def rows(self) -> int:
        return len(self._names)

    def setup(self, C, lower, upper) -> None:
        C[np.arange(self.rows), self._cols] = 1.0

    def fill(self, step: StepData, C, lower, upper) -> None:
        b, dt = self._item, self._dt
        kin = step.kin
        self._args = (kin.q[7:].copy(), kin.v[6:].copy())
        lower[:], upper[:], _, _ = _joint_bounds(
            *self._args,
            self._q_min,
            self._q_max,
            self._v_max,
            dt,
            b.max_deceleration,
            self._c * dt * dt,
            b.position,
            b.velocity,
            b.position and b.viability,
        )

    def names(self):
        """Per joint, which bound binds at the last filled step (``…:viability_upper``)."""
        b = self._item
        if self._args is None:
            fam_lo = fam_hi = np.zeros(self.rows, dtype=int)
        else:
            fam_lo, fam_hi = joint_acceleration_bounds(
                *self._args,
                self._q_min,
                self._q_max,
                self._v_max,
                dt=self._dt,
                max_deceleration=b.max_deceleration,
                position_factor=self._c,
                position=b.position,
                velocity=b.velocity,
                viability=b.position and b.viability,
            )[2:]
        lower = [f"{j}:{FAMILY_NAMES[f]}_lower" for j, f in zip(self._names, fam_lo, strict=True)]
        upper = [f"{j}:{FAMILY_NAMES[f]}_upper" for j, f in zip(self._names, fam_hi, strict=True)]
        return lower, upper


@lowers(JointBoundsItem, rank=2)
def joint_families(items, context: LoweringContext) -> list[Family]:
    """The Del Prete bounds of each item (a stack normally holds one)."""
    o = context.options
    return [
        JointBounds(context.robot, item, dt=o.dt, position_factor=o.position_factor)
        for item in items
        if item.position or item.velocity
    ]


declines(
    JointLimitsTask,
    "hqp bounds the joints with a JointBounds item (Del Prete 2018), not with the "
    "dissertation's locks (§5.1)",
)
