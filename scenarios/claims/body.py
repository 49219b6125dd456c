"""Claims on the robot's body: distances to obstacles and between links, repulsions and joint locks
that engage, the centroidal angular momentum, a frame's tilt, per-joint torque, range, velocity
and acceleration, and falls."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from .base import LIMIT_TOLERANCE, Bounded, Claim, ClaimValueError, register


@register
@dataclass(frozen=True, kw_only=True)
class ObstacleDistance(Bounded):
    """The least distance to an obstacle task's sphere over the window (m): between the
    sphere and the robot's MuJoCo geometry (``of = "geometry"``; < 0 means they touch), or
    from the task's watched frames to the sphere surface (``"frames"``, what the controllers
    regulate)."""

    kind: ClassVar[str] = "obstacle_distance"
    task_kinds: ClassVar[tuple[str, ...]] = ("obstacle",)
    unit: ClassVar[str] = "m"
    extreme: ClassVar[str] = "min"

    task: str
    of: Literal["geometry", "frames"] = "geometry"

    @property
    def subject(self) -> str:
        return f"{self.task} ({self.of})"


@register
@dataclass(frozen=True, kw_only=True)
class LinkDistance(Bounded):
    """The least distance between the link spheres of a self-collision item's pairs over the
    window (m; ``‖p_a − p_b‖ − r_a − r_b``, eq. 5.35), what the controllers keep above the
    item's safety distance."""

    kind: ClassVar[str] = "link_distance"
    subject_field: ClassVar[str] = "task"
    task_kinds: ClassVar[tuple[str, ...]] = ("self_collision",)
    unit: ClassVar[str] = "m"
    extreme: ClassVar[str] = "min"

    task: str


@dataclass(frozen=True, kw_only=True)
class _Occurrence(Claim):
    """That something happens on some step of the window (or never); measured: the number
    of steps it does."""

    verb: ClassVar[str] = ""
    flag: ClassVar[str] = ""  # the boolean field saying whether it should happen

    @property
    def wanted(self) -> bool:
        return bool(getattr(self, self.flag))

    @property
    def prefix_safe(self) -> bool:
        return not self.wanted

    def expected(self) -> str:
        return f"{self.verb} on some step" if self.wanted else f"never {self.verb}"

    def holds(self, measured: Any) -> bool:
        return measured is not None and (int(measured) > 0) == self.wanted


@register
@dataclass(frozen=True, kw_only=True)
class Repulsion(_Occurrence):
    """Whether the distance rows of an obstacle or self-collision constraint engage on a step:
    the analytic constraint level's repulsions (eq. 5.10–5.13, 5.34–5.36), the QP's distance
    rows active at its solution or blocking a level (the robust hierarchy then relaxes the
    level instead of pinning the row)."""

    kind: ClassVar[str] = "repulsion"
    subject_field: ClassVar[str] = "task"
    task_kinds: ClassVar[tuple[str, ...]] = ("obstacle", "self_collision")
    verb: ClassVar[str] = "active"
    flag: ClassVar[str] = "active"

    task: str
    active: bool = True


@register
@dataclass(frozen=True, kw_only=True)
class JointLock(_Occurrence):
    """Whether a joint's limit handling engages: an analytic lock (5.31–5.33) or a binding
    QP bound on the joint (position, velocity, viability)."""

    kind: ClassVar[str] = "joint_lock"
    subject_field: ClassVar[str] = "joint"
    verb: ClassVar[str] = "engaged"
    flag: ClassVar[str] = "engaged"

    joint: str
    engaged: bool = True


@register
@dataclass(frozen=True, kw_only=True)
class AngularMomentum(Bounded):
    """The largest centroidal angular momentum over the window (kg·m²/s): the norm of its
    components along ``axes`` (world axes, about the centre of mass), at the states of the
    controller's run. Limbs that whirl to meet a COG task show here."""

    kind: ClassVar[str] = "angular_momentum"
    unit: ClassVar[str] = "kg·m²/s"
    extreme: ClassVar[str] = "max"

    axes: str = "xyz"

    def __post_init__(self) -> None:
        super().__post_init__()
        if (
            not self.axes
            or any(a not in "xyz" for a in self.axes)
            or len(set(self.axes)) != len(self.axes)
        ):
            raise ClaimValueError("axes", "a subset of 'xyz'", self.axes)

    @property
    def subject(self) -> str:
        return f"|L_{self.axes}|" if self.axes != "xyz" else "|L|"


@register
@dataclass(frozen=True, kw_only=True)
class Tilt(Bounded):
    """The largest tilt of a robot frame over the window (rad): the angle between the frame's
    z axis and the world's vertical, at the states of the controller's run. An upright posture
    (the pose attractor of §4.3) keeps the torso's small while a task moves the body."""

    kind: ClassVar[str] = "tilt"
    subject_field: ClassVar[str] = "frame"
    unit: ClassVar[str] = "rad"
    extreme: ClassVar[str] = "max"

    frame: str


@dataclass(frozen=True, kw_only=True)
class _PerJoint(Bounded):
    """The largest value over the window and the listed joints (every joint by default)."""

    extreme: ClassVar[str] = "max"

    joints: tuple[str, ...] | None = None

    @property
    def subject(self) -> str:
        return ", ".join(self.joints) if self.joints else "all joints"


@register
@dataclass(frozen=True, kw_only=True)
class TorqueUsage(_PerJoint):
    """max |τ_i| / τ_max,i of the commanded torques."""

    kind: ClassVar[str] = "torque_usage"


@register
@dataclass(frozen=True, kw_only=True)
class JointLimits(_PerJoint):
    """How far (rad) the joints go past their position limits: 0 inside. By default at most
    ``LIMIT_TOLERANCE`` (1e-3 rad)."""

    kind: ClassVar[str] = "joint_limits"
    unit: ClassVar[str] = "rad"

    max: float | None = LIMIT_TOLERANCE


@register
@dataclass(frozen=True, kw_only=True)
class JointVelocity(_PerJoint):
    """max |q̇_i| (rad/s) of the run's joint velocities: what a velocity saturation
    (ω_max, eq. 3.43–3.44, 4.57) keeps the joints under."""

    kind: ClassVar[str] = "joint_velocity"
    unit: ClassVar[str] = "rad/s"


@register
@dataclass(frozen=True, kw_only=True)
class JointAcceleration(_PerJoint):
    """max |q̈_i| (rad/s²): of the controller's commanded accelerations (``source =
    "commanded"``) or of MuJoCo's (``"measured"``, contact impacts included); what an
    acceleration saturation (α_max, eq. 3.47–3.50, 4.55–4.56) bounds."""

    kind: ClassVar[str] = "joint_acceleration"
    unit: ClassVar[str] = "rad/s²"

    source: Literal["commanded", "measured"] = "commanded"


@register
@dataclass(frozen=True, kw_only=True)
class Fall(Claim):
    """Whether the robot falls in the window (base below 60 % of its start height or
    tilted over 45°, the harness's test)."""

    kind: ClassVar[str] = "fall"

    falls: bool = False

    @property
    def prefix_safe(self) -> bool:
        return not self.falls

    def expected(self) -> str:
        return "falls" if self.falls else "no fall"

    def holds(self, measured: Any) -> bool:
        return isinstance(measured, bool) and measured == self.falls
