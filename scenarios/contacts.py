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

from .errors import CrossWBCError, InvalidParameter, UnknownFrame, is_number
from .kinematics import Kinematics
from .robot import Robot, Sole

# Coulomb's μ of real contacts is below 2; above 100 a contact does not slip anyway, and at
# 1e300 MuJoCo's accelerations overflow at the first step.
MAX_FRICTION = 100.0
FRICTION_EXPECTED = f"a number in (0, {MAX_FRICTION:g}] (Coulomb's μ)"
# A humanoid weighs 0.3-1 kN: a contact kept pressing 10 kN asks ten times the heaviest one's
# weight, which no torque limit provides (the QP only relaxes its unilateral rows).
MAX_MIN_FORCE = 1e4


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
        owner = f"contact {self.frame!r}"
        if not isinstance(self.frame, str) or not self.frame:
            raise InvalidParameter("contact", "frame", "a frame name", self.frame)
        if not is_number(self.friction) or not 0 < self.friction <= MAX_FRICTION:
            raise InvalidParameter(owner, "friction", FRICTION_EXPECTED, self.friction)
        if not is_number(self.min_force) or not 0 <= self.min_force <= MAX_MIN_FORCE:
            raise InvalidParameter(
                owner, "min_force", f"a force in [0, {MAX_MIN_FORCE:g}] N", self.min_force
            )

    def bind(self, robot: Robot) -> Contact:
        """Check the frame exists on ``robot`` (raises :class:`UnknownFrame`) and is on one of
        its feet, the links that touch the floor in the simulation (raises
        :class:`CrossWBCError`)."""
        if not robot.has_frame(self.frame):
            raise UnknownFrame(
                self.frame,
                robot.frame_names,
                f"Frames with a sole on {robot.name}: {', '.join(robot.soles) or 'none'}",
            ).at("frame")
        if robot.foot_of(self.frame) is None:
            feet = ", ".join(f.frame for f in robot.feet) or "none"
            raise CrossWBCError(
                f"contact {self.frame!r} is on no foot of {robot.name} (its feet: {feet}), so "
                "nothing holds it on the floor in the simulation; load the robot with this "
                "foot: load_robot(..., feet=[...]) or soles=[Sole(...)] ([robot] feet or soles "
                "in a file)"
            ).at("frame")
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
        super().bind(robot)
        if self.sole is not None:
            return self
        if self.frame not in robot.soles:
            raise CrossWBCError(
                f"surface contact on {self.frame!r} needs a sole rectangle; frames with soles on "
                f"{robot.name}: {', '.join(robot.soles) or 'none'} (or pass sole=Sole(...), or "
                "make it a point contact)"
            ).at("frame")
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


def yaw_rows(sole: Sole, rotation: np.ndarray, mu: float) -> np.ndarray:
    """Yaw-moment rows ``G w ≤ 0`` of a rectangular sole's contact wrench cone.

    Caron, Pham, Nakamura, ICRA 2015, eq. (15)–(16): the wrench cone of four corner forces,
    each in the square friction pyramid ``|f_x|, |f_y| ≤ μ f_z``, bounds the yaw moment about
    the sole centre by ``μ(X+Y) f_z`` minus the moments the tangential forces and the tilting
    moments already use.

    Args:
        sole: The sole rectangle (contact frame, m).
        rotation: Rotation of the contact frame in the world.
        mu: Friction coefficient of the pyramid (the QP passes ``μ cos(π/k)`` for ``k``
            facets, inscribed in Coulomb's cone).

    Returns:
        8 × 6 rows acting on the world-aligned wrench ``[f; τ]`` (N, N·m) at the contact frame
        origin: four for the upper yaw bound, four for the lower one.
    """
    X, Y = 0.5 * np.ptp(sole.x), 0.5 * np.ptp(sole.y)
    rows = []
    for sign in (1.0, -1.0):  # upper bound on τ_z, then lower bound (−τ_z ≤ …)
        for s1, s2 in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            #       f_x     f_y     f_z            τ_x             τ_y             τ_z
            rows.append([s1 * Y, s2 * X, -mu * (X + Y), s1 * sign * mu, s2 * sign * mu, sign])
    return np.array(rows) @ _to_sole_centre(sole, rotation)


def torsion_usage(contact: SurfaceContact, wrench: np.ndarray, rotation: np.ndarray) -> float:
    """Where the yaw moment lies in the range the sole's friction allows (:func:`yaw_rows`
    with μ): 0 in the middle, 1 on a bound, > 1 beyond it, inf when the tangential forces
    and tilting moments alone already leave no range (or the sole is not pressed).
    ``wrench`` is world-aligned at the frame origin (N, N·m)."""
    if contact.sole is None:
        raise CrossWBCError(f"contact {contact.frame} is not bound to a robot")
    fx, fy, fz, tx, ty, tz = _to_sole_centre(contact.sole, rotation) @ wrench
    if abs(fz) <= FORCE_TOL and abs(tz) <= FORCE_TOL:
        return 0.0
    X, Y = 0.5 * np.ptp(contact.sole.x), 0.5 * np.ptp(contact.sole.y)
    mu = contact.friction
    hi = mu * (X + Y) * fz - abs(Y * fx + mu * tx) - abs(X * fy + mu * ty)
    lo = -mu * (X + Y) * fz + abs(Y * fx - mu * tx) + abs(X * fy - mu * ty)
    if hi - lo <= 0.0:
        return float("inf")
    return float(abs(tz - 0.5 * (hi + lo)) / (0.5 * (hi - lo)))


def _to_sole_centre(sole: Sole, rotation: np.ndarray) -> np.ndarray:
    """6×6 map of a world-aligned wrench at the frame origin to the sole-frame wrench at the
    sole's centre."""
    centre = np.array([np.mean(sole.x), np.mean(sole.y), sole.z])
    G = np.zeros((6, 6))
    G[:3, :3] = rotation.T
    G[3:, 3:] = rotation.T
    G[3:, :3] = -_cross_matrix(centre) @ rotation.T
    return G


def _cross_matrix(p: np.ndarray) -> np.ndarray:
    """``[p]×`` with ``[p]× v = p × v``."""
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
