"""A parsed scenario: what to simulate, with which contacts and task stack, and what it shows.

A scenario is declarative and deterministic: a run is a pure function of its file and seed.
:class:`Scenario` holds what a file declares (:mod:`scenarios.toml_reader` reads it) and builds
what a run needs: fresh stacks (the goals anchor at their start), the initial state, the MuJoCo
world. :meth:`Scenario.to_toml` writes it back (:func:`scenario_table`), and
:func:`write_scenario` writes a scenario or a Python stack to a file.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .behavior import Action, Behavior, behavior_table, phases_behavior
from .claims import Claim
from .constraint_reader import constraint_tables
from .contacts import Contact, ForceRamp
from .errors import InvalidInput, InvalidParameter, ScenarioError, UnknownBody
from .limits import default_constraints
from .mjcf import Obstacle
from .robot import Robot, load_robot
from .sim import Simulator
from .stack import Stack, State, stack_toml
from .tasks import ConstraintSpec, ObstacleTask, Task
from .toml_table import keyed
from .toml_writer import (
    INLINE,
    Table,
    claim_table,
    contact_table,
    dumps,
    initial_pose_table,
    object_table,
    robot_table,
    task_table,
)
from .world import WorldObject

# A run longer than this many simulation steps is refused: at 1–4 ms of computation per
# controller and step it would run for hours (500 s of simulated time at dt = 2 ms).
MAX_STEPS = 250_000


@dataclass(frozen=True)
class Push:
    """An external force (N, world) on a body's CoM from ``start`` for ``duration`` s."""

    body: str
    start: float
    duration: float
    force: tuple[float, float, float]

    def active(self, t: float) -> bool:
        return self.start <= t < self.start + self.duration


@dataclass(frozen=True)
class Phase:
    """From ``start`` (s) on, only the listed contact frames are in contact (a subset of the
    scenario's ``[[contacts]]``; an empty list is free flight) and only the listed tasks are
    active (names from ``[[tasks]]``). ``None`` (the key omitted) means all of them. A task
    that becomes active starts then: relative targets anchor, trajectories run from the
    phase's start."""

    start: float
    contacts: tuple[str, ...] | None = None
    tasks: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Expectation:
    """What a scenario is meant to show: a fall, or steps where the controllers differ.

    ``fall`` is ``True`` (every controller falls), ``False``, or the names of the
    controllers meant to fall (e.g. ``("analytic",)`` where only the QP respects a limit).
    ``claims`` are the checkable statements of :mod:`scenarios.claims`; ``horizon`` (s) is
    the duration they were written for (the file's: the end of their default window), and
    ``short_duration`` (s) the shortened run that still shows them (tests, quick checks).
    """

    fall: bool | tuple[str, ...] = False
    equivalence: bool = True
    reason: str = ""
    claims: tuple[Claim, ...] = ()
    horizon: float = float("inf")
    short_duration: float | None = None

    def falls(self, controller: str) -> bool:
        """Whether ``controller`` (a name as given to ``--controllers``, variant included) is
        meant to fall in this scenario."""
        return self.fall is True or (isinstance(self.fall, tuple) and controller in self.fall)


@dataclass(frozen=True)
class Thesis:
    """What a scenario reproduces of the dissertation (the optional ``[thesis]`` table): the
    numbers of its figures and tables (``"2.9"``), and in a sentence how the scenario departs
    from them (robot, gains, durations, what it adds). The documentation's experiments page is
    generated from it."""

    figures: tuple[str, ...] = ()
    tables: tuple[str, ...] = ()
    departs: str = ""


