"""Claims on the contacts: how much of each contact's friction cone, torsion and
centre-of-pressure range a run used, the load it carried, where it ended (a foot's placement),
how far a held world object moved."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Literal

from .base import Bounded, ClaimValueError, register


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
class ObjectDisplacement(Bounded):
    """How far a free world object (one with a ``mass``) moved from where it started: the
    largest distance (m) of its centre from its initial position over the window, in the
    simulation. Bounded above, it says the object is held (a box between two hands)."""

    kind: ClassVar[str] = "object_displacement"
    subject_field: ClassVar[str] = "object"
    unit: ClassVar[str] = "m"
    extreme: ClassVar[str] = "max"

    object: str
