"""The robot twin: one URDF, the same rigid-body model in pinocchio and in MuJoCo."""

from __future__ import annotations

import functools
import types
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from . import convert
from .builtin import BUILTIN, RobotSpec, SoleSpec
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
)
from .mjcf import FOOT_RADIUS, FootGeoms, Obstacle, build_spec
from .robot_files import resolve_packages, robots_dir

if TYPE_CHECKING:
    import mujoco


@dataclass(frozen=True)
class Sole:
    """A flat sole rectangle in its contact frame (metres).

    The frame's local z axis is the sole normal; the sole plane is at height ``z`` in the
    frame; ``x`` and ``y`` are (min, max) extents in that plane.
    """

    frame: str
    x: tuple[float, float]
    y: tuple[float, float]
    z: float

    def scaled(self, scale: float) -> Sole:
        """The rectangle scaled by ``scale`` about its centre (same frame and plane)."""

        def shrink(lo: float, hi: float) -> tuple[float, float]:
            c, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * scale
            return c - half, c + half

        return Sole(self.frame, shrink(*self.x), shrink(*self.y), self.z)

    def corners(self) -> np.ndarray:
        """The four corners (4×3, contact-frame coordinates, m), counter-clockwise."""
        (x0, x1), (y0, y1) = self.x, self.y
        return np.array([[x0, y0, self.z], [x1, y0, self.z], [x1, y1, self.z], [x0, y1, self.z]])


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
        soles: Sole rectangles by contact frame name.
        poses: Named joint configurations (``"stand"``, ``"crouch"``, ``"zero"``).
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
    soles: dict[str, Sole]
    poses: dict[str, np.ndarray]
    foot_geoms: tuple[FootGeoms, ...]

    def __post_init__(self) -> None:
        self._frame_ids = {
            f.name: i for i, f in enumerate(self.pin_model.frames) if f.name != "universe"
        }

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
    ) -> mujoco.MjModel:
        """Compile a MuJoCo model of this robot on a floor with the given world settings
        (loads MuJoCo)."""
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
        )
        return spec.compile()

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
        placed so that the lowest sole corner touches the floor (z = 0)."""
        qj = self.pose(joints) if isinstance(joints, str) else self.joints_array(joints)
        q = np.concatenate([np.zeros(3), [0.0, 0.0, 0.0, 1.0], qj])
        data = self.pin_model.createData()
        pin.framesForwardKinematics(self.pin_model, data, q)
        lowest = np.inf
        centre = np.zeros(2)
        for sole in self.soles.values():
            oMf = data.oMf[self.frame_id(sole.frame)]
            pts = (oMf.rotation @ sole.corners().T).T + oMf.translation
            lowest = min(lowest, float(pts[:, 2].min()))
            centre += pts[:, :2].mean(axis=0) / len(self.soles)
        if not np.isfinite(lowest):
            lowest = 0.0
        q[:2] = -centre
        q[2] = -lowest
        return q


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
    soles: Sequence[SoleSpec] = (),
    armature: Mapping[str, float] | None = None,
    poses: Mapping[str, Mapping[str, float]] | None = None,
) -> Robot:
    """Load a built-in robot (``"g1"`` default, ``"talos"``, ``"talos_full"``) or a URDF.

    Args:
        name: Built-in robot name; ignored when ``urdf`` is given.
        urdf: Path of a user URDF (meshes as ``package://`` or paths relative to it).
        base_link: The floating base link of a user URDF (required with ``urdf``).
        soles: Sole rectangles of a user robot (contact frames), optional.
        armature: Rotor armature (kg·m²) by joint name for a user robot.
        poses: Extra named poses ``{pose: {joint: rad}}``.
    """
    if urdf is not None:
        if base_link is None:
            raise CrossWBCError("load_robot(urdf=...) needs base_link=NAME (the floating base)")
        spec = RobotSpec(
            name=Path(urdf).stem,
            urdf=str(Path(urdf).resolve()),
            base_link=base_link,
            soles=tuple(soles),
        )
        path = Path(urdf).resolve()
        arm = dict(armature or {})
    else:
        if name not in BUILTIN:
            raise UnknownRobot(str(name), BUILTIN)
        spec = BUILTIN[name]
        path = robots_dir() / spec.urdf
        arm = {}
    text = resolve_packages(_read_urdf(path), path)
    try:
        model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as err:
        raise CrossWBCError(f"{path}: pinocchio cannot read this URDF ({err})") from err
    joint_names = tuple(model.names[i] for i in range(2, model.njoints))
    if any(model.joints[i].nv != 1 for i in range(2, model.njoints)):
        raise CrossWBCError(f"{path}: only revolute/prismatic joints are supported below the base")
    if urdf is None:
        for joint in joint_names:
            for pattern, value in spec.armature:
                if pattern in joint:
                    arm[joint] = value
                    break
    for joint, value in arm.items():
        if joint not in joint_names:
            raise UnknownJoint(joint, joint_names)
        model.armature[model.idx_vs[model.getJointId(joint)]] = value
    idx_q = [model.idx_qs[i] for i in range(2, model.njoints)]
    idx_v = [model.idx_vs[i] for i in range(2, model.njoints)]
    named = {"zero": np.zeros(len(joint_names))}
    if spec.srdf is not None and spec.srdf_stand is not None:
        named["stand"] = _srdf_pose(robots_dir() / spec.srdf, spec.srdf_stand, joint_names)
    base_pose = named.get("stand", named["zero"])
    for pose_name, values in {**spec.poses, **(poses or {})}.items():
        vec = base_pose.copy()
        for joint, value in values.items():
            if joint not in joint_names:
                raise UnknownJoint(joint, joint_names)
            vec[joint_names.index(joint)] = value
        named[pose_name] = vec
    named.setdefault("stand", named["zero"])

    frame_names = {f.name for f in model.frames}
    if spec.base_link not in frame_names:
        raise UnknownFrame(spec.base_link, frame_names).at("base_link")
    sole_objs: dict[str, Sole] = {}
    feet: list[FootGeoms] = []
    for s in spec.soles:
        if s.frame not in frame_names:
            raise UnknownFrame(s.frame, frame_names)
        sole_objs[s.frame] = Sole(s.frame, s.x, s.y, s.z)
        corners: tuple[tuple[float, float, float], ...] = ()
        if s.add_spheres:
            frame = model.frames[model.getFrameId(s.frame)]
            # Corner spheres in the MuJoCo body (= the parent joint's frame after fusing).
            local = Sole(s.frame, s.x, s.y, s.z + FOOT_RADIUS).corners()
            pts = (frame.placement.rotation @ local.T).T + frame.placement.translation
            corners = tuple(tuple(float(c) for c in p) for p in pts)
        feet.append(FootGeoms(body=s.body, add_corners=corners))

    return Robot(
        name=spec.name,
        urdf_path=path,
        urdf_text=text,
        base_link=spec.base_link,
        pin_model=model,
        joint_names=joint_names,
        effort_limit=model.effortLimit[idx_v].copy(),
        q_min=model.lowerPositionLimit[idx_q].copy(),
        q_max=model.upperPositionLimit[idx_q].copy(),
        v_max=model.velocityLimit[idx_v].copy(),
        armature=arm,
        soles=sole_objs,
        poses=named,
        foot_geoms=tuple(feet),
    )


def _read_urdf(path: Path) -> str:
    try:
        return path.read_text()
    except FileNotFoundError:
        raise RobotFilesNotFound(f"URDF file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as err:
        raise RobotFilesNotFound(f"cannot read the URDF file {path}: {err}") from err


def _srdf_pose(srdf: Path, state: str, joint_names: Sequence[str]) -> np.ndarray:
    out = np.zeros(len(joint_names))
    root = ET.parse(srdf).getroot()
    for group_state in root.iter("group_state"):
        if group_state.get("name") != state:
            continue
        for joint in group_state.iter("joint"):
            name = joint.get("name")
            if name in joint_names:
                out[list(joint_names).index(name)] = float(joint.get("value", "0").split()[0])
        return out
    raise UnknownPose(state, [g.get("name", "") for g in root.iter("group_state")])


def available_robots() -> tuple[str, ...]:
    """Names of the built-in robots :func:`load_robot` takes."""
    return tuple(BUILTIN)