@dataclass(frozen=True)
class Scenario:
    """A parsed, validated scenario. Build fresh stacks with :meth:`build_stack` per run
    (tasks anchor their goals at their start)."""

    name: str
    file: str
    description: str
    robot_spec: str | Mapping[str, Any]
    duration: float
    dt: float
    decimation: int
    seed: int
    initial_pose: str | Mapping[str, float]
    friction: float
    expect: Expectation
    tolerance: float
    cond_cutoff: float
    hierarchy: str
    pushes: tuple[Push, ...]
    phases: tuple[Phase, ...]
    _contacts: tuple[Contact, ...] = field(repr=False)
    _task_builders: tuple[Callable[[], Task | ConstraintSpec], ...] = field(repr=False)
    _constraint_builder: Callable[[], tuple[ConstraintSpec, ...]] = field(
        default=default_constraints, repr=False
    )
    thesis: Thesis = Thesis()
    objects: tuple[WorldObject, ...] = ()
    behavior: Behavior | None = None  # the [behavior] table (None: the phases')

    def load_robot(self) -> Robot:
        """The scenario's robot (built-in robots are cached per process)."""
        if isinstance(self.robot_spec, str):
            return cached_robot(self.robot_spec)
        with keyed(self.file, "robot"):
            return load_robot(**self.robot_spec)

    @property
    def contacts(self) -> tuple[Contact, ...]:
        """All contacts the scenario declares (in force at t = 0 unless a phase says other)."""
        return self._contacts

    def phase_at(self, t: float) -> Phase | None:
        """The phase in force at time ``t`` (s); None before the first one."""
        current = None
        for phase in self.phases:
            if t >= phase.start:
                current = phase
        return current

    def contacts_at(self, t: float) -> tuple[Contact, ...]:
        """The contacts in force at time ``t`` (s) according to the phases."""
        phase = self.phase_at(t)
        if phase is None or phase.contacts is None:
            return self._contacts
        return tuple(c for c in self._contacts if c.frame in phase.contacts)

    def stack_at(self, stack: Stack, t: float) -> Stack:
        """The view of ``stack`` (built by :meth:`build_stack`) in force at ``t``: the
        phase's contacts and active tasks (goals kept)."""
        phase = self.phase_at(t)
        view = stack.with_contacts(self.contacts_at(t))
        if phase is None or phase.tasks is None:
            return view.with_tasks(task.name for task in stack.pool)
        return view.with_tasks(phase.tasks)

    def state_machine(self) -> Behavior:
        """The scenario's behavior: its ``[behavior]``, else its phases'
        (:func:`scenarios.behavior.phases_behavior`)."""
        return self.behavior if self.behavior is not None else phases_behavior(self.phases)

    def stack_for(
        self, stack: Stack, action: Action, ramps: Mapping[str, ForceRamp] | None = None
    ) -> Stack:
        """The view of ``stack`` (built by :meth:`build_stack`) in force in ``action``: its
        contacts and active tasks (goals kept); the contacts in ``ramps`` (frame → ramp) with
        their normal-force ramp."""
        contacts = self._contacts
        if action.contacts is not None:
            contacts = tuple(c for c in contacts if c.frame in action.contacts)
        if ramps:
            contacts = tuple(
                replace(c, ramp=ramps[c.frame]) if c.frame in ramps else c for c in contacts
            )
        view = stack.with_contacts(contacts)
        if action.tasks is None:
            return view.with_tasks(task.name for task in stack.pool)
        return view.with_tasks(action.tasks)

    def build_tasks(self) -> list[Task | ConstraintSpec]:
        """New task and constraint objects, as the file declares them (not bound to a robot)."""
        return [build() for build in self._task_builders]

    def build_constraints(self) -> tuple[ConstraintSpec, ...]:
        """New constraint items, as the file's ``[[constraints]]`` declare them on top of
        the defaults (not bound to a robot)."""
        return self._constraint_builder()

    def to_toml(self) -> str:
        """The scenario as a scenario file (:func:`scenario_toml`):
        parsing the text gives the same scenario, whose stacks return the same torques."""
        return scenario_toml(self)

    def build_stack(self, robot: Robot) -> Stack:
        """A new stack (fresh task objects) for one run; raises :class:`ScenarioError` naming
        the file and key of an unknown frame, joint or pose."""
        for i, obj in enumerate(self.objects):
            with keyed(self.file, f"world.objects[{i}]", robot.name):
                obj.bind(robot)
        tasks = self.build_tasks()
        for i, task in enumerate(tasks):
            with keyed(self.file, f"tasks[{i}]", robot.name):
                task.bind(robot)
        for i, contact in enumerate(self._contacts):
            with keyed(self.file, f"contacts[{i}].frame", robot.name):
                contact.bind(robot)
        items = self.build_constraints()
        for item in items:
            with keyed(self.file, "constraints", robot.name):
                item.bind(robot)
        return self.stack_at(Stack(robot, tasks, self._contacts, constraints=items), 0.0)

    def initial_joints(self, robot: Robot) -> np.ndarray:
        """The joint vector (rad) of the initial pose; raises :class:`ScenarioError` for an
        unknown pose or joint, or an angle beyond the joint's URDF limits."""
        with keyed(self.file, "initial_pose", robot.name):
            if isinstance(self.initial_pose, str):
                return robot.pose(self.initial_pose)
            with keyed(self.file, "initial_pose.joints", robot.name):
                q = robot.joint_vector(self.initial_pose, base=robot.pose("stand"))
        self._check_limits(robot, self.initial_pose)
        return q

    def _check_limits(self, robot: Robot, angles: Mapping[str, float]) -> None:
        """A start beyond a joint's limits is a pose the robot cannot take: the simulation
        would push it back at once and the limit handling start saturated."""
        for joint, angle in angles.items():
            i = robot.joint_index(joint)
            lo, hi = robot.q_min[i], robot.q_max[i]
            if not lo <= angle <= hi:
                raise ScenarioError(
                    self.file,
                    f"initial_pose.joints.{joint}",
                    f"an angle within {joint}'s URDF limits [{lo:.4g}, {hi:.4g}] rad",
                    angle,
                )

    def initial_state(self, robot: Robot) -> State:
        """Standing on the floor in the initial pose, at rest, t = 0."""
        joints = self.initial_joints(robot)
        return State(robot.standing_configuration(joints), np.zeros(robot.nv), 0.0)

    def check(self, robot: Robot) -> None:
        """Every name against ``robot`` (tasks, contacts, initial pose, pushed bodies): what
        :func:`load_scenario` runs so that nothing fails after simulating has started."""
        self.build_stack(robot)
        self.initial_joints(robot)
        if self.pushes:
            model = robot.mj_model
            bodies = [model.body(i).name for i in range(1, model.nbody)]
            for i, push in enumerate(self.pushes):
                if push.body not in bodies:
                    err = UnknownBody(push.body, bodies)
                    raise ScenarioError(
                        self.file,
                        f"pushes[{i}].body",
                        f"a body of {robot.name}",
                        push.body,
                        hint=err.suggestion,
                    )

    def make_simulator(self, robot: Robot) -> Simulator:
        """A MuJoCo simulation of this scenario's world (timestep, friction, obstacle spheres,
        world objects and the contact spheres of the contacts off the feet), reset to the
        initial state."""
        sim = Simulator(
            robot,
            timestep=self.dt,
            friction=self.friction,
            obstacles=self.obstacles,
            objects=self.objects,
            moving=self.moving_objects,
            contacts=[c.bind(robot) for c in self._contacts],
        )
        state = self.initial_state(robot)
        sim.reset(state.q, state.v)
        return sim

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """The spheres of their own of the scenario's obstacle tasks, in ``[[tasks]]`` or
        ``[[constraints]]`` (MuJoCo mocap bodies colliding with the robot); a sphere that is
        a world object is among :attr:`moving_objects`."""
        out = []
        for task in self._obstacle_tasks():
            if task.sphere.object is None:
                c, _, _ = task.sphere.state(0.0)
                out.append(Obstacle(task.body, task.sphere.radius, tuple(c)))
        return tuple(out)

    @property
    def moving_objects(self) -> tuple[str, ...]:
        """The world objects an obstacle task moves (its sphere is one of them)."""
        return tuple(t.sphere.object for t in self._obstacle_tasks() if t.sphere.object)

    def _obstacle_tasks(self) -> list[ObstacleTask]:
        items = (*self.build_tasks(), *self.build_constraints())
        return [t for t in items if isinstance(t, ObstacleTask)]

    @property
    def steps(self) -> int:
        """Simulation steps of a full run."""
        return round(self.duration / self.dt)

    def with_duration(self, duration: float) -> Scenario:
        """The same scenario run for ``duration`` s; raises :class:`InvalidParameter` (key
        ``duration``) when it gives no control step or more than :data:`MAX_STEPS`."""
        return replace(self, duration=check_duration(duration, self.dt, self.decimation))


