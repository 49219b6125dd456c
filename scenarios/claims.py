"""Claims: checkable statements a scenario makes about its runs (``[[expect.claims]]``).

A claim has a kind, names the controllers it applies to and, optionally, a time window
``[t0, t1]`` (s, scenario time; default: the whole duration the file declares). What it
expects is either a bound on a measured number (``min`` and/or ``max``) or a yes/no (a fall,
an engaged lock, an active repulsion) or a sequence (the poses a switching posture went
through). The harness measures each claim on the run the named controller drove
(:mod:`compare.claims`) and says whether it holds.

Each kind is a small frozen dataclass registered in :data:`CLAIM_KINDS` by :func:`register`:
its fields are its TOML keys, their annotations drive the parsing (and the errors, which name
the file, the dotted key such as ``expect.claims[2].max`` and the expected type). A new kind
is one dataclass here and one measurement in :mod:`compare.claims` — no switch to edit.

A claim is *prefix-safe* when it holds on every beginning of a run it holds on (an upper
bound on a maximum, a lower bound on a minimum, "never"): a run shortened with a duration
override checks it over the part that was run. Any other claim is checked only when its
whole window was run ("not applicable" otherwise).
"""

from __future__ import annotations

import difflib
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import MISSING, dataclass, fields
from typing import Any, ClassVar, Literal

from .errors import ScenarioError

if typing.TYPE_CHECKING:
    from .robot import Robot

# Joint-limit overshoot (rad) below which a crossing is rounding or contact softness.
LIMIT_TOLERANCE = 1e-3

CLAIM_KINDS: dict[str, type[Claim]] = {}


def register(cls: type[Claim]) -> type[Claim]:
    """Add a claim kind to :data:`CLAIM_KINDS` under ``cls.kind``."""
    CLAIM_KINDS[cls.kind] = cls
    return cls


class ClaimValueError(ValueError):
    """A claim field with a value its kind cannot use (the parser adds file and key)."""

    def __init__(self, key: str, expected: str, got: object) -> None:
        self.key, self.expected, self.got = key, expected, got
        super().__init__(f"{key}: expected {expected}, got {got!r}")


@dataclass(frozen=True, kw_only=True)
class Claim:
    """Base of the claim kinds.

    Attributes:
        controllers: The controllers the claim applies to (names as in ``--controllers``).
        window: ``(t0, t1)`` in s; ``None``: from 0 to the duration the scenario declares.
    """

    kind: ClassVar[str] = ""
    task_kinds: ClassVar[tuple[str, ...]] = ()  # the task kinds a ``task`` field may name
    subject_field: ClassVar[str] = ""  # the field naming what the claim is about

    controllers: tuple[str, ...]
    window: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if not self.controllers:
            raise ClaimValueError("controllers", "a non-empty list of controller names", [])
        if self.window is not None:
            t0, t1 = self.window
            if not (math.isfinite(t0) and math.isfinite(t1) and 0.0 <= t0 < t1):
                raise ClaimValueError("window", "[t0, t1] with 0 <= t0 < t1 (s)", list(self.window))

    @property
    def subject(self) -> str:
        """What the claim is about (a task, a joint...), for its one-line description."""
        return str(getattr(self, self.subject_field)) if self.subject_field else ""

    @property
    def prefix_safe(self) -> bool:
        """Whether the claim holds on every beginning of a run it holds on."""
        return False

    def expected(self) -> str:
        raise NotImplementedError

    def holds(self, measured: Any) -> bool:
        raise NotImplementedError

    def describe(self) -> str:
        """One line: kind, subject, statistic, window."""
        parts = [self.kind]
        if self.subject:
            parts.append(self.subject)
        if self.window is not None:
            parts.append(f"in [{self.window[0]:g}, {self.window[1]:g}] s")
        return " ".join(parts)


MAX_SMOOTH = 1.0  # s: a task error averaged over longer is not a tracking error


