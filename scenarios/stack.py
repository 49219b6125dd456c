"""A control problem at one instant: the robot's state, the active contacts and the tasks."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .constraint_reader import constraint_tables
from .constraints import ConstraintSpec
from .contacts import Contact
from .errors import InvalidInput, ShapeError, StackMismatch, UnknownNameError
from .kinematics import Kinematics
from .limits import default_constraints
from .robot import Robot, check_robot
from .tasks import Task
from .toml_writer import (
    INLINE,
    Table,
    contact_table,
    dumps,
    initial_pose_table,
    object_table,
    robot_spec,
    task_table,
)

QUATERNION_TOL = 1e-6  # |‖quaternion‖ − 1| accepted in a state's base orientation


def _array(what: str, value: object) -> np.ndarray:
    try:
        out = np.array(value, dtype=float)
    except (TypeError, ValueError):
        out = None
    if out is None or out.ndim != 1:
        raise InvalidInput(f"{what} must be a 1-D array of numbers, got {str(value)[:80]}")
    return out


@dataclass(frozen=True)
class State:
    """Robot state in pinocchio convention: ``q`` (nq), ``v`` (nv), time ``t`` (s).

    ``t`` is required: task trajectories are sampled at it, so a loop that left it at one
    value would hold every moving goal still. ``q`` and ``v`` are copied into float arrays
    (lists are accepted); the base quaternion ``q[3:7]`` (x, y, z, w) must have unit norm
    (checked against a robot by :meth:`check`).
    """

    q: np.ndarray
    v: np.ndarray
    t: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "q", _array("state.q", self.q))
        object.__setattr__(self, "v", _array("state.v", self.v))
        try:
            t = float(self.t)
        except (TypeError, ValueError):
            raise InvalidInput(f"state.t must be a time in seconds, got {self.t!r}") from None
        if not np.isfinite(t):
            raise InvalidInput(f"state.t must be finite, got {t}")
        object.__setattr__(self, "t", t)

    def check(self, robot: Robot) -> None:
        """Shapes for ``robot``, finite values, a unit base quaternion."""
        if self.q.shape != (robot.nq,):
            raise ShapeError("state.q", (robot.nq,), self.q.shape)
        if self.v.shape != (robot.nv,):
            raise ShapeError("state.v", (robot.nv,), self.v.shape)
        # One sum is finite when every entry is (else, or on overflow, look entry by entry).
        finite = math.isfinite(float(self.q.sum() + self.v.sum()))
        if not (finite or (np.isfinite(self.q).all() and np.isfinite(self.v).all())):
            raise InvalidInput("state holds NaN or inf")
        quat = self.q[3:7]
        norm = math.sqrt(float(quat @ quat))
        if abs(norm - 1.0) > QUATERNION_TOL:
            raise InvalidInput(
                f"state.q[3:7] (base quaternion x, y, z, w) must have unit norm, got norm "
                f"{norm:.6g}; normalize it (pinocchio.Quaternion(...).normalized())"
            )


def check_step_inputs(robot: Robot, state: object, stack: object) -> None:
    """What every controller's ``compute(state, stack)`` checks first: the argument types,
    the stack's robot (:class:`StackMismatch`) and the state (:meth:`State.check`)."""
    if not isinstance(state, State):
        raise InvalidInput(f"state must be a scenarios.State, got {type(state).__name__}")
    if not isinstance(stack, Stack):
        raise InvalidInput(f"stack must be a scenarios.Stack, got {type(stack).__name__}")
    if stack.robot is not robot and (stack.robot.name != robot.name or stack.robot.nv != robot.nv):
        raise StackMismatch(robot.name, stack.robot.name)
    state.check(robot)


Spec = Task | ConstraintSpec


def _sequence(what: str, items: object) -> tuple:
    if isinstance(items, str | bytes) or not isinstance(items, Iterable):
        raise InvalidInput(f"{what} must be a list, got {type(items).__name__}")
    return tuple(items)


