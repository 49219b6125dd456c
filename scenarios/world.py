"""Objects of the world the robot can touch besides the floor: boxes, planes, spheres.

A :class:`WorldObject` is static (fixed in the world frame) unless it has a ``mass``: it is
then *free* (a box or a sphere on a MuJoCo free joint, of uniform density, falling on the
floor when nothing holds it), starting at its pose. Each object has a pose (position of its
centre, m; orientation as roll, pitch, yaw in rad, ``R = Rz(yaw) Ry(pitch) Rx(roll)``), a
size, a Coulomb friction μ (the world's when not given), and the robot frames whose links
collide with it in the simulation (``collides``; default: the robot's feet, as the floor).

Sizes are full extents (m): a box ``[length x, width y, height z]``, a plane ``[x, y]`` (its
drawn extent: a plane is unbounded for collisions, as MuJoCo's), a sphere ``[diameter]``.

An object's **surface normal** (:meth:`WorldObject.normal`) is its local z axis in the world:
a box's top face, a plane's normal. A contact that takes its normal from an object
(``object = "table"``) takes this one; a box used as a wall is turned so that its z axis faces
the robot. A sphere has no single normal: a contact on a sphere gives its ``normal``.

:func:`parse_world` reads a scenario file's ``[world]`` table (its ``[[world.objects]]``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .errors import InvalidParameter, UnknownFrame, UnknownNameError, is_number
from .toml_table import TableReader, keyed, table_kind

if TYPE_CHECKING:
    from .robot import Robot

OBJECT_KINDS = ("box", "plane", "sphere")
SIZE_LENGTHS = {"box": 3, "plane": 2, "sphere": 1}
SIZE_EXPECTED = {
    "box": "[length, width, height] in m, each > 0",
    "plane": "[length, width] in m, each > 0",
    "sphere": "[diameter] in m, > 0",
}
# Coulomb's μ of real contacts is below 2; above 100 a contact does not slip anyway, and at
# 1e300 MuJoCo's accelerations overflow at the first step.
MAX_FRICTION = 100.0
FRICTION_EXPECTED = f"a number in (0, {MAX_FRICTION:g}] (Coulomb's μ)"
# Collision bits left to world objects: MuJoCo has 32, the floor and the obstacle spheres
# use two (scenarios.mjcf).
MAX_OBJECTS = 30


class UnknownObject(UnknownNameError):
    """A world object name that is not among the scenario's objects."""

    def __init__(self, name: str, valid: Sequence[str]) -> None:
        super().__init__("world object", name, valid)


def _triple(owner: str, key: str, value: object) -> tuple[float, float, float]:
    if (
        not isinstance(value, tuple | list)
        or len(value) != 3
        or not all(is_number(v) and math.isfinite(v) for v in value)
    ):
        raise InvalidParameter(owner, key, "3 finite numbers", value)
    return (float(value[0]), float(value[1]), float(value[2]))


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (the URDF convention)."""
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


@dataclass(frozen=True)
class WorldObject:
    """A static object of the world (module docstring for the conventions).

    Attributes:
        name: Unique among the scenario's objects.
        kind: ``"box"``, ``"plane"`` or ``"sphere"``.
        size: Full extents (m), as many as the kind has (:data:`SIZE_LENGTHS`).
        position: Centre in the world (m).
        orientation: Roll, pitch, yaw (rad).
        friction: Coulomb's μ of its surface; None: the world's.
        collides: Robot frames whose links collide with it (checked against the robot by
            :meth:`frames`); None: the robot's feet.
        mass: Its mass (kg), making it free (a box or a sphere); None: fixed in the world.
            The controllers' model holds only the robot: a free object acts on it through
            the contacts touching it alone.
    """

    name: str
    kind: str
    size: tuple[float, ...]
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction: float | None = None
    collides: tuple[str, ...] | None = None
    mass: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise InvalidParameter("world object", "name", "a name", self.name)
        owner = f"world object {self.name!r}"
        if self.kind not in OBJECT_KINDS:
            raise InvalidParameter(owner, "kind", "one of " + ", ".join(OBJECT_KINDS), self.kind)
        n = SIZE_LENGTHS[self.kind]
        size = self.size
        if (
            not isinstance(size, tuple | list)
            or len(size) != n
            or not all(is_number(v) and math.isfinite(v) and v > 0 for v in size)
        ):
            raise InvalidParameter(owner, "size", SIZE_EXPECTED[self.kind], size)
        object.__setattr__(self, "size", tuple(float(v) for v in size))
        object.__setattr__(self, "position", _triple(owner, "position", self.position))
        object.__setattr__(self, "orientation", _triple(owner, "orientation", self.orientation))
        if self.friction is not None and (
            not is_number(self.friction) or not 0 < self.friction <= MAX_FRICTION
        ):
            raise InvalidParameter(owner, "friction", FRICTION_EXPECTED, self.friction)
        if self.collides is not None:
            frames = self.collides
            if (
                not isinstance(frames, tuple | list)
                or not frames
                or not all(isinstance(f, str) and f for f in frames)
            ):
                raise InvalidParameter(owner, "collides", "a non-empty list of frames", frames)
            object.__setattr__(self, "collides", tuple(frames))
        if self.mass is not None:
            if self.kind == "plane":
                raise InvalidParameter(owner, "mass", "no mass: a plane is fixed", self.mass)
            if not is_number(self.mass) or not 0 < self.mass < math.inf:
                raise InvalidParameter(owner, "mass", "a finite mass > 0 (kg)", self.mass)
            object.__setattr__(self, "mass", float(self.mass))

    @property
    def free(self) -> bool:
        """Whether it moves (has a mass) rather than being fixed in the world."""
        return self.mass is not None

    @property
    def rotation(self) -> np.ndarray:
        """The object's orientation in the world (3 × 3)."""
        return rpy_matrix(*self.orientation)

    def normal(self) -> np.ndarray:
        """The unit surface normal in the world (its local z: a box's top, a plane's normal);
        raises :class:`InvalidParameter` for a sphere."""
        if self.kind == "sphere":
            raise InvalidParameter(
                f"world object {self.name!r}",
                "kind",
                "a box or a plane (a sphere has no single normal: give the contact a normal)",
                self.kind,
            )
        return self.rotation[:, 2].copy()

    def bind(self, robot: Robot) -> None:
        """Check every frame of ``collides`` is one of ``robot``'s (raises
        :class:`UnknownFrame` at key ``collides``)."""
        for frame in self.collides or ():
            if not robot.has_frame(frame):
                raise UnknownFrame(frame, robot.frame_names).at("collides")

    def mujoco_size(self) -> list[float]:
        """MuJoCo's geom size: half extents (a plane's third is the grid spacing)."""
        if self.kind == "sphere":
            return [0.5 * self.size[0], 0.0, 0.0]
        if self.kind == "plane":
            return [0.5 * self.size[0], 0.5 * self.size[1], 0.05]
        return [0.5 * s for s in self.size]

    def quaternion(self) -> list[float]:
        """The orientation as MuJoCo's quaternion ``[w, x, y, z]``."""
        import pinocchio as pin

        q = pin.Quaternion(self.rotation)
        return [float(q.w), float(q.x), float(q.y), float(q.z)]


