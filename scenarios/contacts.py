"""Contacts with the environment (dissertation §2.1: the supporting links).

A contact constrains its frame: ``Js q̈ + J̇s v = 0``. Jacobians are those of the contact frame
origin, LOCAL_WORLD_ALIGNED, ``[linear; angular]``; a contact wrench is the ``[force; torque]``
the environment applies to the robot (N, N·m), world-aligned at the frame origin.

A contact is on any frame that touches something in the simulation: a foot on the floor, or
any frame whose link collides with the world object it ``touches``
(:class:`scenarios.world.WorldObject`, its ``collides``). The contact's orientation
(:meth:`Contact.rotation`; its z axis is the normal, into the robot) is the frame's, unless a
point contact has a normal of its own: given in the world (``world_normal``) or the surface
normal of the object it touches. A surface contact's normal is always its rectangle's: the
frame's z (its CoP and yaw rows live in the frame).

A point contact on a *free* object (one with a mass, a box held between two hands) is
*held*: nothing fixed holds the object, so the constraint is stabilized (Baumgarte's, 1972)
toward the frame's position when the stack started (:meth:`Contact.start`, its ``anchor``):
``Js q̈ + J̇s v = −kp (x − x_anchor) − kd ẋ``. Without the servo the object and the frames
on it drift with whatever the model misses, and the world-fixed force goals on it tilt it
further. Both controllers read the reference through :meth:`Contact.drift`.

The support polygon of the ZMP balance (:mod:`scenarios.support`) is the feet's, as the
dissertation's (§3.3.3): :attr:`Contact.on_foot`, set by :meth:`Contact.bind`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from .errors import CrossWBCError, InvalidParameter, UnknownFrame, is_number
from .kinematics import Kinematics
from .robot import Robot, Sole
from .world import FRICTION_EXPECTED, MAX_FRICTION, WorldObject

# A humanoid weighs 0.3-1 kN: a contact kept pressing 10 kN asks ten times the heaviest one's
# weight, which no torque limit provides (the QP only relaxes its unilateral rows).
MAX_MIN_FORCE = 1e4


@dataclass(frozen=True)
class ForceRamp:
    """A bound on a contact's normal force moving linearly from ``begin`` (N) at ``start``
    (s) to ``end`` (N) at ``start + duration``, held after: down to 0 to unload a contact
    before it is removed, up from 0 to load one that was just added."""

    start: float
    duration: float
    begin: float
    end: float

    def bound(self, t: float) -> float:
        """The most normal force (N) the contact may carry at ``t`` (s)."""
        if self.duration <= 0:
            return self.end
        s = min(max((t - self.start) / self.duration, 0.0), 1.0)
        return max(0.0, self.begin + (self.end - self.begin) * s)


@dataclass(frozen=True)
class Contact:
    """Base of contacts. ``friction`` is Coulomb's μ; ``min_force`` the least normal force (N)
    the QP controller keeps (unilaterality margin); ``touches`` the world object the frame
    rests on (None: the floor, for a foot); ``world_normal`` a point contact's normal in the
    world (unit after construction; None: the object's surface normal, else the frame's z).
    ``on_foot`` is set by :meth:`bind`: whether the frame is on one of the robot's feet.
    ``ramp`` (keyword only): a bound on its normal force while it is unloaded before its
    removal or loaded after its addition (:class:`ForceRamp`; hqp bounds the force with it,
    the analytic law has no force bounds)."""

    frame: str
    friction: float = 1.0
    min_force: float = 0.0
    touches: WorldObject | None = None
    world_normal: tuple[float, float, float] | None = None
    on_foot: bool = field(default=True, compare=False)
    ramp: ForceRamp | None = field(default=None, kw_only=True)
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
        if self.touches is not None and not isinstance(self.touches, WorldObject):
            raise InvalidParameter(owner, "object", "a WorldObject", self.touches)
        if self.world_normal is not None:
            n = self.world_normal
            if (
                not isinstance(n, tuple | list | np.ndarray)
                or len(n) != 3
                or not all(is_number(x) and math.isfinite(x) for x in n)
                or not math.hypot(*n) > 1e-9
            ):
                raise InvalidParameter(owner, "normal", "a non-zero vector [x, y, z]", n)
            norm = math.hypot(*n)
            object.__setattr__(self, "world_normal", tuple(float(x) / norm for x in n))

    def bind(self, robot: Robot) -> Contact:
        """Check the frame exists on ``robot`` (raises :class:`UnknownFrame`) and touches
        something in the simulation (raises :class:`CrossWBCError` saying what to add): a
        foot touches the floor, any frame the object it ``touches`` when that object's
        ``collides`` lists a frame of the same link. Returns the contact with
        :attr:`on_foot` set."""
        if not robot.has_frame(self.frame):
            raise UnknownFrame(
                self.frame,
                robot.frame_names,
                f"Frames with a sole on {robot.name}: {', '.join(robot.soles) or 'none'}",
            ).at("frame")
        foot = robot.foot_of(self.frame) is not None
        obj = self.touches
        if obj is None and not foot:
            feet = ", ".join(f.frame for f in robot.feet) or "none"
            raise CrossWBCError(
                f"contact {self.frame!r} is on no foot of {robot.name} (its feet: {feet}) and "
                "touches no world object, so nothing holds it in the simulation; give it the "
                "object it rests on (object = NAME, a [[world.objects]] item whose collides "
                f"lists {self.frame!r}), or load the robot with this foot: "
                "load_robot(..., feet=[...]) ([robot] feet or soles in a file)"
            ).at("frame")
        if obj is not None:
            link = robot.links_of(self.frame)[0]
            frames = obj.collides if obj.collides is not None else [f.frame for f in robot.feet]
            if not any(robot.has_frame(f) and robot.links_of(f)[0] == link for f in frames):
                raise CrossWBCError(
                    f"contact {self.frame!r} rests on world object {obj.name!r}, which does "
                    f"not collide with its link {link!r}: add {self.frame!r} to the object's "
                    f"collides (now: {', '.join(frames) or 'none'})"
                ).at("object")
        return self if self.on_foot == foot else replace(self, on_foot=foot)

    def rotation(self, kin: Kinematics) -> np.ndarray:
        """The contact's orientation in the world (3 × 3; its z axis the normal): the
        frame's (module docstring)."""
        return kin.placement(kin.robot.frame_id(self.frame)).rotation

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        """Js rows of this contact (dim × nv)."""
        raise NotImplementedError

    def drift(self, kin: Kinematics) -> np.ndarray:
        """J̇s v rows (classical, q̈ = 0), minus the reference acceleration of a held contact
        (module docstring): the constraint is ``Js q̈ + drift = 0``."""
        raise NotImplementedError

    def wrench_basis(self, rotation: np.ndarray) -> np.ndarray:
        """``G`` (6 × dim) with the contact wrench ``[f; τ] = G F`` of its force coordinates
        ``F`` (the rows of Js it adds), given the contact's :meth:`rotation`: the identity for a
        surface, ``[I; 0]`` for a point."""
        G = np.zeros((6, self.dim))
        G[: self.dim, : self.dim] = np.eye(self.dim)
        return G

    def start(self, kin: Kinematics) -> Contact:
        """The contact as it starts at the state of ``kin``: itself, or a held one with its
        anchor at the frame's position there (when it has none)."""
        return self

    def unstarted(self) -> Contact:
        """The contact before :meth:`start` (a held one without its anchor)."""
        return self

    def normal(self, kin: Kinematics) -> np.ndarray:
        """Unit contact normal in the world: the z axis of :meth:`rotation`."""
        return self.rotation(kin)[:, 2].copy()


