"""Building the MuJoCo twin of a URDF robot with ``mujoco.MjSpec``.

The MuJoCo model is compiled from the very URDF text pinocchio reads, so both hold the same
links, joints, masses and inertias. On top of the URDF: a free joint on the base link, visual
geoms kept, a floor plane, one torque motor per actuated joint (``ctrlrange`` = URDF effort
limit), rotor armature, elliptic friction cones. Collisions: the feet with the floor, and
every robot geom (collision and visual meshes, as convex hulls) with the obstacle spheres, and
each world object (:mod:`scenarios.world`) with the links it names (:class:`ObjectGeoms`); the
robot never collides with itself.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .errors import CrossWBCError
from .meshes import mujoco_copy, mujoco_reads

if TYPE_CHECKING:
    import mujoco

FOOT_RADIUS = 0.005  # m, radius of the corner spheres added to soles that lack them
# Foot–floor contacts: a stiff contact (time constant 4 ms = 2 dt at the default step, the
# smallest MuJoCo recommends) so that the simulated feet come close to the rigid contacts the
# controllers assume; MuJoCo's default 20 ms lets the feet sink and rock for tens of steps.
CONTACT_SOLREF = (0.004, 1.0)
# Collision bits: the floor collides with the feet (bit 0), obstacles with every robot geom
# (bit 1). An obstacle's geom has margin 0 and gap OBSTACLE_MARGIN (m): MuJoCo reports robot
# geoms closer than that as inactive contacts (their distance, no force) and pushes only once
# they touch.
FLOOR_BIT, OBSTACLE_BIT = 1, 2
FIRST_OBJECT_BIT = 2  # world object i collides through bit FIRST_OBJECT_BIT + i
OBSTACLE_MARGIN = 0.1
# A free object's contacts: impedance near 1 at any depth, so that friction holds it without
# the slow creep MuJoCo's soft friction has under a steady load (its default solimp starts
# at 0.9: a box held by friction slides down millimetres per second).
HELD_SOLIMP = (0.99, 0.9999, 0.001, 0.5, 2.0)
MUJOCO_COMPILER = (
    '<mujoco><compiler discardvisual="false" strippath="false" fusestatic="true"/></mujoco>'
)


@dataclass(frozen=True)
class FootGeoms:
    """Where a foot's floor contacts are: the body, and either the URDF sphere geoms of its
    links (``own_spheres``; ``links``: the body's link and those fixed to it, which MuJoCo
    merges into it) or spheres to add at ``add_corners`` (body frame, m)."""

    body: str
    add_corners: tuple[tuple[float, float, float], ...] = ()
    own_spheres: bool = False
    links: tuple[str, ...] = ()


@dataclass(frozen=True)
class Obstacle:
    """A sphere driven as a mocap body (``name`` names its body) that collides with the
    robot: it pushes whatever part of the body it touches."""

    name: str
    radius: float
    position: tuple[float, float, float]


@dataclass(frozen=True)
class ObjectGeoms:
    """A world object in the scene (:class:`scenarios.world.WorldObject`: its MuJoCo geom
    ``kind``, ``size`` as MuJoCo's half extents, ``position`` and ``quaternion`` ``[w, x, y,
    z]``) and the robot geoms that collide with it: the floor spheres of the links ``feet``,
    every geom of the links ``bodies``, and the contact spheres (``contact_spheres`` of
    :func:`build_spec`, by index) ``spheres``. ``friction`` is the object's μ (its geom has
    priority: its μ and stiffness are the contact's). ``mass`` (kg) makes it a body of its own
    on a free joint (named ``name``, its geom too) that also collides with the floor;
    ``mocap`` a mocap body (moved by the simulation, as an obstacle's sphere: margin 0, gap
    :data:`OBSTACLE_MARGIN`); neither: a geom of the world body. ``every_geom``: it collides
    with every robot geom (through :data:`OBSTACLE_BIT`) instead of those listed."""

    name: str
    kind: str
    size: tuple[float, float, float]
    position: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]
    friction: float
    feet: tuple[str, ...] = ()
    bodies: tuple[str, ...] = ()
    spheres: tuple[int, ...] = ()
    mass: float | None = None
    mocap: bool = False
    every_geom: bool = False


def inject_mujoco_compiler(urdf_text: str) -> str:
    """Insert the ``<mujoco><compiler .../></mujoco>`` element right after ``<robot ...>``."""
    match = re.search(r"<robot\b[^>]*>", urdf_text)
    if match is None:
        raise ValueError("not a URDF: no <robot> element")
    return urdf_text[: match.end()] + MUJOCO_COMPILER + urdf_text[match.end() :]


def readable_meshes(urdf_text: str) -> tuple[str, dict[str, bytes]]:
    """The URDF with every mesh MuJoCo cannot decode (COLLADA, ASCII STL...) replaced by a
    copy it decodes (:func:`scenarios.meshes.mujoco_copy`), and those copies as MuJoCo
    assets."""
    assets: dict[str, bytes] = {}
    names: dict[str, str] = {}

    def repl(match: re.Match[str]) -> str:
        path = match.group(2)
        if mujoco_reads(path):
            return match.group(0)
        if path not in names:
            suffix, data = mujoco_copy(path)
            names[path] = f"crosswbc_mesh_{len(names)}{suffix}"
            assets[names[path]] = data
        return f"{match.group(1)}{names[path]}{match.group(3)}"

    return re.sub(r'(<mesh\b[^>]*?filename=")([^"]+)(")', repl, urdf_text), assets


def one_line(err: Exception) -> str:
    """A (MuJoCo) error message on one line."""
    return "; ".join(line.strip() for line in str(err).splitlines() if line.strip())


def order_joints_like_pinocchio(urdf_text: str) -> str:
    """Reorder the URDF's ``<joint>`` elements by name.

    pinocchio numbers joints depth-first with the children of a link sorted by joint name
    (urdfdom keeps joints in a name-sorted map); MuJoCo's importer follows document order.
    Sorting the elements makes both traverse the tree identically; :class:`Robot` checks it.
    """
    root = ET.fromstring(urdf_text)
    joints = [j for j in root if j.tag == "joint"]
    for joint in joints:
        root.remove(joint)
    root.extend(sorted(joints, key=lambda j: j.get("name", "")))
    return ET.tostring(root, encoding="unicode")


def build_spec(
    urdf_text: str,
    *,
    base_link: str,
    actuated: Sequence[str],
    effort_limits: np.ndarray,
    armature: Mapping[str, float],
    feet: Sequence[FootGeoms],
    timestep: float = 0.002,
    friction: float = 1.0,
    obstacles: Sequence[Obstacle] = (),
    objects: Sequence[ObjectGeoms] = (),
    contact_spheres: Sequence[tuple[str, tuple[float, float, float]]] = (),
) -> mujoco.MjSpec:
    """The MjSpec of the robot on a floor with the world (:func:`_add_objects`): compile it."""
    import mujoco  # loaded by what builds a MuJoCo model, not by importing scenarios

    text, assets = readable_meshes(order_joints_like_pinocchio(urdf_text))
    try:
        spec = mujoco.MjSpec.from_string(inject_mujoco_compiler(text), assets=assets)
    except ValueError as err:
        raise CrossWBCError(f"MuJoCo cannot read this URDF: {one_line(err)}") from None
    spec.body(base_link).add_freejoint(name="root")
    # URDF-mimic equality constraints would make MuJoCo differ from pinocchio's model, which
    # treats every joint as independent.
    for eq in list(spec.equalities):
        spec.delete(eq)
    spec.option.timestep = timestep
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960

    foot_links = {link for f in feet if f.own_spheres for link in (f.body, *f.links)}
    for geom in spec.geoms:
        geom.contype = 0
        geom.conaffinity = OBSTACLE_BIT
        parent = geom.parent
        if parent.name in foot_links and geom.type == mujoco.mjtGeom.mjGEOM_SPHERE:
            geom.contype = FLOOR_BIT
            geom.friction = [friction, 0.005, 0.0001]
            geom.condim = 3
            geom.solref = list(CONTACT_SOLREF)
    for foot in feet:
        body = spec.body(foot.body)
        for corner in foot.add_corners:
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[FOOT_RADIUS, 0, 0],
                pos=list(corner),
                contype=FLOOR_BIT,
                conaffinity=OBSTACLE_BIT,
                condim=3,
                friction=[friction, 0.005, 0.0001],
                solref=list(CONTACT_SOLREF),
                mass=0.0,
                density=0.0,
                group=3,
                rgba=[0.9, 0.3, 0.1, 1.0],
            )

    _set_joints(spec, armature)

    for name, limit in zip(actuated, effort_limits, strict=True):
        # A URDF effort of 0 (or none) is no limit, as in the controllers.
        limited = bool(np.isfinite(limit) and limit > 0)
        spec.add_actuator(
            name=name,
            target=name,
            trntype=mujoco.mjtTrn.mjTRN_JOINT,
            ctrllimited=limited,
            ctrlrange=[-float(limit), float(limit)] if limited else [0.0, 0.0],
        )

    _add_world(spec, friction, obstacles)
    _add_objects(spec, objects, contact_spheres)
    return spec


def _set_joints(spec: mujoco.MjSpec, armature: Mapping[str, float]) -> None:
    """Rotor armature where given, no joint damping or friction (the controllers' model has
    none)."""
    for joint in spec.joints:
        if joint.name in armature:
            joint.armature = armature[joint.name]
        joint.damping = np.zeros_like(np.atleast_1d(joint.damping))
        joint.frictionloss = 0.0


def contact_sphere_name(i: int) -> str:
    """The MuJoCo geom name of contact sphere ``i``."""
    return f"contact_sphere_{i}"


def _add_objects(
    spec: mujoco.MjSpec,
    objects: Sequence[ObjectGeoms],
    contact_spheres: Sequence[tuple[str, tuple[float, float, float]]],
) -> None:
    """The world objects as geoms of the world body, each colliding with its robot geoms
    through a collision bit of its own; ``contact_spheres`` are ``(body, centre in the body
    frame)`` of the spheres (radius :data:`FOOT_RADIUS`) that stand for the contacts of links
    other than the feet: a point contact's frame origin, a surface contact's rectangle
    corners."""
    import mujoco

    for i, (body_name, centre) in enumerate(contact_spheres):
        spec.body(body_name).add_geom(
            name=contact_sphere_name(i),
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[FOOT_RADIUS, 0, 0],
            pos=list(centre),
            contype=0,
            conaffinity=0,
            condim=3,
            mass=0.0,
            density=0.0,
            group=3,
            rgba=[0.1, 0.6, 0.9, 1.0],
        )

    kinds = {
        "box": mujoco.mjtGeom.mjGEOM_BOX,
        "plane": mujoco.mjtGeom.mjGEOM_PLANE,
        "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    }
    for i, item in enumerate(objects):
        bit = OBSTACLE_BIT if item.every_geom else 1 << (FIRST_OBJECT_BIT + i)
        named = {contact_sphere_name(k) for k in item.spheres}
        for geom in spec.geoms:
            link = geom.parent.name
            if (
                (link in item.feet and geom.contype & FLOOR_BIT)
                or link in item.bodies
                or geom.name in named
            ):
                geom.conaffinity |= bit
        pose = {"pos": list(item.position), "quat": list(item.quaternion)}
        owner = spec.worldbody
        extra: dict = {}
        if item.mass is not None:
            # Added after the robot, its free joint's coordinates follow the robot's in qpos.
            owner = spec.worldbody.add_body(name=item.name, **pose)
            owner.add_freejoint(name=item.name)
            pose = {"mass": item.mass, "solimp": list(HELD_SOLIMP)}
            bit |= FLOOR_BIT  # it lands on the floor when dropped (the feet's bit: not them)
        elif item.mocap:
            owner = spec.worldbody.add_body(name=item.name, mocap=True, **pose)
            pose = {}
            extra = {"margin": 0.0, "gap": OBSTACLE_MARGIN}
        owner.add_geom(
            name=item.name,
            type=kinds[item.kind],
            size=list(item.size),
            **pose,
            **extra,
            contype=bit,
            conaffinity=0,
            condim=3,
            priority=1,
            friction=[item.friction, 0.005, 0.0001],
            solref=list(CONTACT_SOLREF),
            rgba=[0.9, 0.2, 0.2, 0.6] if item.mocap else [0.55, 0.45, 0.35, 1.0],
        )


def _add_world(spec: mujoco.MjSpec, friction: float, obstacles: Sequence[Obstacle]) -> None:
    import mujoco

    spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.25, 0.3, 0.35],
        rgb2=[0.35, 0.4, 0.45],
        width=512,
        height=512,
    )
    spec.add_material(name="grid", texrepeat=[8, 8], reflectance=0.0, textures=["", "grid"])
    world = spec.worldbody
    world.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0, 0, 0.05],
        contype=0,
        conaffinity=FLOOR_BIT,
        condim=3,
        friction=[friction, 0.005, 0.0001],
        solref=list(CONTACT_SOLREF),
        material="grid",
    )
    world.add_light(pos=[0, 0, 3.0], dir=[0, 0, -1], diffuse=[0.8, 0.8, 0.8], castshadow=False)
    for obstacle in obstacles:
        body = world.add_body(name=obstacle.name, mocap=True, pos=list(obstacle.position))
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[obstacle.radius, 0, 0],
            contype=OBSTACLE_BIT,
            conaffinity=0,
            condim=3,
            margin=0.0,
            gap=OBSTACLE_MARGIN,
            rgba=[0.9, 0.2, 0.2, 0.6],
        )