def _bind_contacts(robot: Robot, contacts: object) -> tuple[Contact, ...]:
    """Contact objects, one per frame, bound to ``robot``."""
    out = _sequence("contacts", contacts)
    for contact in out:
        if not isinstance(contact, Contact):
            raise InvalidInput(
                "contacts must be SurfaceContact, PointContact or SlidingContact objects, got "
                + type(contact).__name__
            )
    bound = tuple(c.bind(robot) for c in out)
    frames = [c.frame for c in bound]
    if len(set(frames)) != len(frames):
        raise InvalidInput(f"one contact per frame; got {frames}")
    return bound


def _items(robot: Robot, constraints: object, tasks: tuple) -> tuple[ConstraintSpec, ...]:
    """The constraint items, checked (types, names unique among themselves and the tasks)
    and bound to ``robot``."""
    items = _sequence("constraints", constraints)
    for item in items:
        if not isinstance(item, ConstraintSpec):
            raise InvalidInput(
                f"constraints holds ConstraintSpec objects, got {type(item).__name__}"
            )
    names = [t.name for t in tasks + items]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise InvalidInput(
            f"task and constraint names must be unique; repeated: {', '.join(duplicates)}"
        )
    for item in items:
        item.bind(robot)
    return items


@dataclass
class Stack:
    """Tasks by priority, constraint specifications and the contacts in force, bound to one
    robot.

    ``tasks`` may hold motion tasks (:class:`Task`) and constraint specifications
    (:class:`ConstraintSpec`: joint limits, obstacles) together; the latter go to
    :attr:`constraints`, the former to :attr:`levels`. ``constraints`` adds constraint items
    (:mod:`scenarios.limits`, :mod:`scenarios.self_collision`, or any ``ConstraintSpec``);
    without it the stack holds :func:`scenarios.limits.default_constraints` (contact wrench,
    torque and joint limits, the support region). Each controller lowers the items it
    enforces to its own rows and says which it does not (``enforcement(stack)``). A stack without any motion task is
    valid: both controllers then return the passive command of their law (τ = 0 for the
    analytic controller, eq. 3.30 summed over no level).

    Contacts may change between control steps (:meth:`with_contacts`) and tasks between
    phases (:meth:`with_tasks`): a stack is cheap to rebuild, each task keeps its own
    anchored goal, and every view keeps the ``pool`` of all the tasks it was built with, so
    a task dropped in one phase can come back in a later one.
    """

    robot: Robot
    tasks: tuple[Spec, ...]
    contacts: tuple[Contact, ...] = ()
    constraints: tuple[ConstraintSpec, ...] = ()
    pool: tuple[Spec, ...] = ()
    items: tuple[ConstraintSpec, ...] = ()
    _levels: list[tuple[int, tuple[Task, ...]]] = field(init=False, repr=False)
    _equality_levels: list[tuple[int, tuple[Task, ...]]] = field(init=False, repr=False)
    _force_levels: list[tuple[int, tuple[Task, ...]]] = field(init=False, repr=False)

    def __init__(
        self,
        robot: Robot,
        tasks: Iterable[Spec],
        contacts: Iterable[Contact] = (),
        *,
        constraints: Iterable[ConstraintSpec] | None = None,
    ) -> None:
        self.robot = check_robot(robot, "a Stack")
        self.tasks = _sequence("tasks", tasks)
        for task in self.tasks:
            if not isinstance(task, Task | ConstraintSpec):
                raise InvalidInput(
                    f"a stack holds Task and ConstraintSpec objects, got {type(task).__name__}"
                )
        names = [t.name for t in self.tasks]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise InvalidInput(f"task names must be unique; repeated: {', '.join(duplicates)}")
        for task in self.tasks:
            task.bind(robot)
        self.items = _items(
            robot, default_constraints() if constraints is None else constraints, self.tasks
        )
        self.contacts = _bind_contacts(robot, contacts)
        self.pool = self.tasks
        self._sort()

    def _sort(self) -> None:
        motion = [t for t in self.tasks if isinstance(t, Task)]
        self.constraints = (
            tuple(t for t in self.tasks if isinstance(t, ConstraintSpec)) + self.items
        )
        priorities = sorted({t.priority for t in motion})
        self._levels = [(p, tuple(t for t in motion if t.priority == p)) for p in priorities]
        self._equality_levels = [
            (p, kept)
            for p, tasks in self._levels
            if (kept := tuple(t for t in tasks if not (t.is_bound or t.on_forces)))
        ]
        self._force_levels = [
            (p, kept)
            for p, tasks in self._levels
            if (kept := tuple(t for t in tasks if t.on_forces))
        ]

    @property
    def levels(self) -> list[tuple[int, tuple[Task, ...]]]:
        """``[(priority, tasks)]`` of the motion tasks, from the highest priority (1) down
        (empty when the stack has no motion task).

        Joint-limit and obstacle specifications are not in a level: they are in
        :attr:`constraints` (top-priority constraint tasks for the analytic controller,
        inequalities for the QP controller)."""
        return self._levels

    @property
    def equality_levels(self) -> list[tuple[int, tuple[Task, ...]]]:
        """:attr:`levels` without the bound tasks (:class:`scenarios.goals.Bound`) and the
        force tasks (:mod:`scenarios.tasks.forces`), and without the levels that held only
        those: the motion levels of a law that has no inequality tasks (the analytic
        controller)."""
        return self._equality_levels

    @property
    def force_levels(self) -> list[tuple[int, tuple[Task, ...]]]:
        """``[(priority, force tasks)]``: the tasks of :attr:`levels` whose rows act on the
        contact wrenches (:mod:`scenarios.tasks.forces`), highest priority first."""
        return self._force_levels

    def task(self, name: str) -> Spec:
        """The task ``name`` of the pool (active or not)."""
        for task in self.pool:
            if task.name == name:
                return task
        raise UnknownNameError("task", name, [t.name for t in self.pool])

    def constraint(self, name: str) -> ConstraintSpec:
        """The constraint item or specification ``name`` of the stack."""
        for item in self.constraints:
            if item.name == name:
                return item
        raise UnknownNameError("constraint", name, [c.name for c in self.constraints])

    def start(self, kin: Kinematics, t: float = 0.0) -> None:
        """Anchor every task's goal at the current state (relative targets); trajectories
        run from ``t`` (s)."""
        for task in self.tasks:
            task.start(kin, t)
        self.contacts = tuple(c.start(kin) for c in self.contacts)

    def with_contacts(self, contacts: Sequence[Contact]) -> Stack:
        """The same tasks (goals kept) with other contacts; a contact in force in both keeps
        what :meth:`start` gave it (a held contact's anchor)."""
        new = Stack.__new__(Stack)
        new.robot, new.tasks, new._levels = self.robot, self.tasks, self._levels
        new._equality_levels, new._force_levels = self._equality_levels, self._force_levels
        new.constraints, new.pool, new.items = self.constraints, self.pool, self.items
        started = {c.frame: c for c in self.contacts}
        new.contacts = tuple(
            started[c.frame] if c.frame in started and started[c.frame].unstarted() == c else c
            for c in _bind_contacts(self.robot, contacts)
        )
        return new

    def with_constraints(self, constraints: Iterable[ConstraintSpec]) -> Stack:
        """The same tasks and contacts with ``constraints`` as the stack's constraint items
        in place of its own (the constraint specifications among its tasks stay)."""
        new = Stack.__new__(Stack)
        new.robot, new.tasks, new.contacts, new.pool = (
            self.robot,
            self.tasks,
            self.contacts,
            self.pool,
        )
        new.items = _items(self.robot, constraints, self.pool)
        new._sort()
        return new

    def to_toml(
        self,
        *,
        name: str,
        duration: float,
        dt: float = 0.002,
        decimation: int = 1,
        initial_pose: str | Mapping[str, float] = "stand",
        friction: float | None = None,
        hierarchy: str = "robust",
        description: str = "",
        robot: str | Mapping[str, str] | None = None,
    ) -> str:
        """The stack as a scenario file of its own: its robot, contacts, active tasks and
        constraints, with the run settings (:func:`stack_toml`: the
        scenario's ``name``, ``duration`` and ``dt`` in s, simulation steps per control step,
        the initial pose, the world's μ, ``[hqp] hierarchy``, the file's ``robot`` value).
        Read back with :func:`scenarios.parse_scenario`, its stack returns the same torques
        on the same state; the goals anchor again when that stack starts."""
        return stack_toml(
            self,
            name=name,
            duration=duration,
            dt=dt,
            decimation=decimation,
            initial_pose=initial_pose,
            friction=friction,
            hierarchy=hierarchy,
            description=description,
            robot=robot,
        )

    def with_tasks(self, names: Iterable[str]) -> Stack:
        """The same contacts with the named tasks of the pool active (goals kept; pool
        order). Unknown names raise :class:`UnknownNameError` listing the pool's."""
        wanted = set(names)
        unknown = sorted(wanted - {t.name for t in self.pool})
        if unknown:
            raise UnknownNameError("task", unknown[0], [t.name for t in self.pool])
        new = Stack.__new__(Stack)
        new.robot, new.contacts, new.pool = self.robot, self.contacts, self.pool
        new.items = self.items
        new.tasks = tuple(t for t in self.pool if t.name in wanted)
        new._sort()
        return new


