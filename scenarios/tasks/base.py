"""The task base: :class:`Task` (name, priority, goal, bound, gains; its goal policy, §3.2.5)
and the :class:`TaskTerm` a task evaluates to at a state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput, InvalidParameter, is_number
from ..goals import Bound, Target, Trajectory
from ..kinematics import Kinematics
from ..policies import Gains, reference_acceleration
from ..robot import Robot
from ..validation import MAX_WEIGHT, check_name, check_priority, check_type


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
        forces: A force task's rows (:mod:`scenarios.tasks.forces`): per contact frame, the
            ``dim × 6`` rows acting on that contact's world-aligned wrench ``[f; τ]`` (N,
            N·m; a point contact's τ is 0); the term's value is their sum, its goal
            ``a_ref`` (N). None for the motion tasks, whose value is ``J q̈ + J̇v``.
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
    forces: tuple[tuple[str, np.ndarray], ...] | None = None

    @property
    def dim(self) -> int:
        """Number of task rows."""
        return self.J.shape[0]

    @property
    def is_bound(self) -> bool:
        """Whether the term is an inequality (a bound task)."""
        return self.lower is not None

    def value(self, qdd: np.ndarray, wrenches: dict[str, np.ndarray]) -> np.ndarray:
        """The task's value at the acceleration ``qdd`` and the contact wrenches ``wrenches``
        (``{frame: [f; τ]}``, world-aligned, the force on the robot): ``J q̈ + J̇v``, or a force
        task's rows on the wrenches (a frame without a wrench counts as feeling none)."""
        if self.forces is None:
            return self.J @ qdd + self.drift
        zero = np.zeros(6)
        return sum(rows @ wrenches.get(frame, zero) for frame, rows in self.forces)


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
    # Rows on the contact wrenches instead of the motion (scenarios.tasks.forces).
    on_forces = False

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
        a_ref = self._reference(error, velocity, v_ff, a_ff)
        return TaskTerm(self.name, J, drift, a_ref, error, velocity, self._display(x), x_des)

    def _reference(
        self, error: np.ndarray, velocity: np.ndarray, v_ff: np.ndarray, a_ff: np.ndarray
    ) -> np.ndarray:
        """a_ref from the error, ẋ and the goal's feed-forward ẋ_des, ẍ_des: the policy of
        :func:`~scenarios.policies.reference_acceleration` (3.45; saturated, eqs. 3.43–3.50)."""
        return reference_acceleration(error, v_ff - velocity, a_ff, self.gains, velocity)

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
