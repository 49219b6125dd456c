"""Contacts with the environment (dissertation §2.1: the supporting links).

A contact constrains its frame: ``Js q̈ + J̇s v = 0``. Jacobians are those of the contact frame
origin, LOCAL_WORLD_ALIGNED, ``[linear; angular]``; a contact wrench is the ``[force; torque]``
the environment applies to the robot (N, N·m), world-aligned at the frame origin. The contact
normal is the frame's local z axis.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from .errors import CrossWBCError, InvalidInput
from .kinematics import Kinematics
from .robot import Robot, Sole


@dataclass(frozen=True)
class Contact:
    """Base of contacts. ``friction`` is Coulomb's μ; ``min_force`` the least normal force (N)
    the QP controller keeps (unilaterality margin)."""

    frame: str
    friction: float = 1.0
    min_force: float = 0.0
    kind: ClassVar[str] = ""
    dim: ClassVar[int] = 0

    def __post_init__(self) -> None:
        if not np.isfinite(self.friction) or self.friction <= 0:
            raise InvalidInput(f"contact {self.frame}: friction must be > 0, got {self.friction}")
        if self.min_force < 0:
            raise InvalidInput(f"contact {self.frame}: min_force must be >= 0")

    def bind(self, robot: Robot) -> Contact:
        """Check the frame exists on ``robot`` (raises :class:`UnknownFrame`)."""
        robot.frame_id(self.frame)
        return self

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """Js rows of this contact (dim × nv)."""
        raise NotImplementedError

    def drift(self, kin: Kinematics) -> np.ndarray:
        """J̇s v rows (classical, q̈ = 0)."""
        raise NotImplementedError

    def normal(self, kin: Kinematics) -> np.ndarray:
        """Unit contact normal in the world (the frame's local z)."""
        return kin.placement(kin.robot.frame_id(self.frame)).rotation[:, 2].copy()


@dataclass(frozen=True)
class SurfaceContact(Contact):
    """A flat sole in full contact: 6D constraint, wrench limited by friction and the sole
    rectangle (centre of pressure inside it). ``sole`` defaults to the robot's sole."""

    sole: Sole | None = None
    kind: ClassVar[str] = "surface"
    dim: ClassVar[int] = 6

    def bind(self, robot: Robot) -> SurfaceContact:
        robot.frame_id(self.frame)
        if self.sole is not None:
            return self
        if self.frame not in robot.soles:
            raise CrossWBCError(
                f"surface contact on {self.frame!r} needs a sole rectangle; frames with soles on "
                f"{robot.name}: {', '.join(robot.soles) or 'none'} (or pass sole=Sole(...))"
            )
        return replace(self, sole=robot.soles[self.frame])

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        return kin.jacobian(kin.robot.frame_id(self.frame))

    def drift(self, kin: Kinematics) -> np.ndarray:
        return kin.drift(kin.robot.frame_id(self.frame))

    def corners_world(self, kin: Kinematics) -> np.ndarray:
        """Sole corners relative to the frame origin, world-aligned (4×3, m)."""
        if self.sole is None:
            raise CrossWBCError(f"contact {self.frame} is not bound to a robot")
        R = kin.placement(kin.robot.frame_id(self.frame)).rotation
        return (R @ self.sole.corners().T).T


@dataclass(frozen=True)
class PointContact(Contact):
    """A point contact at the frame origin: 3D translational constraint, force in the cone."""

    kind: ClassVar[str] = "point"
    dim: ClassVar[int] = 3

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        return kin.jacobian(kin.robot.frame_id(self.frame))[:3]

    def drift(self, kin: Kinematics) -> np.ndarray:
        return kin.drift(kin.robot.frame_id(self.frame))[:3]


FORCE_TOL = 1e-6  # N


def contact_wrench(contact: Contact, force: np.ndarray) -> np.ndarray:
    """The 6D wrench ``[f; τ]`` of a contact's force vector (3 → zero torque)."""
    return force if contact.dim == 6 else np.concatenate([force, np.zeros(3)])


def friction_usage(contact: Contact, wrench: np.ndarray, normal: np.ndarray) -> float:
    """|f_t| / (μ f_n): 1 on the cone's surface, > 1 outside, inf when pulling (f_n < 0) or
    sliding without load. Forces below ``FORCE_TOL`` (N, solver round-off) count as zero."""
    fn = float(normal @ wrench[:3])
    ft = float(np.linalg.norm(wrench[:3] - fn * normal))
    if ft <= FORCE_TOL and fn > -FORCE_TOL:
        return 0.0
    if fn <= FORCE_TOL:
        return float("inf")
    return ft / (contact.friction * fn)


def centre_of_pressure(
    contact: SurfaceContact, wrench: np.ndarray, rotation: np.ndarray
) -> np.ndarray | None:
    """CoP (x, y) in the sole plane, contact-frame coordinates (m); None without normal force.
    ``wrench`` is world-aligned at the frame origin, ``rotation`` the frame's orientation."""
    if contact.sole is None:
        raise CrossWBCError(f"contact {contact.frame} is not bound to a robot")
    f = rotation.T @ wrench[:3]
    tau = rotation.T @ wrench[3:]
    if f[2] <= 1e-9:
        return None
    z = contact.sole.z
    # Moment about the sole point p = (px, py, z): tau_p = tau - p x f; CoP: tau_p,xy = 0.
    return np.array([(-tau[1] + z * f[0]) / f[2], (tau[0] + z * f[1]) / f[2]])


def cop_margin(contact: SurfaceContact, wrench: np.ndarray, rotation: np.ndarray) -> float:
    """Signed distance (m) of the centre of pressure inside the sole rectangle (negative:
    outside; -inf without normal force). ``wrench`` is world-aligned at the frame origin."""
    cop = centre_of_pressure(contact, wrench, rotation)
    if cop is None:
        return float("-inf")
    px, py = cop
    (x0, x1), (y0, y1) = contact.sole.x, contact.sole.y  # type: ignore[union-attr]
    return float(min(px - x0, x1 - px, py - y0, y1 - py))