def find_object(objects: Sequence[WorldObject], name: str) -> WorldObject:
    """The object named ``name``; raises :class:`UnknownObject` listing the closest."""
    for obj in objects:
        if obj.name == name:
            return obj
    raise UnknownObject(name, [o.name for o in objects])


def check_objects(objects: Sequence[WorldObject]) -> tuple[WorldObject, ...]:
    """``objects`` as a tuple; raises :class:`InvalidParameter` for a repeated name or more
    than :data:`MAX_OBJECTS`."""
    out = tuple(objects)
    names = [o.name for o in out]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise InvalidParameter(f"world object {name!r}", "name", "a name used once", name)
    if len(out) > MAX_OBJECTS:
        raise InvalidParameter("world", "objects", f"at most {MAX_OBJECTS} objects", len(out))
    return out


def parse_world(file: str, raw: object) -> tuple[float, tuple[WorldObject, ...]]:
    """A scenario file's ``[world]`` table: its friction and its objects
    (``[[world.objects]]``), errors at their dotted keys (:mod:`scenarios.toml_table`)."""
    world = TableReader(file, raw, "world", {"friction", "objects"})
    friction = world.number("friction", 1.0)
    if not 0 < friction <= MAX_FRICTION:
        raise world.fail("friction", FRICTION_EXPECTED, friction)
    return friction, _parse_objects(file, world.get("objects", list, "an array of tables", []))


_OBJECT_KEYS = {"name", "kind", "size", "position", "orientation", "friction", "collides", "mass"}


def _parse_objects(file: str, raw: list) -> tuple[WorldObject, ...]:
    objects: list[WorldObject] = []
    for i, item in enumerate(raw):
        prefix = f"world.objects[{i}]"
        kind = table_kind(file, prefix, item, {k: None for k in OBJECT_KINDS})
        r = TableReader(file, item, prefix, _OBJECT_KEYS)
        name = r.get("name", str, "a name")
        if name in [o.name for o in objects]:
            raise r.fail("name", "a name no other world object has", name)
        with r.keyed():
            objects.append(
                WorldObject(
                    name,
                    kind,
                    r.vector("size", SIZE_LENGTHS[kind]),
                    position=r.vector("position", 3, (0.0, 0.0, 0.0)),
                    orientation=r.vector("orientation", 3, (0.0, 0.0, 0.0)),
                    friction=r.number("friction", None),
                    collides=r.names("collides", None, what="robot frames"),
                    mass=r.number("mass", None),
                )
            )
    with keyed(file, "world"):
        return check_objects(objects)
