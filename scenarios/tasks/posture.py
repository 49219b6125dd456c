"""Posture tasks: listed joints toward a pose (:class:`PostureTask`) or toward a pose chosen
while running (:class:`SwitchingPostureTask`, :class:`PoseSwitch`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput, InvalidParameter, UnknownJoint, UnknownPose, is_number
from ..goals import Bound, Target, Trajectory
from ..kinematics import Kinematics
from ..policies import Gains
from ..robot import Robot
from ..validation import AXES, check_names, joint_indices, joint_unit_blocks
from .base import Task, TaskTerm


class _JointSubsetTask(Task):
    joint_space = True

    def __init__(
        self,
        name: str,
        *,
        joints: Sequence[str] | None = None,
        priority: int = 1,
        gains: Gains | None = None,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
        bound: Bound | None = None,
    ) -> None:
        self.joints = None if joints is None else check_names(f"task {name!r}", "joints", joints)
        self._idx = np.zeros(0, dtype=int)
        self._selection: np.ndarray | None = None
        self._blocks: tuple[int, ...] = ()
        super().__init__(
            name,
            priority=priority,
            gains=gains,
            target=target,
            trajectory=trajectory,
            weight=weight,
            bound=bound,
        )

    def bind(self, robot: Robot) -> None:
        self._idx = joint_indices(robot, self.joints, "joints")
        self._blocks = joint_unit_blocks(robot, self._idx)
        self._robot = robot
        super().bind(robot)

    @property
    def joint_indices(self) -> np.ndarray:
        """Indices of the task's joints in the actuated vector (``q[7:]``, ``v[6:]``)."""
        return self._idx

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The task's joints, in its row order (after :meth:`bind`)."""
        if self._robot is None:
            raise InvalidInput(f"task {self.name}: joints unknown before bind(robot)")
        return tuple(self._robot.joint_names[i] for i in self._idx)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return self.joint_names

    @property
    def dim(self) -> int:
        if self._robot is None:
            raise InvalidInput(f"task {self.name}: dimension unknown before bind(robot)")
        return len(self._idx)

    @property
    def unit_blocks(self) -> tuple[int, ...]:
        if self._robot is None:
            raise InvalidInput(f"task {self.name}: joints unknown before bind(robot)")
        return self._blocks

    def _coordinates(self, kin):
        idx = self._idx
        if self._selection is None or self._selection.shape != (len(idx), kin.model.nv):
            J = np.zeros((len(idx), kin.model.nv))
            J[np.arange(len(idx)), 6 + idx] = 1.0
            J.setflags(write=False)  # shared across steps: a constant selection matrix
            self._selection = J
        return self._selection, np.zeros(len(idx)), kin.q[7 + idx].copy()


class PostureTask(_JointSubsetTask):
    """Joint positions toward a pose (rad), pose imitation (eq. 4.16).

    Args:
        joints: The joints controlled (all actuated joints by default), in this order.
        pose: A named pose of the robot (``"stand"``...) or ``{joint: rad}``; missing joints
            keep their start value. Ignored when ``target`` is given.
        target, trajectory, bound: Joint angles in the order of ``joints`` (rad).
        priority, gains, weight: As :class:`Task` (``kp`` default 100 s⁻²).
    """

    kind = "posture"
    accepts_bound = True

    def __init__(
        self,
        name: str,
        *,
        joints: Sequence[str] | None = None,
        pose: str | Mapping[str, float] | None = None,
        priority: int = 1,
        gains: Gains | None = None,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
        bound: Bound | None = None,
    ) -> None:
        owner = f"task {name!r}"
        if isinstance(pose, Mapping):
            if not all(isinstance(j, str) and is_number(v) for j, v in pose.items()):
                raise InvalidParameter(owner, "pose", "a table { joint = rad }", pose)
            pose = {j: float(v) for j, v in pose.items()}
            bad = [j for j, v in pose.items() if not math.isfinite(v)]
            if bad:
                raise InvalidParameter(
                    owner, f"pose.{bad[0]}", "a finite angle (rad)", pose[bad[0]]
                )
        elif pose is not None and not isinstance(pose, str):
            raise InvalidParameter(owner, "pose", "a pose name or { joint = rad }", pose)
        if pose is not None and bound is not None and self.accepts_bound:
            raise InvalidParameter(owner, "bound", "alone: a bound task has no pose", pose)
        self.pose = pose
        super().__init__(
            name,
            joints=joints,
            priority=priority,
            gains=gains,
            target=target,
            trajectory=trajectory,
            weight=weight,
            bound=bound,
        )

    def bind(self, robot: Robot) -> None:
        super().bind(robot)
        if isinstance(self.pose, str) and self.pose not in robot.poses:
            raise UnknownPose(self.pose, robot.poses).at("pose")
        if isinstance(self.pose, Mapping):
            names = self.joints if self.joints is not None else robot.joint_names
            for joint in self.pose:
                if joint not in names:
                    raise UnknownJoint(joint, names).at(f"pose.{joint}")

    def _anchor_from(self, kin):
        if self.target is not None or self.pose is None:
            return super()._anchor_from(kin)
        robot = kin.robot
        if isinstance(self.pose, str):
            return robot.pose(self.pose)[self._idx]
        start = kin.q[7 + self._idx].copy()
        names = self.joints if self.joints is not None else robot.joint_names
        for joint, value in self.pose.items():
            start[list(names).index(joint)] = value
        return start


