"""A control problem at one instant: the robot's state, the active contacts and the tasks."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .contacts import Contact
from .errors import InvalidInput, ShapeError, UnknownNameError
from .kinematics import Kinematics
from .robot import Robot
from .tasks import JointLimitsTask, ObstacleTask, Task

CONSTRAINT_TASKS = (JointLimitsTask, ObstacleTask)


@dataclass(frozen=True)
class State:
    """Robot state in pinocchio convention: ``q`` (nq), ``v`` (nv), time ``t`` (s)."""

    q: np.ndarray
    v: np.ndarray
    t: float = 0.0

    def check(self, robot: Robot) -> None:
        if self.q.shape != (robot.nq,):
            raise ShapeError("state.q", (robot.nq,), self.q.shape)
        if self.v.shape != (robot.nv,):
            raise ShapeError("state.v", (robot.nv,), self.v.shape)
        if not (np.isfinite(self.q).all() and np.isfinite(self.v).all()):
            raise InvalidInput("state holds NaN or inf")


@dataclass
class Stack:
    """Tasks by priority and the contacts in force, bound to one robot.

    Contacts may change between control steps (:meth:`with_contacts`) and tasks between
    phases (:meth:`with_tasks`): a stack is cheap to rebuild, each task keeps its own
    anchored goal, and every view keeps the ``pool`` of all the tasks it was built with, so
    a task dropped in one phase can come back in a later one.
    """

    robot: Robot
    tasks: tuple[Task, ...]
    contacts: tuple[Contact, ...] = ()
    constraints: tuple[Task, ...] = ()
    pool: tuple[Task, ...] = ()
    _levels: list[tuple[int, tuple[Task, ...]]] = field(init=False, repr=False)

    def __init__(
        self, robot: Robot, tasks: Iterable[Task], contacts: Iterable[Contact] = ()
    ) -> None:
        self.robot = robot
        self.tasks = tuple(tasks)
        names = [t.name for t in self.tasks]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise InvalidInput(f"task names must be unique; repeated: {', '.join(duplicates)}")
        for task in self.tasks:
            task.bind(robot)
        self.contacts = tuple(c.bind(robot) for c in contacts)
        frames = [c.frame for c in self.contacts]
        if len(set(frames)) != len(frames):
            raise InvalidInput(f"one contact per frame; got {frames}")
        self.pool = self.tasks
        self._sort()

    def _sort(self) -> None:
        motion = [t for t in self.tasks if not isinstance(t, CONSTRAINT_TASKS)]
        self.constraints = tuple(t for t in self.tasks if isinstance(t, CONSTRAINT_TASKS))
        priorities = sorted({t.priority for t in motion})
        self._levels = [(p, tuple(t for t in motion if t.priority == p)) for p in priorities]

    @property
    def levels(self) -> list[tuple[int, tuple[Task, ...]]]:
        """``[(priority, tasks)]`` of the motion tasks, from the highest priority (1) down.

        Joint-limit and obstacle specifications are not in a level: they are in
        :attr:`constraints` (top-priority constraint tasks for the analytic controller,
        inequalities for the QP controller)."""
        return self._levels

    def task(self, name: str) -> Task:
        """The task ``name`` of the pool (active or not)."""
        for task in self.pool:
            if task.name == name:
                return task
        raise UnknownNameError("task", name, [t.name for t in self.pool])

    def start(self, kin: Kinematics, t: float = 0.0) -> None:
        """Anchor every task's goal at the current state (relative targets); trajectories
        run from ``t`` (s)."""
        for task in self.tasks:
            task.start(kin, t)

    def with_contacts(self, contacts: Sequence[Contact]) -> Stack:
        """The same tasks (goals kept) with other contacts."""
        new = Stack.__new__(Stack)
        new.robot, new.tasks, new._levels = self.robot, self.tasks, self._levels
        new.constraints, new.pool = self.constraints, self.pool
        new.contacts = tuple(c.bind(self.robot) for c in contacts)
        return new

    def with_tasks(self, names: Iterable[str]) -> Stack:
        """The same contacts with the named tasks of the pool active (goals kept; pool
        order). Unknown names raise :class:`UnknownNameError` listing the pool's."""
        wanted = set(names)
        unknown = sorted(wanted - {t.name for t in self.pool})
        if unknown:
            raise UnknownNameError("task", unknown[0], [t.name for t in self.pool])
        new = Stack.__new__(Stack)
        new.robot, new.contacts, new.pool = self.robot, self.contacts, self.pool
        new.tasks = tuple(t for t in self.pool if t.name in wanted)
        new._sort()
        return new
