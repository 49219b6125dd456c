"""Frame tasks: the position, orientation, pose and gaze of a robot frame, in ``[linear;
angular]`` world-aligned coordinates at the frame origin (m, rad)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import InvalidInput, InvalidParameter, UnknownFrame
from ..goals import Bound, Target, Trajectory
from ..policies import Gains
from ..robot import Robot
from ..validation import AXES, check_axes
from .base import Task, TaskTerm


class FrameTask(Task):
    """Base of the tasks on one robot frame (position, orientation, pose, gaze).

    Args:
        frame: The robot frame (a pinocchio frame name of the robot).
        priority, gains, target, trajectory, weight, bound: As :class:`Task`, in the
            kind's coordinates.
    """

    def __init__(
        self,
        name: str,
        *,
        frame: str,
        priority: int = 1,
        gains: Gains | None = None,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
        bound: Bound | None = None,
    ) -> None:
        if not isinstance(frame, str) or not frame:
            raise InvalidParameter(f"task {name!r}", "frame", "a frame name", frame)
        self.frame = frame
        self._fid = -1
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
        try:
            self._fid = robot.frame_id(self.frame)
        except UnknownFrame as err:
            raise err.at("frame") from None
        super().bind(robot)

    @property
    def frame_id(self) -> int:
        """pinocchio index of the task's frame (after :meth:`bind`)."""
        if self._fid < 0:
            raise InvalidInput(f"task {self.name}: frame index unknown before bind(robot)")
        return self._fid


class PositionTask(FrameTask):
    """Frame origin position along ``axes``, world frame (m).

    Args:
        frame: The robot frame whose origin is controlled.
        axes: The controlled world axes, a subset of "xyz" (rows in x, y, z order): e.g. the
            motion directions Ωm of a hand that slides on a wall (2.68).
        target, trajectory, bound: Origin coordinates on those axes (m, world).
        priority, gains, weight: As :class:`Task` (``kp`` default 100 s⁻²).
    """

    kind = "position"
    accepts_bound = True

    def __init__(
        self,
        name: str,
        *,
        frame: str,
        axes: str = "xyz",
        priority: int = 1,
        gains: Gains | None = None,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
        bound: Bound | None = None,
    ) -> None:
        self.axes = check_axes(name, axes)
        self._rows = [AXES[a] for a in self.axes]
        super().__init__(
            name,
            frame=frame,
            priority=priority,
            gains=gains,
            target=target,
            trajectory=trajectory,
            weight=weight,
            bound=bound,
        )

    @property
    def dim(self) -> int:
        return len(self.axes)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(self.axes)

    def _coordinates(self, kin):
        r = self._rows
        if len(r) == 3:
            return (
                kin.jacobian(self._fid)[:3],
                kin.drift(self._fid)[:3],
                kin.placement(self._fid).translation.copy(),
            )
        return (
            kin.jacobian(self._fid)[r],
            kin.drift(self._fid)[r],
            kin.placement(self._fid).translation[r].copy(),
        )


class OrientationTask(FrameTask):
    """Frame orientation; error ``log3(R_des Rᵀ)`` (rad, world frame); angular rows of J.

    Relative targets and trajectories are rotation vectors applied in the world frame:
    ``R_des(t) = exp(offset(t)) exp(relative) R_start``.

    Args:
        frame: The robot frame whose orientation is controlled.
        target, trajectory: Rotation vectors (rad, world); an absolute target is the frame's
            orientation ``exp(target)``.
        priority, gains, weight: As :class:`Task`. ``bound`` is refused.
    """

    kind = "orientation"

    @property
    def dim(self) -> int:
        return 3

    def _rotation(self, kin) -> np.ndarray:
        return kin.placement(self._fid).rotation

    def _coordinates(self, kin):
        return kin.jacobian(self._fid)[3:], kin.drift(self._fid)[3:], self._rotation(kin).copy()

    def _anchor_from(self, kin):
        R = self._rotation(kin).copy()
        if self.target is None:
            return R
        if self.target.absolute is not None:
            return pin.exp3(self.target.values)
        return pin.exp3(self.target.values) @ R

    def _desired(self, offset):
        if self._anchor is None:
            raise InvalidInput(f"task {self.name} was evaluated before start()")
        if self.trajectory is None:  # offset 0: exp3(0) = I
            return self._anchor.copy()
        return pin.exp3(offset) @ self._anchor

    def _error(self, x, x_des):
        return pin.log3(x_des @ x.T)

    def _display(self, x):
        return pin.log3(x)


