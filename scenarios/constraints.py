"""The constraint specifications: what the robot must keep clear of, not a motion to track.

:class:`JointLimitsTask` (joint limits, §5.1) and :class:`ObstacleTask` (a moving
:class:`Sphere`, eq. 5.10–5.13) never evaluate to a task term; the analytic controller turns
them into joint locks and repulsions above every level (chapter 5), the QP controller into
inequalities. Every argument is checked where it is given (constructor) or resolved
(:meth:`ConstraintSpec.bind`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInput, InvalidParameter, UnknownFrame
from .goals import MAX_FREQUENCY
from .kinematics import Kinematics
from .policies import Gains
from .robot import Robot
from .validation import check_name, check_names, check_positive, check_type, joint_indices, vector3


class ConstraintSpec:
    """Base of the constraint specifications: what the robot must keep clear of (joint limits,
    obstacles), not a motion to track.

    A constraint has a name, a kind and the gains of its constraint policy (the analytic
    controller's locking and repulsion tasks, eq. 5.16–5.17); it has no priority, target or
    trajectory and never evaluates to a :class:`TaskTerm`. A :class:`~scenarios.Stack` keeps
    the constraints apart from its levels (:attr:`Stack.constraints`).

    Args:
        name: Unique name in the stack.
        gains: Gains of the constraint policy (``kp`` s⁻², ``kv`` s⁻¹; default ``kp = 400``).
    """

    kind = ""

    def __init__(self, name: str, *, gains: Gains | None = None) -> None:
        self.name = check_name("constraint", name)
        check_type(f"constraint {name!r}", "gains", gains, Gains, "a Gains")
        self.gains = gains or Gains(kp=400.0)
        self._robot: Robot | None = None

    def bind(self, robot: Robot) -> None:
        """Resolve names against ``robot``; raises UnknownFrame/UnknownJoint (with ``key``)."""
        self._robot = robot

    def start(self, kin: Kinematics, t: float = 0.0) -> None:
        """Nothing to anchor: a constraint has no goal."""

    @property
    def robot(self) -> Robot | None:
        """The robot the constraint is bound to (None before :meth:`bind`)."""
        return self._robot

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


class JointLimitsTask(ConstraintSpec):
    """Joint-limit handling (dissertation §5.1, eq. 5.7–5.9, 5.31–5.33).

    Args:
        joints: Joints watched (all by default).
        margin: Width of the activation zone before each hard limit (rad).
        lock_offset: Lock position inside the zone, measured from the hard limit (rad,
            0 < lock_offset < margin).
        gains: Gains of the lock's attraction policy (default kp = 400).
    """

    kind = "joint_limits"

    def __init__(
        self,
        name: str = "joint_limits",
        *,
        joints: Sequence[str] | None = None,
        margin: float = 0.1,
        lock_offset: float = 0.05,
        gains: Gains | None = None,
    ) -> None:
        owner = f"constraint {name!r}"
        self.margin = check_positive(owner, "margin", margin)
        lock = check_positive(owner, "lock_offset", lock_offset)
        if not lock < self.margin:
            raise InvalidParameter(
                owner, "lock_offset", f"a number in (0, margin = {margin})", lock
            )
        self.lock_offset = lock
        self.joints = None if joints is None else check_names(owner, "joints", joints)
        self._idx = np.zeros(0, dtype=int)
        super().__init__(name, gains=gains)

    def bind(self, robot: Robot) -> None:
        self._idx = joint_indices(robot, self.joints, "joints")
        super().bind(robot)

    @property
    def joint_indices(self) -> np.ndarray:
        """Indices of the watched joints in the actuated vector (``q[7:]``, ``v[6:]``)."""
        return self._idx

    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) hard limits of the watched joints (rad)."""
        if self._robot is None:
            raise InvalidInput(f"constraint {self.name}: limits unknown before bind(robot)")
        return self._robot.q_min[self._idx], self._robot.q_max[self._idx]


# m: an obstacle sphere larger than this is no obstacle near a humanoid; MuJoCo cannot build
# a contact frame against a radius of 1e300 (mju_makeFrame aborts the run).
MAX_RADIUS = 10.0


@dataclass(frozen=True)
class Sphere:
    """A spherical obstacle: ``centre(t) = centre + velocity·t + amplitude·sin(2π f t)``
    (m, m/s, m, Hz; world frame). ``object`` names the world object it is (a sphere of the
    scenario's world, :mod:`scenarios.world`, whose centre and radius these are: the
    simulation moves that object along the path); None: a sphere of its own."""

    centre: tuple[float, float, float]
    radius: float
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    amplitude: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frequency: float = 0.0
    object: str | None = None

    def __post_init__(self) -> None:
        for key in ("centre", "velocity", "amplitude"):
            object.__setattr__(self, key, vector3("sphere", key, getattr(self, key)))
        radius = check_positive("sphere", "radius", self.radius)
        if radius > MAX_RADIUS:
            raise InvalidParameter("sphere", "radius", f"at most {MAX_RADIUS:g} m", radius)
        frequency = check_positive("sphere", "frequency", self.frequency, zero=True)
        if frequency > MAX_FREQUENCY:
            raise InvalidParameter(
                "sphere", "frequency", f"at most {MAX_FREQUENCY:g} Hz", frequency
            )
        object.__setattr__(self, "radius", radius)
        object.__setattr__(self, "frequency", frequency)

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centre position (m), velocity (m/s), acceleration (m/s²) at time t."""
        c = np.asarray(self.centre, float)
        v = np.asarray(self.velocity, float)
        a = np.asarray(self.amplitude, float)
        w = 2 * np.pi * self.frequency
        return (
            c + v * t + a * np.sin(w * t),
            v + a * w * np.cos(w * t),
            -a * w * w * np.sin(w * t),
        )


@dataclass(frozen=True)
class Proximity:
    """Distance of one robot point to an obstacle surface along the unit vector ``n``
    (pointing from the obstacle to the point): d (m), J_d = nᵀ J_p (1×nv),
    drift ḋ-rate terms such that d̈ = J_d q̈ + drift (m/s²)."""

    frame: str
    distance: float
    normal: np.ndarray
    J: np.ndarray
    drift: float
    rate: float


class ObstacleTask(ConstraintSpec):
    """Obstacle avoidance (eq. 5.10–5.13): keep robot frames ``safety`` metres away from a
    moving sphere; a 1D repulsion along the distance vector per frame within range.

    Args:
        frames: The robot frames watched (a non-empty list).
        sphere: The obstacle.
        safety: Safety distance to the sphere's surface (m, > 0).
        deceleration: ā of the QP controller's viability bound on each distance (m/s², > 0).
        gains: Gains of the analytic controller's repulsion policy (default kp = 400).
    """

    kind = "obstacle"

    def __init__(
        self,
        name: str,
        *,
        frames: Sequence[str],
        sphere: Sphere,
        safety: float = 0.05,
        deceleration: float = 5.0,
        gains: Gains | None = None,
    ) -> None:
        owner = f"constraint {name!r}"
        self.frames = check_names(owner, "frames", frames, allow_empty=False)
        if not isinstance(sphere, Sphere):
            raise InvalidParameter(owner, "sphere", "a Sphere", sphere)
        self.sphere = sphere
        self.safety = check_positive(owner, "safety", safety)
        self.deceleration = check_positive(owner, "deceleration", deceleration)
        self._fids: list[int] = []
        super().__init__(name, gains=gains)

    @property
    def body(self) -> str:
        """The simulation's body of its sphere: the world object it is, or its own sphere's
        (``obstacle_<name>``)."""
        return self.sphere.object or f"obstacle_{self.name}"

    def bind(self, robot: Robot) -> None:
        try:
            self._fids = [robot.frame_id(f) for f in self.frames]
        except UnknownFrame as err:
            raise err.at("frames") from None
        super().bind(robot)

    @property
    def frame_ids(self) -> tuple[int, ...]:
        """pinocchio indices of the watched frames (after :meth:`bind`)."""
        return tuple(self._fids)

    def proximities(self, kin: Kinematics, t: float) -> list[Proximity]:
        """Distance, Jacobian and drift of every watched frame to the sphere's surface."""
        c, cv, ca = self.sphere.state(t)
        out = []
        for frame, fid in zip(self.frames, self._fids, strict=True):
            p = kin.placement(fid).translation
            r = p - c
            dist = float(np.linalg.norm(r))
            n = r / dist if dist > 1e-9 else np.array([0.0, 0.0, 1.0])
            Jp = kin.jacobian(fid)[:3]
            vp = Jp @ kin.v
            rel_v = vp - cv
            # d = |p - c| - R: d̈ = nᵀ(p̈ - c̈) + |rel_v_⊥|² / |r|
            perp = rel_v - n * float(n @ rel_v)
            curvature = float(perp @ perp) / max(dist, 1e-9)
            drift = float(n @ (kin.drift(fid)[:3] - ca)) + curvature
            out.append(
                Proximity(
                    frame, dist - self.sphere.radius, n, (n @ Jp)[None, :], drift, float(n @ rel_v)
                )
            )
        return out
