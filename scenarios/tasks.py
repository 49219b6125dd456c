"""The task vocabulary shared by both controllers.

A task has a name, a priority (1 = highest; tasks of equal priority form one macro task,
eq. 3.7), a dimension, and evaluates at a state to a :class:`TaskTerm`: coordinates, Jacobian
J (m×nv), drift J̇v (classical acceleration at q̈ = 0, LOCAL_WORLD_ALIGNED), and the reference
acceleration a_ref of its goal-based policy (§3.2.5). A vector-coordinate task (``com``,
``position``, ``posture``) may hold a :class:`~scenarios.goals.Bound` instead of a goal: an
inequality task (Escande, Mansard, Wieber, IJRR 2014) that asks for nothing inside its
interval; the QP controller keeps it at its priority, the analytic law has no counterpart and
leaves it out (:attr:`scenarios.Stack.equality_levels`). Frame tasks use ``[linear; angular]``
world-aligned coordinates at the frame origin (m, rad); ``com`` uses the listed axes in x, y, z
order; ``posture`` the listed joints (rad).

:class:`EffortTask` is a criterion (a posture task whose reference descends a potential).
:class:`JointLimitsTask` and :class:`ObstacleTask` are not tasks but constraint specifications
(:class:`ConstraintSpec`): they never evaluate to a task term; the analytic controller turns
them into joint locks and repulsions above every level (chapter 5), the QP controller into
inequalities.

Every argument is checked where it is given (constructor) or resolved (:meth:`Task.bind`); a
bad one raises :class:`~scenarios.errors.InvalidParameter` or an unknown-name error whose
``key`` names the argument, which scenario files report as ``tasks[i].<key>``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .constraints import (
    MAX_RADIUS,
    ConstraintSpec,
    JointLimitsTask,
    ObstacleTask,
    Proximity,
    Sphere,
)
from .contacts import Contact
from .criteria import EffortCriterion, gradient_descent_reference
from .errors import (
    InvalidInput,
    InvalidParameter,
    UnknownFrame,
    UnknownJoint,
    UnknownPose,
    is_number,
)
from .goals import Bound, Target, Trajectory
from .kinematics import Kinematics
from .policies import Gains, reference_acceleration
from .robot import Robot
from .validation import (
    AXES,
    MAX_WEIGHT,
    check_axes,
    check_name,
    check_names,
    check_positive,
    check_priority,
    check_type,
    joint_indices,
    joint_unit_blocks,
)

# The constraint specifications live in scenarios.constraints; they are re-exported here.
__all__ = [
    "MAX_RADIUS",
    "TASK_KINDS",
    "AngularMomentumTask",
    "ComTask",
    "ConstraintSpec",
    "EffortTask",
    "FrameTask",
    "GazeTask",
    "JointLimitsTask",
    "ObstacleTask",
    "OrientationTask",
    "PoseSwitch",
    "PoseTask",
    "PositionTask",
    "PostureTask",
    "Proximity",
    "Sphere",
    "SwitchingPostureTask",
    "Task",
    "TaskTerm",
    "balance_tasks",
]


@dataclass(frozen=True)
class TaskTerm:
    """A task evaluated at one state and time.

    Attributes:
        name: Task name.
        J: Task Jacobian (m × nv).
        drift: J̇ v (m), classical, q̈ = 0.
        a_ref: Reference task acceleration (m).
        error: e = x_des − x in tangent coordinates (m).
        velocity: ẋ = J v (m).
        x: Current coordinates (rotation vector log3(R) for orientations).
        x_des: Desired coordinates at this time (same representation as ``x``); for a bound
            task the nearest point of its interval.
        lower, upper: A bound task's interval (task units, ±inf where open); None for the
            others. Its ``a_ref`` is 0 and its ``error`` ``x_des − x``: how far ``x`` is
            outside the interval (0 inside).
    """

    name: str
    J: np.ndarray
    drift: np.ndarray
    a_ref: np.ndarray
    error: np.ndarray
    velocity: np.ndarray
    x: np.ndarray
    x_des: np.ndarray
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None

    @property
    def dim(self) -> int:
        """Number of task rows."""
        return self.J.shape[0]

    @property
    def is_bound(self) -> bool:
        """Whether the term is an inequality (a bound task)."""
        return self.lower is not None


class Task:
    """Base of all tasks. Subclasses define :meth:`dim`, :meth:`_coordinates` and how the
    error is formed; the goal handling (target, trajectory, policy) is shared.

    Every task class takes these keyword arguments after its name (and those of its own kind);
    coordinates and their units are those of the kind (its docstring):

    Args:
        name: Unique name in the stack.
        priority: 1 = highest (an integer >= 1); equal priorities form one level (eq. 3.7).
        gains: Policy gains (:class:`~scenarios.Gains`: ``kp`` in s⁻², ``kv`` in s⁻¹, ``vmax``
            in task units/s, ``amax`` in task units/s², eq. 3.43–3.50); default ``kp = 100``
            (``kv = 2√kp``).
        target: Absolute or relative target (:class:`~scenarios.Target`, task coordinates);
            default: hold the start value.
        trajectory: Optional offset about the target over time (:class:`~scenarios.Sine` or
            :class:`~scenarios.Waypoints`, task coordinates, t in s from the task's start).
        weight: Weight inside its priority level, in (0, 1e6] (QP weighting; analytic macro
            tasks ignore it).
        bound: Keep the coordinates inside an interval (:class:`~scenarios.Bound`, task
            coordinates) instead of tracking a goal (no target or trajectory then; only the
            kinds whose ``accepts_bound`` is true: ``com``, ``position``, ``posture``; the
            others refuse it).
    """

    kind = ""
    accepts_bound = False
    # Rows in joint space (postures, effort): always controllable where the level has rank,
    # so the feasibility diagnostics judge such a level by its rank alone, not by the κ
    # cutoff of operational tasks (scenarios.feasibility).
    joint_space = False

    def __init__(
        self,
        name: str,
        *,
        priority: int = 1,
        gains: Gains | None = None,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
        bound: Bound | None = None,
    ) -> None:
        owner = f"task {name!r}"
        self.name = check_name("task", name)
        self.priority = check_priority(owner, priority)
        check_type(owner, "gains", gains, Gains, "a Gains")
        check_type(owner, "target", target, Target, "a Target (absolute= or relative=)")
        check_type(owner, "trajectory", trajectory, Trajectory, "a Sine or Waypoints")
        check_type(owner, "bound", bound, Bound, "a Bound (lower=, upper=)")
        if bound is not None and not self.accepts_bound:
            raise InvalidParameter(
                owner,
                "bound",
                f"absent: {self.kind} tasks take no bound (com, position and posture tasks do)",
                bound,
            )
        if bound is not None and (target is not None or trajectory is not None):
            raise InvalidParameter(
                owner, "bound", "alone: a bound task has no target or trajectory", bound
            )
        if not is_number(weight) or not 0 < weight <= MAX_WEIGHT:
            raise InvalidParameter(owner, "weight", f"a number in (0, {MAX_WEIGHT:g}]", weight)
        self.weight = float(weight)
        self.gains = gains or Gains(kp=100.0)
        self.target = target
        self.trajectory = trajectory
        self.bound = bound
        self._limits: tuple[np.ndarray, np.ndarray] | None = None
        self._anchor: np.ndarray | None = None
        self._t0 = 0.0  # time origin of the trajectory (s): when the task started
        self._robot: Robot | None = None

    # -- lifecycle ----------------------------------------------------------------------------
    def bind(self, robot: Robot) -> None:
        """Resolve names against ``robot``; raises UnknownFrame/UnknownJoint/InvalidInput."""
        self._robot = robot
        owner, dim = f"task {self.name!r}", self._target_dim()
        if self.target is not None and self.target.dim != dim:
            raise InvalidParameter(owner, "target", f"{dim} values", self.target.values.tolist())
        if self.trajectory is not None and self.trajectory.dim != dim:
            raise InvalidParameter(owner, "trajectory", f"{dim} values per point", self.trajectory)
        if self.bound is not None:
            if self.bound.dim != dim:
                side = "lower" if self.bound.lower is not None else "upper"
                got = getattr(self.bound, side)
                raise InvalidParameter(owner, f"bound.{side}", f"{dim} values", list(got or ()))
            lower, upper = self.bound.limits()
            lower.setflags(write=False)
            upper.setflags(write=False)
            self._limits = (lower, upper)

    @property
    def is_bound(self) -> bool:
        """Whether the task is an inequality (it holds a :class:`Bound`)."""
        return self.bound is not None

    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        """A bound task's ``(lower, upper)`` (task units, ±inf where open; after
        :meth:`bind`)."""
        if self._limits is None:
            raise InvalidInput(f"task {self.name}: no bound, or not bound to a robot yet")
        return self._limits

    @property
    def robot(self) -> Robot | None:
        """The robot the task is bound to (None before :meth:`bind`)."""
        return self._robot

    @property
    def started(self) -> bool:
        """Whether the goal is anchored (:meth:`start`, or the first :meth:`evaluate`)."""
        return self._anchor is not None

    def goal(self, t: float) -> tuple[object, np.ndarray, np.ndarray]:
        """The goal at time ``t`` (s): desired coordinates (rotation matrices for orientations,
        ``(p, R)`` for poses, the looked-at point for gaze), velocity and acceleration
        feed-forward in task coordinates. Needs :meth:`start` first."""
        offset, v_ff, a_ff = self._trajectory(t)
        return self._desired(offset), v_ff, a_ff

    def start(self, kin: Kinematics, t: float = 0.0) -> None:
        """Anchor the goal: absolute targets as given, relative ones at the current value;
        the trajectory runs from ``t`` (s), e.g. the start of the phase that activates it."""
        self._anchor = self._anchor_from(kin)
        self._t0 = float(t)

    @property
    def dim(self) -> int:
        """Number of task coordinates (rows of J)."""
        raise NotImplementedError

    @property
    def unit_blocks(self) -> tuple[int, ...]:
        """Row counts of the task's blocks of one unit, in row order: a single block unless
        its rows mix units (a pose: 3 rows in m, then 3 in rad; a joint task with revolute
        and prismatic joints). The feasibility diagnostics scale each block on its own
        (:func:`scenarios.feasibility.unit_scaling`)."""
        return (self.dim,)

    def _target_dim(self) -> int:
        return self.dim

    # -- evaluation ---------------------------------------------------------------------------
    def evaluate(self, kin: Kinematics, t: float) -> TaskTerm:
        """The task at the current state of ``kin`` and time ``t`` (s)."""
        if self._anchor is None:  # not started: anchored now, trajectory in absolute time
            self.start(kin)
        J, drift, x = self._coordinates(kin)
        velocity = J @ kin.v
        if self._limits is not None:
            return self._bound_term(J, drift, x, velocity)
        offset, v_ff, a_ff = self._trajectory(t)
        x_des = self._desired(offset)
        error = self._error(x, x_des)
        a_ref = reference_acceleration(error, v_ff - velocity, a_ff, self.gains, velocity)
        return TaskTerm(self.name, J, drift, a_ref, error, velocity, self._display(x), x_des)

    def _bound_term(self, J, drift, x, velocity) -> TaskTerm:
        """The term of a bound task: ``a_ref = 0``, ``x_des`` the nearest point of the
        interval, ``error = x_des − x`` (0 inside)."""
        lower, upper = self._limits  # type: ignore[misc]
        nearest = np.clip(x, lower, upper)
        return TaskTerm(
            self.name, J, drift, np.zeros(len(x)), nearest - x, velocity, x, nearest, lower, upper
        )

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        """A name for each task coordinate (row names of a bound task: ``x``, ``y``, ``z``
        or joint names; after :meth:`bind`)."""
        return tuple(str(i) for i in range(self.dim))

    def _trajectory(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.trajectory is None:
            z = np.zeros(self.dim)
            return z, z, z
        return self.trajectory.sample(t - self._t0)

    # Vector-space defaults; orientation-like tasks override.
    def _anchor_from(self, kin: Kinematics) -> np.ndarray:
        x = self._coordinates(kin)[2]
        if self.target is None:
            return x.copy()
        if self.target.absolute is not None:
            return self.target.values
        return x + self.target.values

    def _desired(self, offset: np.ndarray) -> np.ndarray:
        if self._anchor is None:
            raise InvalidInput(f"task {self.name} was evaluated before start()")
        return self._anchor + offset

    def _error(self, x: np.ndarray, x_des: np.ndarray) -> np.ndarray:
        return x_des - x

    def _display(self, x: np.ndarray) -> np.ndarray:
        return x

    def _coordinates(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J, J̇v, x) at the current state."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, priority={self.priority})"


class ComTask(Task):
    """Centre of mass position along ``axes``, world frame (m).

    Args:
        axes: The controlled axes, a subset of "xyz" (rows in x, y, z order).
        target, trajectory, bound: CoM coordinates on those axes (m, world).
        priority, gains, weight: As :class:`Task` (``kp`` default 100 s⁻²).
    """

    kind = "com"
    accepts_bound = True

    def __init__(
        self,
        name: str,
        *,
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
            priority=priority,
            gains=gains,
            target=target,
            trajectory=trajectory,
            weight=weight,
            bound=bound,
        )

    @property
    def dim(self) -> int:
        return len(self._rows)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(self.axes)

    def _coordinates(self, kin):
        r = self._rows
        if r[-1] - r[0] + 1 == len(r):  # contiguous axes ("xy", "z"...): views, no gather
            r = slice(r[0], r[-1] + 1)
        return kin.Jcom[r], kin.com_drift[r], kin.com[r].copy()


class AngularMomentumTask(Task):
    """Centroidal angular momentum ``k_G`` along ``axes`` (kg·m²/s, about the centre of mass,
    world axes): a momentum (velocity-level) task. Its rows are those of the centroidal
    momentum matrix, ``k_G = A_G,k v`` and ``k̇_G = A_G,k q̈ + Ȧ_G,k v`` (N·m; Orin, Goswami,
    Lee, Autonomous Robots 2013), and its policy is first-order: ``k̇_ref = k̇_des + kp (k_des −
    k_G)``, ``kp`` the damping rate (1/s). The goal is ``k_des = 0`` (momentum damping, as in
    the momentum-based balance of Lee and Goswami, Autonomous Robots 2012) unless a target
    says otherwise; a trajectory offsets it over time (its velocity is the feed-forward k̇_des).

    Paired with the COG it keeps a balance task from spinning the upper body for the last
    fraction of a COG acceleration the contacts cannot give (:func:`balance_tasks`).
    ``TaskTerm.x`` is ``k_G``, ``velocity`` is ``k_G`` too (``J v``) and ``error`` is
    ``k_des − k_G``.

    Args:
        axes: The controlled axes of ``k_G``, a subset of "xyz".
        gains: ``kp`` is the damping rate (1/s), default 10; ``kv`` is not used.
        target, trajectory: ``k_des`` on those axes (kg·m²/s, world axes); default 0.
        priority, weight: As :class:`Task`. ``bound`` is refused (no interval of momentum).
    """

    kind = "angular_momentum"

    def __init__(
        self,
        name: str,
        *,
        axes: str = "xyz",
        priority: int = 1,
        gains: Gains | None = None,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
        bound: Bound | None = None,
    ) -> None:
        self.axes = check_axes(name, axes)
        self._rows = [3 + AXES[a] for a in self.axes]
        super().__init__(
            name,
            priority=priority,
            gains=Gains(kp=10.0) if gains is None else gains,
            target=target,
            trajectory=trajectory,
            weight=weight,
            bound=bound,
        )

    @property
    def dim(self) -> int:
        return len(self._rows)

    def _coordinates(self, kin):
        Ag, drift, h = kin.centroidal()
        r = self._rows
        return Ag[r], drift[r], h[r].copy()

    def _anchor_from(self, kin: Kinematics) -> np.ndarray:
        if self.target is None:
            return np.zeros(self.dim)
        if self.target.absolute is not None:
            return self.target.values
        return self._coordinates(kin)[2] + self.target.values

    def evaluate(self, kin: Kinematics, t: float) -> TaskTerm:
        if self._anchor is None:
            self.start(kin)
        J, drift, k = self._coordinates(kin)
        offset, k_dot_des, _ = self._trajectory(t)
        k_des = self._desired(offset)
        error = k_des - k
        a_ref = k_dot_des + self.gains.kp * error
        return TaskTerm(self.name, J, drift, a_ref, error, k, k, k_des)


def balance_tasks(
    *,
    priority: int = 1,
    com_kp: float = 400.0,
    momentum_kp: float = 10.0,
    target: Target | None = None,
    trajectory: Trajectory | None = None,
    weight: float = 1.0,
    bound: Bound | None = None,
) -> list[Task]:
    """The recommended balance level: the COG (``ComTask`` on x, y and z: over the feet,
    eq. 2.88, at its height) and centroidal angular-momentum damping
    (:class:`AngularMomentumTask`), at one priority — the six rows of the centroidal
    dynamics, i.e. the total contact wrench.

    A COG acceleration beyond what the contacts allow (friction, CoP) can then neither be
    bought with more normal force (a vertical COM acceleration) nor by spinning the upper body:
    the level is blocked, and the robust hierarchy (:mod:`hqp.robust`) relaxes it instead of
    letting it take the posture. With ``axes="xy"`` alone, G1 on a μ = 0.08 floor flails
    (posture RMS 2–4 rad) in both hierarchies.

    Args:
        priority: The level's priority (both tasks).
        com_kp: The COG's stiffness (s⁻², ``kv = 2√kp``).
        momentum_kp: The angular-momentum damping rate (1/s).
        target, trajectory, bound, weight: The ``ComTask``'s (CoM x, y, z in m, world).

    Returns:
        ``[ComTask("balance"), AngularMomentumTask("momentum")]``.
    """
    return [
        ComTask(
            "balance",
            axes="xyz",
            priority=priority,
            gains=Gains(kp=com_kp),
            target=target,
            trajectory=trajectory,
            weight=weight,
            bound=bound,
        ),
        AngularMomentumTask("momentum", priority=priority, gains=Gains(kp=momentum_kp)),
    ]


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
    """Frame origin position, world frame (m).

    Args:
        frame: The robot frame whose origin is controlled.
        target, trajectory, bound: Origin coordinates x, y, z (m, world).
        priority, gains, weight: As :class:`Task` (``kp`` default 100 s⁻²).
    """

    kind = "position"
    accepts_bound = True

    @property
    def dim(self) -> int:
        return 3

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return ("x", "y", "z")

    def _coordinates(self, kin):
        return (
            kin.jacobian(self._fid)[:3],
            kin.drift(self._fid)[:3],
            kin.placement(self._fid).translation.copy(),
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


class EffortTask(Task):
    """Effort minimization posture criterion (eq. 4.44–4.52): descend the effort
    ``V = Σᵢ wᵢ (τᵢ(q) / Γ_B,ᵢ)²`` (eq. 4.44; Γ_B the torque limits, w the joint weights) in
    the controllable posture directions with gain ``kp``. The torques τ(q) are those the
    ``supports`` need against gravity (``model = "support"``, the default) or ``S g(q)``
    with the base held (``"gravity"``, eq. 4.45): :class:`scenarios.criteria.EffortCriterion`.

    Its term: ``J = S`` (all actuated joints), drift 0, ``a_ref`` the damped gradient descent
    (4.37–4.38, :func:`scenarios.criteria.gradient_descent_reference`) with the gains' ``kp``,
    damping and ``vmax``; ``error`` is the descent direction ``−∇V`` (1/rad), ``x`` and
    ``x_des`` the actuated joint positions (the criterion has no goal value).

    Args:
        weights: ``{joint: wᵢ}`` (dimensionless, > 0); joints left out weigh 1.
        model: ``"support"`` or ``"gravity"``, the torque model τ(q) above.
        supports: The contacts carrying the robot in the ``"support"`` model (at least
            one, checked at :meth:`bind`).
        gains: ``kp`` and ``kv`` of the damped descent (4.37–4.38: ``ω_des = −(kp/kv)∇V``,
            ``kv`` in s⁻¹), ``vmax`` the bound on ``‖ω_des‖`` (rad/s).
        priority, weight: As :class:`Task` (no target, trajectory or bound: a criterion).
    """

    kind = "effort"
    joint_space = True

    def __init__(
        self,
        name: str = "effort",
        *,
        weights: Mapping[str, float] | None = None,
        priority: int = 1,
        gains: Gains | None = None,
        weight: float = 1.0,
        model: str = "support",
        supports: Sequence[Contact] = (),
    ) -> None:
        owner = f"task {name!r}"
        weights = {} if weights is None else weights
        if not isinstance(weights, Mapping) or not all(isinstance(j, str) for j in weights):
            raise InvalidParameter(owner, "weights", "a table { joint = weight }", weights)
        self.weights = {j: check_positive(owner, f"weights.{j}", w) for j, w in weights.items()}
        self.model = model
        self.supports = tuple(supports)
        self._w = np.zeros(0)
        self._criterion: EffortCriterion | None = None
        self._blocks: tuple[int, ...] = ()
        super().__init__(name, priority=priority, gains=gains, weight=weight)

    def bind(self, robot: Robot) -> None:
        self._blocks = joint_unit_blocks(robot, np.arange(robot.n))
        self._w = np.ones(robot.n)
        for joint, value in self.weights.items():
            try:
                self._w[robot.joint_index(joint)] = value
            except UnknownJoint as err:
                raise err.at(f"weights.{joint}") from None
        super().bind(robot)
        self._criterion = EffortCriterion(robot, self._w, model=self.model, supports=self.supports)

    @property
    def criterion(self) -> EffortCriterion:
        """The bound criterion (torques, potential, gradients)."""
        if self._criterion is None:
            raise InvalidInput(f"task {self.name}: criterion unknown before bind(robot)")
        return self._criterion

    def potential(self, kin: Kinematics) -> float:
        """The effort potential V (4.44) at the state of ``kin`` (unitless)."""
        return self.criterion.potential(kin)

    @property
    def dim(self) -> int:
        if self._robot is None:
            raise InvalidInput(f"task {self.name}: dimension unknown before bind(robot)")
        return self._robot.n

    @property
    def unit_blocks(self) -> tuple[int, ...]:
        if self._robot is None:
            raise InvalidInput(f"task {self.name}: joints unknown before bind(robot)")
        return self._blocks

    def start(self, kin: Kinematics, t: float = 0.0) -> None:
        """Nothing to anchor: the criterion has no goal value."""

    def evaluate(self, kin: Kinematics, t: float) -> TaskTerm:
        robot = kin.robot
        n, nv = robot.n, kin.model.nv
        grad = self.criterion.gradient(kin)
        J = np.zeros((n, nv))
        J[np.arange(n), nv - n + np.arange(n)] = 1.0
        g = self.gains
        velocity = kin.v[nv - n :].copy()
        a_ref = gradient_descent_reference(grad, velocity, g.kp, g.damping, g.vmax)
        q = kin.q[kin.model.nq - n :].copy()
        return TaskTerm(self.name, J, np.zeros(n), a_ref, -grad, velocity, q, q)

    @property
    def joint_weights(self) -> np.ndarray:
        """Effort weight per actuated joint (W's diagonal, unitless)."""
        return self._w


TASK_KINDS: dict[str, type[Task] | type[ConstraintSpec]] = {
    cls.kind: cls
    for cls in (
        ComTask,
        AngularMomentumTask,
        PositionTask,
        OrientationTask,
        PoseTask,
        GazeTask,
        PostureTask,
        SwitchingPostureTask,
        JointLimitsTask,
        ObstacleTask,
        EffortTask,
    )
}