@dataclass(frozen=True)
class PoseSwitch:
    """A declarative pose-switching rule (4.41–4.43): the ``below`` pose while a frame's
    world coordinate ``axis`` is under ``threshold`` (m), the ``above`` pose otherwise. Once
    a pose is chosen, the coordinate must cross the threshold by ``hysteresis`` (m) to switch
    back (no chattering about the threshold).

    E.g. the thesis's fig. 4.8: the upright pose for reaching above 0.5 m, the crouching pose
    below: ``PoseSwitch("right_rubber_hand", 0.5, below="crouch", above="stand")``.
    """

    frame: str
    threshold: float
    below: str
    above: str
    axis: str = "z"
    hysteresis: float = 0.0

    def __post_init__(self) -> None:
        if self.axis not in AXES:
            raise InvalidInput(f"pose switch: axis must be x, y or z, got {self.axis!r}")
        if not (np.isfinite(self.threshold) and np.isfinite(self.hysteresis)):
            raise InvalidInput("pose switch: threshold and hysteresis must be finite")
        if self.hysteresis < 0:
            raise InvalidInput(f"pose switch: hysteresis must be >= 0, got {self.hysteresis}")

    @property
    def poses(self) -> tuple[str, str]:
        """The two pose names, ``(above, below)``."""
        return self.above, self.below

    def choose(self, kin: Kinematics, current: str | None) -> str:
        """The pose for the state of ``kin``, given the pose chosen last (None at start)."""
        x = float(kin.placement(kin.robot.frame_id(self.frame)).translation[AXES[self.axis]])
        if current == self.below:
            return self.above if x > self.threshold + self.hysteresis else self.below
        if current == self.above:
            return self.below if x < self.threshold - self.hysteresis else self.above
        return self.below if x < self.threshold else self.above


class SwitchingPostureTask(PostureTask):
    """Pose imitation with switching between reference poses (4.41–4.43).

    The potential is V_pose_i = ‖q − q_pose_i‖² (4.41, 4.42) for the pose selected at each
    evaluation by ``rule``: a declarative :class:`PoseSwitch` (scenario files), or any
    callable ``rule(kin) -> pose name``. Poses are the robot's named poses (``robot.poses``)
    over the task's joints (rad). :attr:`active_pose` is the pose followed at the last
    evaluation; the recorded ``x_des`` is that pose.

    Args:
        name: Task name.
        rule: A :class:`PoseSwitch` or a callable choosing the pose from the kinematics.
        poses: The candidate poses; by default those of the :class:`PoseSwitch`
            (above first). The first is the pose before the first evaluation.
        joints: The joints controlled (all actuated joints by default), in this order.
        target, trajectory: Joint angles (rad) as :class:`PostureTask`'s.
        priority, gains, weight: As :class:`Task`. ``bound`` is refused.
    """

    kind = "switching_posture"
    accepts_bound = False

    def __init__(
        self,
        name: str,
        *,
        rule: PoseSwitch | Callable[[Kinematics], str],
        poses: Sequence[str] | None = None,
        joints: Sequence[str] | None = None,
        priority: int = 1,
        gains: Gains | None = None,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
        bound: Bound | None = None,
    ) -> None:
        if poses is None:
            if not isinstance(rule, PoseSwitch):
                raise InvalidInput(f"task {name}: a rule callable needs the candidate poses")
            poses = rule.poses
        if not poses:
            raise InvalidInput(f"task {name}: needs at least one pose")
        if isinstance(rule, PoseSwitch) and not set(rule.poses) <= set(poses):
            raise InvalidInput(f"task {name}: the rule's poses {rule.poses} are not in {poses}")
        self.poses = tuple(poses)
        self.rule = rule
        self.active_pose = self.poses[0]
        self._chosen: str | None = None
        self._pose_vectors: dict[str, np.ndarray] = {}
        super().__init__(
            name,
            joints=joints,
            pose=self.poses[0],
            priority=priority,
            gains=gains,
            target=target,
            trajectory=trajectory,
            weight=weight,
            bound=bound,
        )

    def bind(self, robot: Robot) -> None:
        super().bind(robot)
        if isinstance(self.rule, PoseSwitch):
            robot.frame_id(self.rule.frame)
        self._pose_vectors = {p: robot.pose(p)[self.joint_indices] for p in self.poses}

    def start(self, kin: Kinematics, t: float = 0.0) -> None:
        """Forget the last choice: the rule decides afresh (without hysteresis)."""
        super().start(kin, t)
        self._chosen = None

    def evaluate(self, kin: Kinematics, t: float) -> TaskTerm:
        if isinstance(self.rule, PoseSwitch):
            choice = self.rule.choose(kin, self._chosen)
        else:
            choice = self.rule(kin)
        if choice not in self._pose_vectors:
            raise InvalidInput(
                f"task {self.name}: rule chose pose {choice!r}; candidates: {', '.join(self.poses)}"
            )
        self._chosen = self.active_pose = choice
        self._anchor = self._pose_vectors[choice]
        return super().evaluate(kin, t)
