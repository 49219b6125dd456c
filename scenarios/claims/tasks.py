"""Claims on a task: its error (:class:`TaskError`), the condition of its level (eq. 3.41/3.42,
5.25), the effort a criterion task lowers, the poses a switching posture follows."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from .base import Bounded, Claim, ClaimValueError, register

MAX_SMOOTH = 1.0  # s: a task error averaged over longer is not a tracking error


MAX_SMOOTH = 1.0  # s: a task error averaged over longer is not a tracking error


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
class EffortDecrease(Bounded):
    """By what factor an effort task's potential V (4.44) falls over the window:
    V(t0) / V(t1) (``min = 2`` says it at least halves)."""

    kind: ClassVar[str] = "effort_decrease"
    subject_field: ClassVar[str] = "task"
    task_kinds: ClassVar[tuple[str, ...]] = ("effort",)

    task: str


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
