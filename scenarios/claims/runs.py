"""Claims on the runs: the two controllers agreeing on the same states, the solve time
(absolute, or against the yardstick timed at every step), and the actions of a behavior the
run went through."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from .base import Bounded, Claim, ClaimValueError, register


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