def check_duration(duration: object, dt: float, decimation: int) -> float:
    """A run length (s): finite, at least one control step (dt·decimation) and at most
    :data:`MAX_STEPS` simulation steps."""
    owner = "scenario"
    if (
        not isinstance(duration, int | float)
        or isinstance(duration, bool)
        or not math.isfinite(duration)
        or duration <= 0
    ):
        raise InvalidParameter(owner, "duration", "a finite number of seconds > 0", duration)
    steps = duration / dt
    if math.isfinite(steps) and round(steps) < decimation:
        raise InvalidParameter(
            owner,
            "duration",
            f"at least one control step ({dt * decimation:g} s at dt = {dt:g} s)",
            duration,
        )
    if not math.isfinite(steps) or steps > MAX_STEPS:
        raise InvalidParameter(
            owner,
            "duration",
            f"at most {MAX_STEPS} simulation steps ({MAX_STEPS * dt:g} s at dt = {dt:g} s)",
            duration,
        )
    return float(duration)


@functools.cache
def cached_robot(name: str) -> Robot:
    """A built-in robot, loaded once per process (scenarios and benchmarks share it)."""
    return load_robot(name)


# -- the file form ------------------------------------------------------------------------------
# Top-level arrays (of tables) left out when empty: an empty one is the parser's default.
_OPTIONAL_ARRAYS = ("contacts", "constraints", "phases", "pushes")