@dataclass(frozen=True)
class SurfaceContact(Contact):
    """A flat sole in full contact: 6D constraint, wrench limited by friction and the sole
    rectangle (centre of pressure inside it). ``sole`` defaults to the robot's sole."""

    sole: Sole | None = None
    kind: ClassVar[str] = "surface"
    dim: ClassVar[int] = 6

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.touches is not None and self.touches.free:
            raise InvalidParameter(
                f"contact {self.frame!r}",
                "kind",
                "a point contact: only those are held on a free object",
                self.kind,
            )
        if self.world_normal is not None:
            raise InvalidParameter(
                f"contact {self.frame!r}",
                "normal",
                "no normal: a surface contact's normal is its rectangle's, the frame's z "
                "(or make it a point contact)",
                list(self.world_normal),
            )

    def bind(self, robot: Robot) -> SurfaceContact:
        bound = super().bind(robot)
        assert isinstance(bound, SurfaceContact)
        if bound.sole is not None:
            return bound
        if self.frame not in robot.soles:
            raise CrossWBCError(
                f"surface contact on {self.frame!r} needs a sole rectangle; frames with soles on "
                f"{robot.name}: {', '.join(robot.soles) or 'none'} (or pass sole=Sole(...), or "
                "make it a point contact)"
            ).at("frame")
        return replace(bound, sole=robot.soles[self.frame])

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
    """A point contact at the frame origin: 3D translational constraint, force in the cone
    about its normal (module docstring: the frame's z unless given).

    On a free object it is held (module docstring): ``kp`` (1/s²) and ``kd`` (1/s) are the
    servo's gains, ``anchor`` the position it holds (world, m; None until :meth:`start`,
    with the damping alone meanwhile). Elsewhere they are unused and ``anchor`` stays None.
    """

    kind: ClassVar[str] = "point"
    dim: ClassVar[int] = 3
    kp: float = 400.0
    kd: float = 40.0
    anchor: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        owner = f"contact {self.frame!r}"
        for key in ("kp", "kd"):
            value = getattr(self, key)
            if not is_number(value) or not 0 <= value < math.inf:
                raise InvalidParameter(owner, key, "a finite gain >= 0", value)
        if self.anchor is not None:
            if not self.held:
                raise InvalidParameter(
                    owner, "anchor", "none: only a contact on a free object is held", self.anchor
                )
            a = self.anchor
            if len(a) != 3 or not all(is_number(x) and math.isfinite(x) for x in a):
                raise InvalidParameter(owner, "anchor", "3 finite numbers (m)", a)
            object.__setattr__(self, "anchor", tuple(float(x) for x in a))

    @property
    def held(self) -> bool:
        """Whether it is on a free object (held by the servo of the module docstring)."""
        return self.touches is not None and self.touches.free

    def start(self, kin: Kinematics) -> PointContact:
        if not self.held or self.anchor is not None:
            return self
        x = kin.placement(kin.robot.frame_id(self.frame)).translation
        return replace(self, anchor=(float(x[0]), float(x[1]), float(x[2])))

    def unstarted(self) -> PointContact:
        return replace(self, anchor=None) if self.held else self

    def rotation(self, kin: Kinematics) -> np.ndarray:
        """The frame's orientation, or :func:`normal_frame` of :attr:`fixed_normal`."""
        n = self.fixed_normal
        return super().rotation(kin) if n is None else normal_frame(n)

    @property
    def fixed_normal(self) -> np.ndarray | None:
        """The normal fixed in the world (``world_normal``, else the surface normal of the
        object touched; None for a sphere or no object: the frame's z)."""
        if self.world_normal is not None:
            return np.array(self.world_normal)
        if self.touches is not None and self.touches.kind != "sphere":
            return self.touches.normal()
        return None

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        return kin.jacobian(kin.robot.frame_id(self.frame))[:3]

    def drift(self, kin: Kinematics) -> np.ndarray:
        fid = kin.robot.frame_id(self.frame)
        if not self.held:
            return kin.drift(fid)[:3]
        servo = self.kd * kin.velocity(fid)[:3]
        if self.anchor is not None:
            servo = servo + self.kp * (kin.placement(fid).translation - np.array(self.anchor))
        return kin.drift(fid)[:3] + servo


