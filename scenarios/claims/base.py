"""The claim machinery: :class:`Claim` (a kind, the controllers it applies to, a window),
:class:`Bounded` (a bound on a measured number) and the registry :data:`CLAIM_KINDS` that
:func:`register` fills (the kinds themselves are in the sibling modules)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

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