@dataclass(frozen=True, kw_only=True)
class Bounded(Claim):
    """A claim on a number: ``min <= measured <= max`` (either bound may be left out)."""

    unit: ClassVar[str] = ""
    extreme: ClassVar[str] = ""  # "max" or "min" when the measurement is an extreme

    min: float | None = None
    max: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.min is None and self.max is None:
            raise ClaimValueError("max", "a bound: min, max or both", None)
        for key in ("min", "max"):
            value = getattr(self, key)
            if value is not None and not math.isfinite(value):
                raise ClaimValueError(key, "a finite number", value)
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ClaimValueError("max", f"a number >= min ({self.min:g})", self.max)

    @property
    def statistic(self) -> str:
        """Which statistic over the window is bounded (for descriptions and prefix safety)."""
        return self.extreme

    @property
    def prefix_safe(self) -> bool:
        stat = self.statistic
        return (stat == "max" and self.min is None) or (stat == "min" and self.max is None)

    def expected(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        if self.min is None:
            return f"≤ {self.max:.10g}{unit}"
        if self.max is None:
            return f"≥ {self.min:.10g}{unit}"
        return f"in [{self.min:.10g}, {self.max:.10g}]{unit}"

    def holds(self, measured: Any) -> bool:
        if measured is None or isinstance(measured, bool):
            return False
        x = float(measured)  # +inf passes a lower bound (κ of a singular level) only
        if math.isnan(x):
            return False
        return (self.min is None or x >= self.min) and (self.max is None or x <= self.max)

    def describe(self) -> str:
        text = super().describe()
        stat = self.statistic
        return text.replace(self.kind, f"{self.kind} ({stat})", 1) if stat else text


@register
@dataclass(frozen=True, kw_only=True)
class TaskError(Bounded):
    """‖e‖ of a task (its units: m, rad...; N for a force task, its goal against the wrench
    MuJoCo measures) over the window: final value, RMS, max or mean (steps where a phase
    leaves the task out are skipped). ``smooth`` (s, default 0: raw) first averages the error
    over the trailing ``smooth`` seconds at each step, as a force sensor's low-pass does:
    MuJoCo's force on a contact that slides alternates from step to step about its mean."""

    kind: ClassVar[str] = "task_error"
    subject_field: ClassVar[str] = "task"
    task_kinds: ClassVar[tuple[str, ...]] = (
        "com",
        "position",
        "orientation",
        "pose",
        "gaze",
        "posture",
        "switching_posture",
        "force",
        "internal_force",
    )

    task: str
    stat: Literal["final", "rms", "max", "mean"] = "rms"
    smooth: float = 0.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not math.isfinite(self.smooth) or not 0.0 <= self.smooth <= MAX_SMOOTH:
            raise ClaimValueError("smooth", f"a duration in [0, {MAX_SMOOTH:g}] s", self.smooth)

    @property
    def statistic(self) -> str:
        return self.stat


@register
@dataclass(frozen=True, kw_only=True)
class Condition(Bounded):
    """κ of the level holding a task: κ(Λ*⁻¹) (``of = "lambda"``, eq. 3.42/5.25) or κ(J*)
    (``"jacobian"``, eq. 3.41), as the controller reports it; ``min`` on the max says it
    crosses a value."""

    kind: ClassVar[str] = "condition"
    task_kinds: ClassVar[tuple[str, ...]] = (*TaskError.task_kinds, "effort")

    task: str
    of: Literal["lambda", "jacobian"] = "lambda"
    stat: Literal["max", "min", "final"] = "max"

    @property
    def subject(self) -> str:
        return f"{self.task} κ({'Λ*⁻¹' if self.of == 'lambda' else 'J*'})"

    @property
    def statistic(self) -> str:
        return self.stat


@register
@dataclass(frozen=True, kw_only=True)
class FullCondition(Bounded):
    """κ(J) of a task's full Jacobian (free of the supports and of the levels above; κ(J_cog)
    beside κ(J*_cog) of eq. 2.53 in the dissertation's fig. 2.7), at the states of the
    controller's run: σ₁/σ_m with the task's unit blocks scaled as the levels' κ are
    (:func:`scenarios.feasibility.unit_scaling`). It stays bounded where only the supports or
    the levels above make the task singular."""

    kind: ClassVar[str] = "full_condition"
    task_kinds: ClassVar[tuple[str, ...]] = TaskError.task_kinds

    task: str
    stat: Literal["max", "min", "final"] = "max"

    @property
    def subject(self) -> str:
        return f"{self.task} κ(J)"

    @property
    def statistic(self) -> str:
        return self.stat


@register
@dataclass(frozen=True, kw_only=True)
class ConditionRatio(Bounded):
    """κ(J*) of the level holding a task (3.41, 2.53, as the controller reports it) over κ(J)
    of the task's full Jacobian (:class:`FullCondition`) at the same step: how much of the
    level's ill-conditioning comes from the supports and the levels above (the dissertation's
    fig. 2.7: κ(J*_cog) grows without bound at full leg stretch, κ(J_cog) does not).
    Meaningful for a task alone on its level."""

    kind: ClassVar[str] = "condition_ratio"
    task_kinds: ClassVar[tuple[str, ...]] = TaskError.task_kinds

    task: str
    stat: Literal["max", "min", "final"] = "max"

    @property
    def subject(self) -> str:
        return f"{self.task} κ(J*)/κ(J)"

    @property
    def statistic(self) -> str:
        return self.stat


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
class EffortDecrease(Bounded):
    """By what factor an effort task's potential V (4.44) falls over the window:
    V(t0) / V(t1) (``min = 2`` says it at least halves)."""

    kind: ClassVar[str] = "effort_decrease"
    subject_field: ClassVar[str] = "task"
    task_kinds: ClassVar[tuple[str, ...]] = ("effort",)

    task: str


@dataclass(frozen=True, kw_only=True)
class _ContactUsage(Bounded):
    """The largest usage over the window and the listed contacts (all by default), of the
    controller's commanded wrenches (``source = "predicted"``) or MuJoCo's (``"measured"``),
    on loaded steps (where the usage is defined)."""

    extreme: ClassVar[str] = "max"

    source: Literal["predicted", "measured"] = "predicted"
    contacts: tuple[str, ...] | None = None

    @property
    def subject(self) -> str:
        which = ", ".join(self.contacts) if self.contacts else "all contacts"
        return f"{which} ({self.source})"


@register
@dataclass(frozen=True, kw_only=True)
class FrictionUsage(_ContactUsage):
    """|f_t| / (μ f_n): 1 on the friction cone."""

    kind: ClassVar[str] = "friction_usage"


@register
@dataclass(frozen=True, kw_only=True)
class TorsionUsage(_ContactUsage):
    """The yaw moment's place in the range the sole's friction allows (1 on a bound)."""

    kind: ClassVar[str] = "torsion_usage"


@register
@dataclass(frozen=True, kw_only=True)
class CopUsage(_ContactUsage):
    """The centre of pressure's distance from the sole centre relative to the half-length
    and half-width, the larger of the two (1 on the sole's edge): surface contacts only."""

    kind: ClassVar[str] = "cop_usage"


@register
@dataclass(frozen=True, kw_only=True)
class ContactLoad(Bounded):
    """The share of the robot's weight a contact carries: its normal force ``n·f`` (along
    the contact's normal, :meth:`scenarios.contacts.Contact.normal`) over ``M g``,
    dimensionless, of MuJoCo's measured wrench (``source = "measured"``, default) or the
    controller's commanded one; the statistic ``stat`` over the window's steps. With several
    contacts (all by default) every one's statistic is bounded: the measurement is the
    smallest of them when ``min`` is given, else the largest."""

    kind: ClassVar[str] = "contact_load"

    source: Literal["predicted", "measured"] = "measured"
    contacts: tuple[str, ...] | None = None
    stat: Literal["min", "mean", "max", "final"] = "min"

    @property
    def statistic(self) -> str:
        return self.stat

    @property
    def subject(self) -> str:
        which = ", ".join(self.contacts) if self.contacts else "all contacts"
        return f"{which} ({self.source})"


@register
@dataclass(frozen=True, kw_only=True)
class ObjectDisplacement(Bounded):
    """How far a free world object (one with a ``mass``) moved from where it started: the
    largest distance (m) of its centre from its initial position over the window, in the
    simulation. Bounded above, it says the object is held (a box between two hands)."""

    kind: ClassVar[str] = "object_displacement"
    subject_field: ClassVar[str] = "object"
    unit: ClassVar[str] = "m"
    extreme: ClassVar[str] = "max"

    object: str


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


@dataclass(frozen=True, kw_only=True)
class _Pair(Bounded):
    """A claim on two controllers evaluated on the same states (every run of the
    comparison: each one's own run with the other as a shadow)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if len(self.controllers) != 2 or len(set(self.controllers)) != 2:
            raise ClaimValueError("controllers", "two different controller names", self.controllers)

    @property
    def subject(self) -> str:
        return " vs ".join(self.controllers)


@register
@dataclass(frozen=True, kw_only=True)
class Agreement(_Pair):
    """Expected-equal steps on which the two controllers disagree (beyond the scenario's
    tolerance): 0 by default."""

    kind: ClassVar[str] = "agreement"
    unit: ClassVar[str] = "steps"
    extreme: ClassVar[str] = "count"

    max: float | None = 0.0

    @property
    def prefix_safe(self) -> bool:
        return self.min is None


@register
@dataclass(frozen=True, kw_only=True)
class ExpectedEqual(_Pair):
    """The fraction of steps on which the two controllers are expected equal (no
    inequality binds, no rank change...): ``min`` says the agreement is not vacuous."""

    kind: ClassVar[str] = "expected_equal"
    extreme: ClassVar[str] = "fraction"


@register
@dataclass(frozen=True, kw_only=True)
class SolveTime(Bounded):
    """Per-step solve time of the controller (ms): median, p90, max or mean over the window."""

    kind: ClassVar[str] = "solve_time"
    unit: ClassVar[str] = "ms"

    stat: Literal["median", "p90", "max", "mean"] = "median"

    @property
    def statistic(self) -> str:
        return self.stat


@register
@dataclass(frozen=True, kw_only=True)
class SolveTimeRatio(SolveTime):
    """Per-step solve time of the controller as a multiple of a yardstick step timed in the
    same run, interleaved with the controller's (:mod:`compare.yardstick`: PlaCo's standard
    step): the statistic of the controller's times over the window divided by the same
    statistic of the yardstick's. A speed target that the machine's speed moves far less than
    a time in ms (both steps slow down together; not in exactly the same proportion): a target
    in ms on a machine where the yardstick took ``r`` ms is ``max = target / r``."""

    kind: ClassVar[str] = "solve_time_ratio"
    unit: ClassVar[str] = "× the yardstick"

    @property
    def prefix_safe(self) -> bool:
        return False  # a ratio of two statistics: a prefix can move it either way


@register
@dataclass(frozen=True, kw_only=True)
class PoseSequence(Claim):
    """The poses a switching posture task followed, in order (consecutive repeats merged)."""

    kind: ClassVar[str] = "pose_sequence"
    subject_field: ClassVar[str] = "task"
    task_kinds: ClassVar[tuple[str, ...]] = ("switching_posture",)

    task: str
    poses: tuple[str, ...]

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.poses:
            raise ClaimValueError("poses", "a non-empty list of pose names", [])

    def expected(self) -> str:
        return " → ".join(self.poses)

    def holds(self, measured: Any) -> bool:
        return measured is not None and tuple(measured) == self.poses


@register
@dataclass(frozen=True, kw_only=True)
class ContactPosition(Bounded):
    """Where a contact frame ended: the distance (m) from its origin to ``point`` (world;
    ``[x, y]``: the horizontal distance) at the window's last step (a foot's placement)."""

    kind: ClassVar[str] = "contact_position"
    subject_field: ClassVar[str] = "contact"
    unit: ClassVar[str] = "m"

    contact: str
    point: tuple[float, ...]

    def __post_init__(self) -> None:
        super().__post_init__()
        if len(self.point) not in (2, 3):
            raise ClaimValueError("point", "[x, y] or [x, y, z] (m, world)", list(self.point))


@register
@dataclass(frozen=True, kw_only=True)
class ActionSequence(Claim):
    """The actions of the scenario's behavior (or its phases) the run went through, in order,
    from its initial one (:mod:`scenarios.behavior`)."""

    kind: ClassVar[str] = "action_sequence"

    actions: tuple[str, ...]

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.actions:
            raise ClaimValueError("actions", "a non-empty list of action names", [])

    def expected(self) -> str:
        return " → ".join(self.actions)

    def holds(self, measured: Any) -> bool:
        return measured is not None and tuple(measured) == self.actions


# -- parsing -----------------------------------------------------------------------------------
def parse_claims(
    raw: Any,
    *,
    file: str,
    tasks: Mapping[str, str],
    contacts: Sequence[str],
    objects: Sequence[str] = (),
    prefix: str = "expect.claims",
) -> tuple[Claim, ...]:
    """Validate ``[[expect.claims]]`` (a list of tables) into claims.

    Args:
        raw: The TOML value.
        file: The scenario file, for errors.
        tasks: ``{task name: task kind}`` of the scenario (claims naming a task are checked).
        contacts: The scenario's contact frames (claims listing contacts are checked).
        objects: The scenario's free world objects (claims naming an object are checked).
    """
    if not isinstance(raw, list):
        raise ScenarioError(file, prefix, "an array of tables [[expect.claims]]", raw)
    return tuple(
        _parse_claim(
            item, file=file, key=f"{prefix}[{i}]", tasks=tasks, contacts=contacts, objects=objects
        )
        for i, item in enumerate(raw)
    )


def _closest(word: object, valid: Sequence[str]) -> str:
    if not isinstance(word, str):
        return ""  # a number, list or table is no misspelt name
    close = difflib.get_close_matches(word, valid, n=3, cutoff=0.5)
    return f" (closest: {', '.join(close)})" if close else ""


def _parse_claim(
    raw: Any,
    *,
    file: str,
    key: str,
    tasks: Mapping[str, str],
    contacts: Sequence[str],
    objects: Sequence[str],
) -> Claim:
    if not isinstance(raw, Mapping):
        raise ScenarioError(file, key, "a table { kind = ..., controllers = [...], ... }", raw)
    kinds = sorted(CLAIM_KINDS)
    kind = raw.get("kind")
    # A name is looked up only once it is a string: a list or table is unhashable.
    if not isinstance(kind, str) or kind not in CLAIM_KINDS:
        raise ScenarioError(
            file, f"{key}.kind", "a claim kind: " + ", ".join(kinds) + _closest(kind, kinds), kind
        )
    cls = CLAIM_KINDS[kind]
    hints = typing.get_type_hints(cls)
    names = [f.name for f in fields(cls)]
    for k in raw:
        if k != "kind" and k not in names:
            raise ScenarioError(
                file,
                f"{key}.{k}",
                f"one of the keys of a {kind} claim: kind, "
                + ", ".join(names)
                + _closest(k, names),
                k,
            )
    values = {}
    for f in fields(cls):
        if f.name in raw:
            values[f.name] = _convert(raw[f.name], hints[f.name], file, f"{key}.{f.name}")
        elif f.default is MISSING and f.default_factory is MISSING:
            raise ScenarioError(
                file, f"{key}.{f.name}", _describe_type(hints[f.name]) + " (required)"
            )
    task = values.get("task")
    if task is not None:
        _check_task(cls, task, tasks, file, f"{key}.task")
    for field_name, frames in (
        ("contacts", values.get("contacts") or ()),
        ("contact", [values["contact"]] if "contact" in values else []),
    ):
        for frame in frames:
            if frame not in contacts:
                raise ScenarioError(
                    file,
                    f"{key}.{field_name}",
                    "contact frames of [[contacts]]: "
                    + ", ".join(contacts)
                    + _closest(frame, contacts),
                    frame,
                )
    obj = values.get("object")
    if obj is not None and obj not in objects:
        raise ScenarioError(
            file,
            f"{key}.object",
            "a free world object (one with a mass): "
            + (", ".join(objects) or "none")
            + _closest(obj, objects),
            obj,
        )
    try:
        return cls(**values)
    except ClaimValueError as err:
        raise ScenarioError(file, f"{key}.{err.key}", err.expected, err.got) from err


def _check_task(cls: type[Claim], task: str, tasks: Mapping[str, str], file: str, key: str) -> None:
    wanted = cls.task_kinds
    valid = sorted(n for n, k in tasks.items() if not wanted or k in wanted)
    if task not in valid:
        what = f"a task of kind {' or '.join(wanted)}" if wanted else "a task"
        raise ScenarioError(
            file,
            key,
            f"{what} of [[tasks]]: " + (", ".join(valid) or "none") + _closest(task, valid),
            task,
        )


def _describe_type(hint: Any) -> str:
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        return _describe_type(inner[0])
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return "a list of strings" if args[0] is str else "a list of numbers"
        return f"a list of {len(args)} numbers"
    return {str: "a string", bool: "true or false", float: "a number", int: "an integer"}.get(
        hint, str(hint)
    )


def _convert(value: Any, hint: Any, file: str, key: str) -> Any:
    """``value`` as the annotated type, or a ScenarioError naming the key and the type."""
    expected = _describe_type(hint)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in args if a is not type(None)]
        return _convert(value, inner[0], file, key)
    ok: Any = None
    if origin is Literal:
        if value in args:
            ok = value
        else:
            expected += _closest(value, [str(a) for a in args])
    elif origin is tuple:
        if isinstance(value, list):
            item = args[0]
            if len(args) == 2 and args[1] is Ellipsis:
                items = [_scalar(v, item) for v in value]
                ok = tuple(items) if all(v is not None for v in items) else None
            elif len(value) == len(args):
                items = [_scalar(v, a) for v, a in zip(value, args, strict=True)]
                ok = tuple(items) if all(v is not None for v in items) else None
    else:
        ok = _scalar(value, hint)
    if ok is None:
        raise ScenarioError(file, key, expected, value)
    return ok


def _scalar(value: Any, kind: Any) -> Any:
    if kind is bool:
        return value if isinstance(value, bool) else None
    if isinstance(value, bool):
        return None
    if kind is float:
        return float(value) if isinstance(value, int | float) and math.isfinite(value) else None
    if kind is str:
        return value if isinstance(value, str) and value else None
    return None


def check_claim_names(claims: Sequence[Claim], robot: Robot, *, file: str) -> None:
    """Raise a ScenarioError for a claim naming a joint, frame or pose ``robot`` does not
    have."""
    for i, claim in enumerate(claims):
        key = f"expect.claims[{i}]"
        named = {
            "joint": [getattr(claim, "joint", None)],
            "joints": list(getattr(claim, "joints", None) or ()),
        }
        for field_name, joints in named.items():
            for joint in joints:
                if joint is not None and joint not in robot.joint_names:
                    raise ScenarioError(
                        file,
                        f"{key}.{field_name}",
                        f"a joint of {robot.name}" + _closest(joint, robot.joint_names),
                        joint,
                    )
        frame = getattr(claim, "frame", None)
        if frame is not None and frame not in robot.frame_names:
            raise ScenarioError(
                file,
                f"{key}.frame",
                f"a frame of {robot.name}" + _closest(frame, robot.frame_names),
                frame,
            )
        for pose in getattr(claim, "poses", ()):
            if pose not in robot.poses:
                raise ScenarioError(
                    file,
                    f"{key}.poses",
                    f"poses of {robot.name}: " + ", ".join(robot.poses),
                    pose,
                )