@dataclass(frozen=True)
class SlidingContact(PointContact):
    """A point that slides on a surface: only the motion along the normal is constrained,
    ``nᵀ(J q̈ + J̇v) = 0`` with ``J`` the frame origin's linear rows (one row of Js), and the
    force is along the normal, ``f n`` with ``f ≥ min_force`` in the QP (the model has no
    friction: the surface's acts on the robot as a disturbance). It is the contact of hybrid
    force/position control (2.68): the force along Ωf = n nᵀ is a force task's
    (:class:`scenarios.ForceTask` along ``n``), the motion along Ωm = I − n nᵀ a position
    task's. The normal is fixed in the world (``world_normal`` or the object's): a plane the
    point slides on."""

    kind: ClassVar[str] = "sliding"
    dim: ClassVar[int] = 1

    def bind(self, robot: Robot) -> SlidingContact:
        bound = super().bind(robot)
        assert isinstance(bound, SlidingContact)
        if self.fixed_normal is None:
            raise CrossWBCError(
                f"sliding contact {self.frame!r} needs a normal fixed in the world: give it "
                "normal = [x, y, z] or the box or plane it slides on (object = NAME)"
            ).at("normal")
        return bound

    def _n(self) -> np.ndarray:
        return self.fixed_normal  # type: ignore[return-value]  # checked by bind

    def jacobian(self, kin: Kinematics) -> np.ndarray:
        return self._n()[None, :] @ super().jacobian(kin)

    def drift(self, kin: Kinematics) -> np.ndarray:
        return np.array([self._n() @ super().drift(kin)])

    def wrench_basis(self, rotation: np.ndarray) -> np.ndarray:
        """``[n; 0]``: the normal force's wrench (``n`` the rotation's z axis)."""
        G = np.zeros((6, 1))
        G[:3, 0] = rotation[:, 2]
        return G


FORCE_TOL = 1e-6  # N


def normal_frame(normal: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is the unit ``normal``: x is the world x (else y, when the
    normal is nearly along x) made orthogonal to it, y = z × x."""
    z = np.asarray(normal, float)
    seed = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = seed - z * float(z @ seed)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def contact_wrench(contact: Contact, force: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """The 6D wrench ``[f; τ]`` of a contact's force coordinates (its rows of Js):
    :meth:`Contact.wrench_basis` at the contact's ``rotation`` times ``force``."""
    return contact.wrench_basis(rotation) @ force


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