def stack_toml(
    stack: Stack,
    *,
    name: str,
    duration: float,
    dt: float = 0.002,
    decimation: int = 1,
    initial_pose: str | Mapping[str, float] = "stand",
    friction: float | None = None,
    hierarchy: str = "robust",
    description: str = "",
    robot: str | Mapping[str, str] | None = None,
) -> str:
    """A Python stack as a scenario file: its robot, contacts and tasks (the active ones and
    its constraints, :attr:`Stack.tasks`) with the run settings given.

    Args:
        stack: The stack.
        name: The scenario's name (it names the report folder).
        duration: Run length (s).
        dt: Simulation and control step (s); ``decimation`` simulation steps per control step.
        initial_pose: A pose name of the robot or ``{joint: rad}`` (over the ``stand`` pose).
        friction: The world's Coulomb μ; default: the contacts' when they share one, else 1.
            Each contact keeps its own μ in the file.
        hierarchy: ``[hqp] hierarchy`` (``"robust"`` or ``"strict"``).
        description: A sentence for the file.
        robot: The file's ``robot`` value; default: the built-in name of a built-in robot,
            else ``{ urdf, base_link }`` of the robot's URDF.

    Raises:
        InvalidInput: A task or contact the file form cannot express (see the module
            docstring).
    """
    mus = {c.friction for c in stack.contacts}
    world = friction if friction is not None else (mus.pop() if len(mus) == 1 else 1.0)
    table: Table = {
        "name": name,
        "description": description,
        "robot": robot_spec(stack.robot) if robot is None else robot,
        "duration": duration,
        "dt": dt,
        "decimation": decimation,
        "initial_pose": initial_pose_table(initial_pose),
        "world": _world_table(world, stack.contacts),
        "hqp": {"hierarchy": hierarchy},
        "contacts": [contact_table(c, stack.robot) for c in stack.contacts],
        "tasks": [task_table(t, stack.contacts) for t in stack.tasks],
    }
    constraints = constraint_tables(stack.items)
    if constraints:
        table["constraints"] = constraints
    return dumps(table, inline=INLINE)


def _world_table(friction: float, contacts: Sequence[Contact]) -> Table:
    """``[world]``: the friction, and the world objects the contacts rest on (each once)."""
    objects = list(dict.fromkeys(c.touches for c in contacts if c.touches is not None))
    table: Table = {"friction": friction}
    if objects:
        table["objects"] = [object_table(o) for o in objects]
    return table