class PoseTask(FrameTask):
    """Frame position and orientation (6D, ``[linear; angular]``, world-aligned).

    Args:
        frame: The robot frame controlled.
        target, trajectory: ``[x, y, z, rx, ry, rz]``: the origin (m, world) and a rotation
            vector (rad, world) as :class:`OrientationTask`'s.
        priority, gains, weight: As :class:`Task`. ``bound`` is refused.
    """

    kind = "pose"

    @property
    def dim(self) -> int:
        return 6

    @property
    def unit_blocks(self) -> tuple[int, ...]:
        return (3, 3)

    def _coordinates(self, kin):
        M = kin.placement(self._fid)
        return (
            kin.jacobian(self._fid),
            kin.drift(self._fid),
            (M.translation.copy(), M.rotation.copy()),
        )

    def _anchor_from(self, kin):
        p, R = self._coordinates(kin)[2]
        if self.target is None:
            return p, R
        t = self.target.values
        if self.target.absolute is not None:
            return t[:3].copy(), pin.exp3(t[3:])
        return p + t[:3], pin.exp3(t[3:]) @ R

    def _desired(self, offset):
        if self._anchor is None:
            raise InvalidInput(f"task {self.name} was evaluated before start()")
        p, R = self._anchor
        return p + offset[:3], pin.exp3(offset[3:]) @ R

    def _error(self, x, x_des):
        return np.concatenate([x_des[0] - x[0], pin.log3(x_des[1] @ x[1].T)])

    def _display(self, x):
        return np.concatenate([x[0], pin.log3(x[1])])

    def evaluate(self, kin, t):
        term = super().evaluate(kin, t)
        p, R = term.x_des
        return TaskTerm(
            term.name,
            term.J,
            term.drift,
            term.a_ref,
            term.error,
            term.velocity,
            term.x,
            np.concatenate([p, pin.log3(R)]),
        )


class GazeTask(FrameTask):
    """Point the frame's sight axis at a world point (eq. 3.55–3.57), 2 DoF.

    The task coordinates are the angular velocity about the two local axes perpendicular to
    the sight axis: ``J_gaze = S ᴴR₀ J_ω`` (S selects them; rotation about the sight axis does
    not change the gaze). Error: the rotation vector (local frame) that turns the sight axis
    onto the direction of the point, restricted to the same two axes (rad).

    Args:
        frame: The robot frame that looks (a head or camera frame).
        axis: The frame's sight axis, "x", "y" or "z" (default "z", as in the dissertation).
        target: The looked-at point: ``Target.absolute`` is a world point (m),
            ``Target.relative`` an offset (m, world) from the point 1 m along the sight axis
            at the start.
        trajectory: An offset of that point over time (m, world; 3 values).
        priority, gains, weight: As :class:`Task` (gains act on the 2 angular rows, rad).
            ``bound`` is refused.
    """

    kind = "gaze"

    def __init__(
        self,
        name: str,
        *,
        frame: str,
        axis: str = "z",
        priority: int = 1,
        gains: Gains | None = None,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
        bound: Bound | None = None,
    ) -> None:
        if not isinstance(axis, str) or axis not in AXES:
            raise InvalidParameter(f"task {name!r}", "axis", "x, y or z", axis)
        self.axis = axis
        self._sel = [i for i in range(3) if i != AXES[axis]]
        super().__init__(
            name,
            frame=frame,
            priority=priority,
            gains=gains,
            target=target,
            trajectory=trajectory,
            weight=weight,
            bound=bound,
        )

    @property
    def dim(self) -> int:
        return 2

    def _target_dim(self) -> int:
        return 3

    def _coordinates(self, kin):
        M = kin.placement(self._fid)
        Rt = M.rotation.T
        J = (Rt @ kin.jacobian(self._fid)[3:])[self._sel]
        # d/dt(Rᵀω) = Rᵀω̇ since ω×ω = 0: the local angular drift is Rᵀ times the world one.
        drift = (Rt @ kin.drift(self._fid)[3:])[self._sel]
        return J, drift, (M.translation.copy(), M.rotation.copy())

    def _anchor_from(self, kin):
        p, R = self._coordinates(kin)[2]
        sight_point = p + R[:, AXES[self.axis]]
        if self.target is None:
            return sight_point
        if self.target.absolute is not None:
            return self.target.values
        return sight_point + self.target.values

    def _desired(self, offset):
        if self._anchor is None:
            raise InvalidInput(f"task {self.name} was evaluated before start()")
        return self._anchor + offset  # the looked-at point moves with the trajectory

    def _error(self, x, x_des):
        p, R = x
        u = R.T @ (x_des - p)
        norm = np.linalg.norm(u)
        if norm < 1e-9:
            return np.zeros(2)
        u /= norm
        s = np.zeros(3)
        s[AXES[self.axis]] = 1.0
        axis = np.cross(s, u)
        sin = np.linalg.norm(axis)
        angle = np.arctan2(sin, float(s @ u))
        rot = axis * (angle / sin) if sin > 1e-12 else np.zeros(3)
        return rot[self._sel]

    def _trajectory(self, t):
        if self.trajectory is None:
            return np.zeros(3), np.zeros(2), np.zeros(2)
        # The point's motion enters through the error; no task-space feed-forward.
        return self.trajectory.sample(t - self._t0)[0], np.zeros(2), np.zeros(2)

    def _display(self, x):
        return x[1][:, AXES[self.axis]].copy()

    def evaluate(self, kin, t):
        term = super().evaluate(kin, t)
        return TaskTerm(
            term.name,
            term.J,
            term.drift,
            term.a_ref,
            term.error,
            term.velocity,
            term.x,
            np.asarray(term.x_des, float),
        )