def scenario_toml(scenario: Scenario) -> str:
    """The TOML text of a parsed scenario (:meth:`Scenario.to_toml`)."""
    return dumps(scenario_table(scenario), inline=INLINE)


def scenario_table(scenario: Scenario) -> Table:
    """A scenario as the table a scenario file parses to (``tomllib.loads``)."""
    s = scenario
    table: Table = {
        "name": s.name,
        "description": s.description,
        "robot": s.robot_spec if isinstance(s.robot_spec, str) else robot_table(s.robot_spec),
        "duration": s.duration,
        "dt": s.dt,
        "decimation": s.decimation,
        "seed": s.seed,
        "initial_pose": initial_pose_table(s.initial_pose),
        "world": _world_table(s),
        "expect": _expect_table(s),
        "compare": {"tolerance": s.tolerance, "cond_cutoff": s.cond_cutoff},
        "hqp": {"hierarchy": s.hierarchy},
        "thesis": _thesis_table(s),
        "contacts": [contact_table(c) for c in s.contacts],
        "tasks": [task_table(t, s.contacts) for t in s.build_tasks()],
        "constraints": constraint_tables(s.build_constraints()),
        "phases": [_phase_table(p) for p in s.phases],
        "behavior": {} if s.behavior is None else behavior_table(s.behavior),
        "pushes": [
            {"body": p.body, "start": p.start, "duration": p.duration, "force": list(p.force)}
            for p in s.pushes
        ],
    }
    return {
        k: v
        for k, v in table.items()
        if (v != [] or k not in _OPTIONAL_ARRAYS) and (v != {} or k not in ("thesis", "behavior"))
    }


def _world_table(s: Scenario) -> Table:
    """``[world]``: the friction, and ``[[world.objects]]`` when there are objects."""
    table: Table = {"friction": s.friction}
    if s.objects:
        table["objects"] = [object_table(o) for o in s.objects]
    return table


def _thesis_table(s: Scenario) -> Table:
    """``[thesis]`` without its empty keys (the parser's defaults); ``{}`` when all are."""
    t = s.thesis
    table = {"figures": list(t.figures), "tables": list(t.tables), "departs": t.departs}
    return {k: v for k, v in table.items() if v}


def _expect_table(scenario: Scenario) -> Table:
    ex = scenario.expect
    table: Table = {
        "fall": ex.fall if isinstance(ex.fall, bool) else list(ex.fall),
        "equivalence": ex.equivalence,
        "reason": ex.reason,
    }
    if ex.short_duration is not None:
        table["short_duration"] = ex.short_duration
    if ex.claims:
        table["claims"] = [claim_table(c) for c in ex.claims]
    return table


def _phase_table(phase) -> Table:
    table: Table = {"start": phase.start}
    if phase.contacts is not None:
        table["contacts"] = list(phase.contacts)
    if phase.tasks is not None:
        table["tasks"] = list(phase.tasks)
    return table


def write_scenario(source: Scenario | Stack, path: str | os.PathLike, **settings: Any) -> Path:
    """Write ``source`` to ``path`` as a scenario file (UTF-8): a :class:`~scenarios.Scenario`
    as it is (:func:`scenario_toml`), a :class:`~scenarios.Stack` with the run ``settings``,
    the keyword arguments of :meth:`Stack.to_toml` (``name=``, ``duration=`` required).
    Returns the path."""
    if isinstance(source, Scenario):
        if settings:
            raise InvalidInput(
                f"write_scenario(scenario, path) takes no settings, got {sorted(settings)}"
            )
        text = scenario_toml(source)
    else:
        text = stack_toml(source, **settings)
    out = Path(path)
    out.write_text(text, encoding="utf-8")
    return out
