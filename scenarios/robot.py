"""The robot twin: one URDF, the same rigid-body model in pinocchio and in MuJoCo."""

from __future__ import annotations

import functools
import math
import os
import types
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from . import convert
from .builtin import BUILTIN, RobotSpec
from .collision import link_geometry
from .errors import (
    CrossWBCError,
    InvalidInput,
    InvalidParameter,
    RobotFilesNotFound,
    ShapeError,
    UnknownFrame,
    UnknownJoint,
    UnknownPose,
    UnknownRobot,
    is_number,
)
from .feet import Foot, Sole, check_flat
from .inertia import valid_inertias
from .mjcf import FOOT_RADIUS, FootGeoms, ObjectGeoms, Obstacle, build_spec, one_line
from .robot_feet import (
    body_geometry,
    body_link,
    feet_from_geometry,
    feet_from_soles,
    neutral_configuration,
)
from .robot_files import resolve_packages, robots_dir

if TYPE_CHECKING:
    import mujoco


@dataclass
class Robot:
    """A floating-base robot known to both pinocchio and MuJoCo.

    Attributes:
        name: Robot name (``"g1"``, ``"talos"``...).
        urdf_path: The URDF file both models were built from.
        pin_model: pinocchio model with a free-flyer root (armature included).
        mj_model: MuJoCo model (free joint, floor, motors) at the default timestep, compiled
            on first use (MuJoCo is not loaded until then).
        joint_names: Actuated joints, in the order of ``q[7:]``, ``v[6:]``, ``tau`` and
            MuJoCo's ``qpos[7:]`` / ``ctrl``.
        effort_limit: |τ| bounds (N·m), URDF ``effort``.
        q_min, q_max: Joint position limits (rad).
        v_max: Joint velocity limits (rad/s).
        feet: The links that stand on the floor, with their contact frames and soles
            (:class:`scenarios.Foot`).
        soles: Sole rectangles by contact frame name (the feet's soles).
        poses: Named joint configurations (``"stand"``, ``"crouch"``, ``"zero"``...).
        adjusted_inertias: Links whose URDF inertia MuJoCo would refuse, made valid in both
            models (:mod:`scenarios.inertia`).
    """

    name: str
    urdf_path: Path
    urdf_text: str
    base_link: str
    pin_model: pin.Model
    joint_names: tuple[str, ...]
    effort_limit: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    armature: dict[str, float]
    feet: tuple[Foot, ...]
    poses: dict[str, np.ndarray]
    foot_geoms: tuple[FootGeoms, ...]
    adjusted_inertias: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        self._frame_ids = {
            f.name: i for i, f in enumerate(self.pin_model.frames) if f.name != "universe"
        }
        self.soles: dict[str, Sole] = {f.frame: f.sole for f in self.feet if f.sole is not None}

    @functools.cached_property
    def mj_model(self) -> mujoco.MjModel:
        """The MuJoCo twin at the default world settings (compiled on first use)."""
        model = self.make_mujoco()
        mj_joints = tuple(model.joint(i).name for i in range(1, model.njnt))
        if mj_joints != self.joint_names:
            raise CrossWBCError(
                f"{self.urdf_path}: MuJoCo and pinocchio order the joints differently "
                f"({mj_joints[:4]}... vs {self.joint_names[:4]}...)"
            )
        return model

    # -- sizes and names ---------------------------------------------------------------------
    @property
    def nq(self) -> int:
        """Size of the configuration ``q`` (pinocchio: 7 for the free base + n)."""
        return self.pin_model.nq

    @property
    def nv(self) -> int:
        """Size of the velocity ``v`` (6 for the free base + n)."""
        return self.pin_model.nv

    @property
    def n(self) -> int:
        """Number of actuated joints (``nv − 6``)."""
        return len(self.joint_names)

    @property
    def mass(self) -> float:
        """Total mass (kg)."""
        return float(sum(inertia.mass for inertia in self.pin_model.inertias))

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Names of the model's frames (for tasks and contacts)."""
        return tuple(self._frame_ids)

    @property
    def frame_ids(self) -> Mapping[str, int]:
        """``{frame name: pinocchio frame index}`` (read-only)."""
        return types.MappingProxyType(self._frame_ids)

    def has_frame(self, name: str) -> bool:
        """Whether ``name`` is a frame of this robot."""
        return name in self._frame_ids

    def frame_id(self, name: str) -> int:
        """pinocchio frame index of ``name``; raises :class:`UnknownFrame` naming the closest
        frames."""
        try:
            return self._frame_ids[name]
        except KeyError:
            raise UnknownFrame(name, self._frame_ids) from None

    def joint_index(self, name: str) -> int:
        """Index of an actuated joint in ``q[7:]``/``v[6:]``/``tau``."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise UnknownJoint(name, self.joint_names) from None

    # -- MuJoCo --------------------------------------------------------------------------------
    def make_mujoco(
        self,
        *,
        timestep: float = 0.002,
        friction: float = 1.0,
        obstacles: Sequence[Obstacle] = (),
        objects: Sequence[ObjectGeoms] = (),
        contact_spheres: Sequence[tuple[str, tuple[float, float, float]]] = (),
    ) -> mujoco.MjModel:
        """Compile a MuJoCo model of this robot on a floor with the given world settings
        (loads MuJoCo); ``objects`` and ``contact_spheres`` as
        :func:`scenarios.mjcf.build_spec` takes them (:func:`scenarios.sim.scene_geoms`
        makes them)."""
        spec = build_spec(
            self.urdf_text,
            base_link=self.base_link,
            actuated=self.joint_names,
            effort_limits=self.effort_limit,
            armature=self.armature,
            feet=self.foot_geoms,
            timestep=timestep,
            friction=friction,
            obstacles=obstacles,
            objects=objects,
            contact_spheres=contact_spheres,
        )
        try:
            return spec.compile()
        except ValueError as err:
            raise CrossWBCError(
                f"{self.urdf_path}: MuJoCo cannot compile it: {one_line(err)}"
            ) from None

    # -- conventions ---------------------------------------------------------------------------
    def to_pinocchio(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo ``(qpos, qvel)`` → pinocchio ``(q, v)`` (see :mod:`scenarios.convert`)."""
        return convert.mj_to_pin_state(np.asarray(qpos), np.asarray(qvel))

    def to_mujoco(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """pinocchio ``(q, v)`` → MuJoCo ``(qpos, qvel)``."""
        return convert.pin_to_mj_state(np.asarray(q), np.asarray(v))

    def acceleration_to_mujoco(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """pinocchio ``v̇`` → MuJoCo ``qacc``, including the free-joint Ṫ term."""
        return convert.pin_to_mj_acceleration(np.asarray(q), np.asarray(v), np.asarray(a))

    def acceleration_to_pinocchio(
        self, qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray
    ) -> np.ndarray:
        """MuJoCo ``qacc`` → pinocchio ``v̇``, including the free-joint Ṫ term."""
        return convert.mj_to_pin_acceleration(np.asarray(qpos), np.asarray(qvel), np.asarray(qacc))

    # -- poses ---------------------------------------------------------------------------------
    def joint_vector(
        self, values: Mapping[str, float], base: np.ndarray | None = None
    ) -> np.ndarray:
        """A joint vector (n) from ``{joint: value}``, other joints from ``base`` (or zero)."""
        out = np.zeros(self.n) if base is None else self.joints_array(base, "base")
        for name, value in values.items():
            index = self.joint_index(name)
            if not isinstance(value, int | float) or isinstance(value, bool):
                raise InvalidParameter(f"robot {self.name!r}", name, "an angle in rad", value)
            out[index] = float(value)
        return out

    def joints_array(self, joints: object, what: str = "joints") -> np.ndarray:
        """``joints`` as a float vector of the actuated joints (n); raises
        :class:`InvalidInput` (not numbers) or :class:`ShapeError` (another length)."""
        try:
            out = np.array(joints, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInput(
                f"{what} must be {self.n} numbers (rad), got {joints!r:.80}"
            ) from None
        if out.shape != (self.n,):
            raise ShapeError(what, (self.n,), out.shape)
        return out

    def pose(self, name: str = "stand") -> np.ndarray:
        """Joint vector (n, rad) of a named pose; raises :class:`UnknownPose`."""
        try:
            return self.poses[name].copy()
        except KeyError:
            raise UnknownPose(name, self.poses) from None

    def standing_configuration(self, joints: np.ndarray | str = "stand") -> np.ndarray:
        """Full ``q`` (pinocchio) with the given joints, the base upright above the origin and
        placed so that the lowest contact point of the feet (sole corners, point feet) touches
        the floor (z = 0), the feet centred about the origin; raises :class:`CrossWBCError`
        for a robot without feet."""
        qj = self.pose(joints) if isinstance(joints, str) else self.joints_array(joints)
        if not self.feet:
            raise CrossWBCError(
                f"robot {self.name!r} has no feet, so no standing configuration: name them "
                "(load_robot(feet=[...]), [robot] feet) or declare their soles (soles=[...])"
            )
        q = np.concatenate([np.zeros(3), [0.0, 0.0, 0.0, 1.0], qj])
        data = self.pin_model.createData()
        pin.framesForwardKinematics(self.pin_model, data, q)
        lowest = np.inf
        centre = np.zeros(2)
        for foot in self.feet:
            oMf = data.oMf[self.frame_id(foot.frame)]
            pts = (oMf.rotation @ foot.contact_points().T).T + oMf.translation
            lowest = min(lowest, float(pts[:, 2].min()))
            centre += pts[:, :2].mean(axis=0) / len(self.feet)
        q[:2] = -centre
        q[2] = -lowest
        return q

    def links_of(self, frame: str) -> tuple[str, ...]:
        """The links moving with ``frame``: its parent joint's child link first (the
        MuJoCo body that carries the frame once fixed links are merged), then the links
        fixed to it."""
        model = self.pin_model
        joint = model.frames[self.frame_id(frame)].parentJoint
        links = sorted(_links_on(model, [frame]))
        if joint == 1:
            first = self.base_link
        else:
            first = next(
                f.name
                for f in model.frames
                if f.parentJoint == joint
                and f.type == pin.FrameType.BODY
                and model.frames[f.parentFrame].type == pin.FrameType.JOINT
            )
        return (first, *(link for link in links if link != first))

    def foot_of(self, frame: str) -> Foot | None:
        """The foot whose link carries ``frame`` (None: the frame is on no foot)."""
        frames = self.pin_model.frames
        joint = frames[self.frame_id(frame)].parentJoint
        for foot in self.feet:
            if frames[self.frame_id(foot.frame)].parentJoint == joint:
                return foot
        return None


def check_robot(robot: object, what: str) -> Robot:
    """``robot`` if it is a :class:`Robot`; raises :class:`InvalidInput` naming ``what``
    needs one."""
    if not isinstance(robot, Robot):
        raise InvalidInput(
            f"{what} needs a scenarios.Robot (scenarios.load_robot), got {type(robot).__name__}"
        )
    return robot


# ---------------------------------------------------------------------------------------------
def load_robot(
    name: str | None = "g1",
    *,
    urdf: str | Path | None = None,
    base_link: str | None = None,
    feet: Sequence[str] | None = None,
    soles: Sequence[Sole] | None = None,
    standing: str | Mapping[str, float] | None = None,
    srdf: str | Path | None = None,
    armature: Mapping[str, float] | None = None,
    poses: Mapping[str, Mapping[str, float]] | None = None,
) -> Robot:
    """Load a built-in robot (``"g1"`` default, ``"talos"``, ``"talos_full"``) or a URDF.

    A URDF file whose text is a built-in robot's is that robot: its soles, poses and rotor
    armature (the arguments below override them). Any other URDF gets its feet from its
    collision geometry (:mod:`scenarios.feet`: detected, or the links ``feet`` names), and its
    "stand" pose from ``standing`` (default: every joint at zero, clipped into its limits).

    Args:
        name: Built-in robot name; ignored when ``urdf`` is given.
        urdf: Path of a URDF (meshes as ``package://`` URIs or paths, absolute or relative to
            the URDF's folder).
        base_link: The floating base: the URDF's root link (the default; pinocchio's free
            flyer is the root).
        feet: Frames (links) on the feet; their soles come from the collision geometry of the
            link carrying each. Not with ``soles``.
        soles: Sole rectangles (:class:`Sole`, one per foot, in contact frames whose z axis is
            the sole normal). Not with ``feet``.
        standing: The "stand" pose: ``{joint: rad}`` (other joints at zero, clipped into their
            limits) or the name of one of the ``srdf`` file's group states.
        srdf: An SRDF file: its group states become named poses.
        armature: Rotor armature (kg·m²) by joint name, in both the pinocchio and the MuJoCo
            model.
        poses: Extra named poses ``{pose: {joint: rad}}``, other joints from "stand".
    """
    path, raw, spec = _urdf_source(name, urdf)
    if feet is not None and soles is not None:
        raise InvalidInput("load_robot: give feet (soles from their geometry) or soles, not both")
    text, adjusted = valid_inertias(resolve_packages(raw, path))
    model = _build_model(text, path)
    joint_names = tuple(model.names[i] for i in range(2, model.njoints))
    root = _root_link(model, path, base_link)
    arm = _armature(model, joint_names, spec, armature)
    named = _poses(model, joint_names, spec, standing, srdf, poses)

    declared = _check_soles(soles) if soles is not None else None
    if declared is None and feet is None and spec is not None:
        declared = spec.soles
    robot_feet = _feet(model, text, path, declared, _check_names(feet, "feet"), named["stand"])

    idx_q = [model.idx_qs[i] for i in range(2, model.njoints)]
    idx_v = [model.idx_vs[i] for i in range(2, model.njoints)]
    return Robot(
        name=spec.name if spec is not None else path.stem,
        urdf_path=path,
        urdf_text=text,
        base_link=root,
        pin_model=model,
        joint_names=joint_names,
        effort_limit=model.effortLimit[idx_v].copy(),
        q_min=model.lowerPositionLimit[idx_q].copy(),
        q_max=model.upperPositionLimit[idx_q].copy(),
        v_max=model.velocityLimit[idx_v].copy(),
        armature=arm,
        feet=robot_feet,
        poses=named,
        foot_geoms=tuple(_floor_geoms(model, foot) for foot in robot_feet),
        adjusted_inertias=adjusted,
    )


def _urdf_source(name: str | None, urdf: str | Path | None) -> tuple[Path, str, RobotSpec | None]:
    """The URDF to load: its path, its text and the built-in robot it is (None for another
    URDF); a built-in ``name`` when ``urdf`` is None."""
    if urdf is None:
        if name not in BUILTIN:
            raise UnknownRobot(str(name), BUILTIN)
        path = robots_dir() / BUILTIN[name].urdf
        return path, _read_urdf(path), BUILTIN[name]
    if not isinstance(urdf, str | os.PathLike):
        raise InvalidParameter("load_robot", "urdf", "a file path", urdf)
    path = Path(urdf).resolve()
    raw = _read_urdf(path)
    return path, raw, _builtin_with_text(raw)


def _root_link(model: pin.Model, path: Path, base_link: str | None) -> str:
    """The URDF's root link, the floating base; a ``base_link`` given must be it."""
    root = body_link(model, 1)
    if base_link is not None and base_link != root:
        frames = [f.name for f in model.frames if f.name != "universe"]
        if base_link not in frames:
            raise UnknownFrame(base_link, frames).at("base_link")
        raise InvalidParameter(
            f"robot {path.name}",
            "base_link",
            f"the URDF's root link {root!r} (the floating base)",
            base_link,
        )
    return root


def _feet(
    model: pin.Model,
    text: str,
    path: Path,
    soles: Sequence[Sole] | None,
    names: Sequence[str] | None,
    stand: np.ndarray,
) -> tuple[Foot, ...]:
    """The robot's feet: from declared soles, else from the collision geometry (of the links
    carrying the frames ``names``, or detected); every sole level in the "stand" pose."""
    if soles is not None:
        # Only the sole links' spheres matter (scenarios.feet.covers): no other mesh is read.
        on_feet = _links_on(model, [s.frame for s in soles if model.existFrame(s.frame)])
        geometry = body_geometry(model, link_geometry(text, path.parent, on_feet))
        feet = feet_from_soles(model, soles, geometry)
    else:
        geometry = body_geometry(model, link_geometry(text, path.parent))
        standing = np.concatenate([pin.neutral(model)[:7], stand])
        feet = feet_from_geometry(model, geometry, names, standing)
    _check_standing(model, feet, stand)
    return feet


def _build_model(text: str, path: Path) -> pin.Model:
    try:
        model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as err:
        raise CrossWBCError(f"{path}: pinocchio cannot read this URDF ({err})") from err
    for i in range(2, model.njoints):
        if model.joints[i].nq != 1 or model.joints[i].nv != 1:
            raise CrossWBCError(
                f"{path}: joint {model.names[i]!r} is not revolute or prismatic (a continuous "
                "or floating joint below the base); give it limits (type revolute)"
            )
    data = model.createData()
    pin.computeSubtreeMasses(model, data)
    for i in range(2, model.njoints):
        if not data.mass[i] > 0:
            raise CrossWBCError(
                f"{path}: joint {model.names[i]!r} moves no mass (its links have no <inertial>), "
                "so the mass matrix is singular; give its link an inertial or make it fixed"
            )
    return model


@functools.cache
def _builtin_texts() -> dict[str, str]:
    """``{URDF text: built-in robot name}``."""
    return {_read_urdf(robots_dir() / spec.urdf): name for name, spec in BUILTIN.items()}


def _builtin_with_text(text: str) -> RobotSpec | None:
    name = _builtin_texts().get(text)
    return None if name is None else BUILTIN[name]


def _armature(
    model: pin.Model,
    joint_names: Sequence[str],
    spec: RobotSpec | None,
    armature: Mapping[str, float] | None,
) -> dict[str, float]:
    """The built-in robot's armature (joint-name patterns, first match), then ``armature``;
    written into ``model``."""
    arm: dict[str, float] = {}
    for joint in joint_names if spec is not None else ():
        for pattern, value in spec.armature:  # type: ignore[union-attr]
            if pattern in joint:
                arm[joint] = value
                break
    if armature is not None and not isinstance(armature, Mapping):
        raise InvalidParameter("load_robot", "armature", "a mapping {joint: kg m^2}", armature)
    for joint, value in (armature or {}).items():
        if joint not in joint_names:
            raise UnknownJoint(joint, joint_names).at("armature")
        if not is_number(value) or not 0 <= value < math.inf:
            raise InvalidParameter(
                "load_robot", f"armature.{joint}", "a rotor inertia in kg m^2 (>= 0)", value
            )
        arm[joint] = float(value)
    for joint, value in arm.items():
        model.armature[model.idx_vs[model.getJointId(joint)]] = value
    return arm


def _poses(
    model: pin.Model,
    joint_names: Sequence[str],
    spec: RobotSpec | None,
    standing: str | Mapping[str, float] | None,
    srdf: str | Path | None,
    poses: Mapping[str, Mapping[str, float]] | None,
) -> dict[str, np.ndarray]:
    """Named poses: "zero", the SRDF group states, the built-in robot's poses, "stand" (from
    ``standing``, else the built-in's, else the neutral pose), then ``poses``."""
    idx_q = [model.idx_qs[i] for i in range(2, model.njoints)]
    lo, hi = model.lowerPositionLimit[idx_q], model.upperPositionLimit[idx_q]
    neutral = neutral_configuration(model)[7:]
    named = {"zero": np.zeros(len(joint_names))}
    if spec is not None and spec.srdf is not None:
        named.update(_srdf_poses(robots_dir() / spec.srdf, joint_names, neutral))
        if spec.srdf_stand is not None:
            named["stand"] = named[spec.srdf_stand].copy()
    if srdf is not None:
        if not isinstance(srdf, str | os.PathLike):
            raise InvalidParameter("load_robot", "srdf", "a file path", srdf)
        named.update(_srdf_poses(Path(srdf), joint_names, neutral))
    base_pose = named.get("stand", named["zero"])
    for pose_name, values in (spec.poses if spec is not None else {}).items():
        named[pose_name] = _pose_vector(joint_names, values, base_pose, pose_name)
    if isinstance(standing, str):
        if standing not in named:
            raise UnknownPose(standing, named).at("standing")
        named["stand"] = named[standing].copy()
    elif standing is not None:
        named["stand"] = _pose_vector(joint_names, standing, neutral, "standing")
        _check_limits(joint_names, standing, lo, hi, "standing")
    named.setdefault("stand", neutral)
    if poses is not None and not isinstance(poses, Mapping):
        raise InvalidParameter("load_robot", "poses", "a mapping {pose: {joint: rad}}", poses)
    for pose_name, values in (poses or {}).items():
        named[pose_name] = _pose_vector(joint_names, values, named["stand"], f"poses.{pose_name}")
    return named


def _pose_vector(
    joint_names: Sequence[str], values: object, base: np.ndarray, key: str
) -> np.ndarray:
    if not isinstance(values, Mapping):
        raise InvalidParameter("load_robot", key, "a mapping {joint: rad}", values)
    vec = base.copy()
    for joint, value in values.items():
        if joint not in joint_names:
            raise UnknownJoint(joint, joint_names).at(key)
        if not is_number(value) or not math.isfinite(value):
            raise InvalidParameter("load_robot", f"{key}.{joint}", "an angle in rad", value)
        vec[list(joint_names).index(joint)] = value
    return vec


def _check_limits(
    joint_names: Sequence[str],
    values: Mapping[str, float],
    lo: np.ndarray,
    hi: np.ndarray,
    key: str,
) -> None:
    for joint, value in values.items():
        i = list(joint_names).index(joint)
        if not lo[i] <= value <= hi[i]:
            raise InvalidParameter(
                "load_robot",
                f"{key}.{joint}",
                f"an angle within its URDF limits [{lo[i]:.4g}, {hi[i]:.4g}] rad",
                value,
            )


def _check_soles(soles: object) -> tuple[Sole, ...]:
    if not isinstance(soles, Sequence) or isinstance(soles, str) or not soles:
        raise InvalidParameter("load_robot", "soles", "a non-empty list of scenarios.Sole", soles)
    for sole in soles:
        if not isinstance(sole, Sole):
            raise InvalidParameter(
                "load_robot", "soles", "scenarios.Sole(frame, x, y, z) objects", sole
            )
    frames = [s.frame for s in soles]
    repeated = [f for i, f in enumerate(frames) if f in frames[:i]]
    if repeated:
        raise InvalidParameter("load_robot", "soles", "one sole per frame", repeated[0])
    return tuple(soles)


def _check_names(names: object, key: str) -> tuple[str, ...] | None:
    if names is None:
        return None
    if (
        not isinstance(names, Sequence)
        or isinstance(names, str)
        or not names
        or not all(isinstance(n, str) for n in names)
    ):
        raise InvalidParameter("load_robot", key, "a non-empty list of frame names", names)
    repeated = [n for i, n in enumerate(names) if n in names[:i]]
    if repeated:
        raise InvalidParameter("load_robot", key, "each frame listed once", repeated[0])
    return tuple(names)


def _links_on(model: pin.Model, frames: Sequence[str]) -> set[str]:
    """The links carried by the joints that carry ``frames``."""
    joints = {model.frames[model.getFrameId(f)].parentJoint for f in frames}
    return {
        f.name for f in model.frames if f.parentJoint in joints and f.type == pin.FrameType.BODY
    }


def _check_standing(model: pin.Model, feet: Sequence[Foot], stand: np.ndarray) -> None:
    """The "stand" pose keeps every sole level with the base upright."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.concatenate([pin.neutral(model)[:7], stand]))
    for foot in feet:
        try:
            check_flat(foot, data.oMf[model.getFrameId(foot.frame)].rotation, "stand")
        except CrossWBCError as err:
            raise err.at("standing") from None


def _floor_geoms(model: pin.Model, foot: Foot) -> FootGeoms:
    """Where MuJoCo's floor contacts of ``foot`` are: its own spheres, or ``FOOT_RADIUS``
    spheres at the sole corners (the contact point), in the MuJoCo body (= the parent joint's
    frame after fusing)."""
    if foot.own_spheres:
        links = tuple(sorted(_links_on(model, [foot.frame]) - {foot.body}))
        return FootGeoms(body=foot.body, own_spheres=True, links=links)
    frame = model.frames[model.getFrameId(foot.frame)]
    if foot.sole is not None:
        s = foot.sole
        local = Sole(s.frame, s.x, s.y, s.z + FOOT_RADIUS).corners()
    else:
        local = np.array([foot.point]) + [0.0, 0.0, FOOT_RADIUS]
    pts = (frame.placement.rotation @ local.T).T + frame.placement.translation
    return FootGeoms(body=foot.body, add_corners=tuple(tuple(float(c) for c in p) for p in pts))


def _read_urdf(path: Path) -> str:
    try:
        return path.read_text()
    except FileNotFoundError:
        raise RobotFilesNotFound(f"URDF file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise RobotFilesNotFound(f"cannot read the URDF file {path}: {err}") from err


def _srdf_poses(srdf: Path, joint_names: Sequence[str], base: np.ndarray) -> dict[str, np.ndarray]:
    """The group states of an SRDF file as joint vectors (joints they leave out from
    ``base``)."""
    try:
        root = ET.parse(srdf).getroot()
    except FileNotFoundError:
        raise RobotFilesNotFound(f"SRDF file not found: {srdf}") from None
    except (OSError, ET.ParseError) as err:
        raise RobotFilesNotFound(f"cannot read the SRDF file {srdf}: {err}") from err
    out = {}
    for group_state in root.iter("group_state"):
        vec = base.copy()
        for joint in group_state.iter("joint"):
            name = joint.get("name")
            if name in joint_names:
                vec[list(joint_names).index(name)] = float(joint.get("value", "0").split()[0])
        out[group_state.get("name", "")] = vec
    return out


def available_robots() -> tuple[str, ...]:
    """Names of the built-in robots :func:`load_robot` takes."""
    return tuple(BUILTIN)
