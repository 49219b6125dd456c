"""Scenario files (TOML): what to simulate, with which contacts and task stack.

A scenario is declarative and deterministic: a run is a pure function of its file and seed.
Built-in scenarios live in ``scenarios/library/*.toml``; users pass a path. Every key is
validated before anything is simulated; errors name the file, the dotted key and what was
expected, with the closest valid names (:class:`ScenarioError`).

Validation has one source of truth per rule: this module checks the file's structure (known
keys, TOML types, finite numbers) and builds the objects through their constructors, which
check the values (a task's priority, a sphere's radius, the gains); their errors carry the
argument's name (:attr:`CrossWBCError.key`), reported here under the dotted key. Names that
depend on the robot (frames, joints, poses, bodies) are checked by :func:`load_scenario`
against the scenario's robot.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.resources
import math
import os
import re
import tomllib
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .builtin import BUILTIN
from .claims import Claim, check_claim_names, parse_claims
from .command import HIERARCHIES
from .contacts import (
    FRICTION_EXPECTED,
    MAX_FRICTION,
    Contact,
    PointContact,
    SurfaceContact,
)
from .criteria import EFFORT_MODELS
from .errors import (
    CrossWBCError,
    InvalidInput,
    InvalidParameter,
    ScenarioError,
    UnknownBody,
    UnknownNameError,
    UnknownScenario,
    closest_names,
    is_number,
)
from .feet import Sole
from .goals import Bound, Sine, Target, Trajectory, Waypoints
from .mjcf import Obstacle
from .policies import Gains
from .robot import Robot, load_robot
from .stack import Stack, State
from .tasks import (
    AngularMomentumTask,
    ComTask,
    ConstraintSpec,
    EffortTask,
    GazeTask,
    JointLimitsTask,
    ObstacleTask,
    OrientationTask,
    PoseSwitch,
    PoseTask,
    PositionTask,
    PostureTask,
    Sphere,
    SwitchingPostureTask,
    Task,
)

if TYPE_CHECKING:
    from .sim import Simulator

# A run longer than this many simulation steps is refused: at 1–4 ms of computation per
# controller and step it would run for hours (500 s of simulated time at dt = 2 ms).
MAX_STEPS = 250_000
# The longest time step: MuJoCo keeps a contact's time constant at least 2 dt (it clamps
# solref), so above 10 ms every contact is softer than MuJoCo's own 20 ms default, at which the
# feet already sink and rock for tens of steps (scenarios/mjcf.py CONTACT_SOLREF: 4 ms = 2 dt at
# the library's 2 ms). The library runs at 2 ms.
MAX_DT = 0.01
# A scenario name becomes a folder (reports/<name>): one safe path component.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")

_TOP = {
    "name": "a name of letters, digits, '.', '_' or '-' (it names the report folder)",
    "description": "a string",
    "robot": 'a robot name or a table { urdf = "path", ... } (docs/scenarios.md, "Robots")',
    "duration": "a duration in seconds (> 0)",
    "dt": f"a time step in seconds in (0, {MAX_DT:g}]",
    "decimation": "simulation steps per control step (int >= 1)",
    "seed": "an integer",
    "initial_pose": "a pose name or { joints = { joint = rad } }",
    "expect": "{ fall = bool or [controllers], reason = str, equivalence = bool, "
    "short_duration = s, claims = [[expect.claims]] }",
    "world": "a table { friction = float }",
    "contacts": "an array of tables [[contacts]]",
    "tasks": "an array of tables [[tasks]]",
    "pushes": "an array of tables [[pushes]]",
    "phases": "an array of tables [[phases]] { start = s, contacts = [frames], tasks = [names] }",
    "compare": "a table { tolerance = float, cond_cutoff = float }",
    "hqp": 'a table { hierarchy = "robust" or "strict" }',
    "thesis": 'a table { figures = ["2.9"], tables = ["3.1"], departs = str }',
}
# A push beyond this (N) is no disturbance to balance against but a numerical hazard: MuJoCo's
# accelerations overflow and every run "falls" at once (a humanoid weighs 0.3-1 kN).
MAX_PUSH = 1e5
EXPECT_KEYS = {"fall", "reason", "equivalence", "claims", "short_duration"}
THESIS_KEYS = {"figures", "tables", "departs"}
# A figure or table of the dissertation: "chapter.number" (chapters 2-7 hold its experiments).
THESIS_NUMBER = re.compile(r"[2-7]\.[1-9]\d?")
_GAINS = {"kp", "kv", "vmax", "amax"}
# "bound" is a key of every motion kind: the task refuses it where it does not apply, with a
# message that says which kinds take one.
_MOTION = {"name", "kind", "priority", "weight", "target", "trajectory", "bound"} | _GAINS
# The keys of each kind: the arguments of its constructor.
_TASK_KEYS = {
    "com": _MOTION | {"axes"},
    "angular_momentum": _MOTION | {"axes"},
    "position": _MOTION | {"frame"},
    "orientation": _MOTION | {"frame"},
    "pose": _MOTION | {"frame"},
    "gaze": _MOTION | {"frame", "axis"},
    "posture": _MOTION | {"joints", "pose"},
    "effort": {"name", "kind", "priority", "weight", "weights", "model", "supports"} | _GAINS,
    "switching_posture": _MOTION | {"joints", "switch"},
    "joint_limits": {"name", "kind", "joints", "margin", "lock_offset"} | _GAINS,
    "obstacle": {"name", "kind", "frames", "sphere", "safety"} | _GAINS,
}
TASK_KINDS = tuple(_TASK_KEYS)  # the ``kind`` values a file's [[tasks]] may take
_CONSTRAINT_KINDS = ("joint_limits", "obstacle")  # the ConstraintSpec kinds: no motion task
_FRAME_TASKS = {
    "position": PositionTask,
    "orientation": OrientationTask,
    "pose": PoseTask,
    "gaze": GazeTask,
}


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
    thesis: Thesis = Thesis()

    def load_robot(self) -> Robot:
        """The scenario's robot (built-in robots are cached per process)."""
        if isinstance(self.robot_spec, str):
            return cached_robot(self.robot_spec)
        with _keyed(self.file, "robot"):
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

    def build_tasks(self) -> list[Task | ConstraintSpec]:
        """New task and constraint objects, as the file declares them (not bound to a robot)."""
        return [build() for build in self._task_builders]

    def to_toml(self) -> str:
        """The scenario as a scenario file (:func:`scenarios.toml_writer.scenario_toml`):
        parsing the text gives the same scenario, whose stacks return the same torques."""
        from .toml_writer import scenario_toml

        return scenario_toml(self)

    def build_stack(self, robot: Robot) -> Stack:
        """A new stack (fresh task objects) for one run; raises :class:`ScenarioError` naming
        the file and key of an unknown frame, joint or pose."""
        tasks = self.build_tasks()
        for i, task in enumerate(tasks):
            with _keyed(self.file, f"tasks[{i}]", robot.name):
                task.bind(robot)
        for i, contact in enumerate(self._contacts):
            with _keyed(self.file, f"contacts[{i}].frame", robot.name):
                contact.bind(robot)
        return self.stack_at(Stack(robot, tasks, self._contacts), 0.0)

    def initial_joints(self, robot: Robot) -> np.ndarray:
        """The joint vector (rad) of the initial pose; raises :class:`ScenarioError` for an
        unknown pose or joint, or an angle beyond the joint's URDF limits."""
        with _keyed(self.file, "initial_pose", robot.name):
            if isinstance(self.initial_pose, str):
                return robot.pose(self.initial_pose)
            with _keyed(self.file, "initial_pose.joints", robot.name):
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
        """A MuJoCo simulation of this scenario's world (timestep, friction, obstacle spheres),
        reset to the initial state."""
        from .sim import Simulator

        sim = Simulator(robot, timestep=self.dt, friction=self.friction, obstacles=self.obstacles)
        state = self.initial_state(robot)
        sim.reset(state.q, state.v)
        return sim

    @property
    def obstacles(self) -> tuple[Obstacle, ...]:
        """The spheres of the scenario's obstacle tasks (MuJoCo mocap bodies colliding with the
        robot)."""
        out = []
        for build in self._task_builders:
            task = build()
            if isinstance(task, ObstacleTask):
                c, _, _ = task.sphere.state(0.0)
                out.append(Obstacle(f"obstacle_{task.name}", task.sphere.radius, tuple(c)))
        return tuple(out)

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


@contextlib.contextmanager
def _keyed(file: str, prefix: str, robot: str = "the robot") -> Iterator[None]:
    """Turn the errors of a constructor or a name lookup into :class:`ScenarioError` at
    ``prefix`` + the argument they name."""
    try:
        yield
    except ScenarioError:
        raise
    except UnknownNameError as err:
        key = _join(prefix, err.key)
        raise ScenarioError(
            file, key, f"a {err.kind} of {robot}", err.name, hint=err.suggestion
        ) from None
    except InvalidParameter as err:
        raise ScenarioError(file, _join(prefix, err.key), err.expected, err.got) from None
    except CrossWBCError as err:  # its message says what is wrong: whole, as the hint
        raise ScenarioError(file, _join(prefix, err.key), "a valid value", hint=str(err)) from None


def _join(prefix: str, key: str | None) -> str:
    if not key or prefix.endswith(f".{key}"):
        return prefix
    return f"{prefix}.{key}" if prefix else key


# -- lookup ------------------------------------------------------------------------------------
def library_names() -> tuple[str, ...]:
    """Names of the built-in scenarios."""
    folder = importlib.resources.files("scenarios.library")
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")))


def load_scenario(path_or_name: str | Path, *, duration: float | None = None) -> Scenario:
    """Load a built-in scenario by name or a TOML file by path (``duration`` overrides), and
    check every name against its robot (:meth:`Scenario.check`)."""
    text, file = _read(path_or_name)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(file, "<syntax>", "valid TOML", str(err)) from err
    scenario = parse_scenario(raw, file=file)
    robot = scenario.load_robot()
    scenario.check(robot)  # unknown names fail here, not mid-run
    check_claim_names(scenario.expect.claims, robot, file=file)
    if duration is not None:
        with _keyed(file, ""):
            scenario = scenario.with_duration(duration)
    return scenario


def _read(path_or_name: str | Path) -> tuple[str, str]:
    if not isinstance(path_or_name, str | os.PathLike):
        raise InvalidInput(
            f"a scenario is a name or a path, got {type(path_or_name).__name__}: {path_or_name!r}"
        )
    p = Path(path_or_name)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ScenarioError(str(p), "<file>", "an existing .toml file")
        try:
            # utf-8-sig: a byte-order mark (which tomllib refuses) is dropped.
            return p.read_bytes().decode("utf-8-sig"), str(p)
        except UnicodeDecodeError as err:
            raise ScenarioError(
                str(p), "<file>", "a UTF-8 text file (TOML)", f"byte {err.start}: {err.reason}"
            ) from None
        except OSError as err:
            raise ScenarioError(str(p), "<file>", "a readable file", err.strerror) from None
    name = str(path_or_name)
    if name not in library_names():
        raise UnknownScenario(name, library_names())
    res = importlib.resources.files("scenarios.library") / f"{name}.toml"
    return res.read_text(), f"scenarios/library/{name}.toml"


# -- parsing -----------------------------------------------------------------------------------
class _Reader:
    """Typed access to a TOML table that reports errors with file and dotted key."""

    def __init__(self, file: str, table: Any, prefix: str, allowed: set[str]):
        self.file, self.table, self.prefix = file, table, prefix
        if not isinstance(table, Mapping):
            raise ScenarioError(file, prefix or "<root>", "a table", table)
        unknown = sorted(set(table) - allowed)
        if unknown:
            close = closest_names(unknown[0], allowed, n=3)
            raise ScenarioError(
                file,
                self.key(unknown[0]),
                "one of the keys " + ", ".join(sorted(allowed)),
                unknown[0],
                hint=f"did you mean {' or '.join(repr(c) for c in close)}?" if close else "",
            )

    def key(self, k: str) -> str:
        return f"{self.prefix}.{k}" if self.prefix else k

    def fail(self, k: str, expected: str, got: object = None) -> ScenarioError:
        return ScenarioError(self.file, self.key(k), expected, got)

    def keyed(self, prefix: str = "") -> contextlib.AbstractContextManager[None]:
        """Constructor errors reported under this table's key (+ ``prefix``)."""
        return _keyed(self.file, _join(self.prefix, prefix))

    def get(self, k: str, kind: type | tuple[type, ...], expected: str, default: Any = ...):
        if k not in self.table:
            if default is ...:
                raise self.fail(k, expected + " (required)")
            return default
        value = self.table[k]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if isinstance(value, bool) and bool not in kinds:
            raise self.fail(k, expected, value)
        if not isinstance(value, kind):
            raise self.fail(k, expected, value)
        return value

    def number(self, k: str, default: Any = ..., *, expected: str = "a finite number"):
        """A finite number (ranges are the constructors' to check)."""
        if k not in self.table and default is not ...:
            return default
        value = self.get(k, (int, float), expected)
        if not math.isfinite(value):
            raise self.fail(k, expected, value)
        return float(value)

    def integer(self, k: str, default: Any = ..., *, expected: str = "an integer"):
        return self.get(k, int, expected, default)

    def names(
        self, k: str, default: Any = ..., *, what: str = "names", empty: bool = False
    ) -> tuple[str, ...] | None:
        """A list of strings, each listed once (a repeated joint is a repeated task row, a
        repeated contact frame a support counted twice), and not empty unless ``empty`` (a
        phase without contacts is free flight; a task over no joints or frames is nothing)."""
        value = self.get(k, list, f"a list of {what}", default)
        if value is None or value is default:
            return value
        if not all(isinstance(x, str) for x in value):
            raise self.fail(k, f"a list of {what}", value)
        if not value and not empty:
            raise self.fail(k, f"a non-empty list of {what}", value)
        repeated = [x for i, x in enumerate(value) if x in value[:i]]
        if repeated:
            raise ScenarioError(
                self.file,
                self.key(k),
                f"a list of {what}, each listed once",
                value,
                hint=f"{repeated[0]!r} is listed twice",
            )
        return tuple(value)

    def vector(self, k: str, length: int | None = None, default: Any = ...):
        """A list of finite numbers (of ``length`` when given)."""
        if k not in self.table and default is not ...:
            return default
        return _vector(self.file, self.key(k), self.get(k, list, _vector_kind(length)), length)


def _vector_kind(length: int | None) -> str:
    return f"a list of {length} finite numbers" if length else "a list of finite numbers"


def _vector(file: str, key: str, value: Any, length: int | None = None) -> tuple[float, ...]:
    if (
        not isinstance(value, list)
        or (length is not None and len(value) != length)
        or not all(is_number(x) and math.isfinite(x) for x in value)
    ):
        raise ScenarioError(file, key, _vector_kind(length), value)
    return tuple(float(x) for x in value)


def parse_scenario(raw: Mapping[str, Any], *, file: str = "<dict>") -> Scenario:
    """Validate a scenario table (as read from TOML) into a :class:`Scenario` (the names
    that depend on the robot are checked by :meth:`Scenario.check`)."""
    top = _Reader(file, raw, "", set(_TOP))
    name = top.get("name", str, _TOP["name"])
    if not NAME_PATTERN.fullmatch(name):
        raise top.fail("name", _TOP["name"], name)
    robot_spec = _parse_robot(file, top)
    dt = top.number("dt", 0.002, expected=_TOP["dt"])
    if not 0 < dt <= MAX_DT:
        raise top.fail("dt", _TOP["dt"], dt)
    decimation = top.integer("decimation", 1, expected=_TOP["decimation"])
    if decimation < 1:
        raise top.fail("decimation", _TOP["decimation"], decimation)
    duration = top.get("duration", (int, float), _TOP["duration"])
    with _keyed(file, ""):
        duration = check_duration(duration, dt, decimation)
    world = _Reader(file, top.get("world", dict, _TOP["world"], {}), "world", {"friction"})
    friction = world.number("friction", 1.0)
    if not 0 < friction <= MAX_FRICTION:
        raise world.fail("friction", FRICTION_EXPECTED, friction)
    cmp = _Reader(
        file, top.get("compare", dict, _TOP["compare"], {}), "compare", {"tolerance", "cond_cutoff"}
    )
    tolerance, cutoff = cmp.number("tolerance", 1e-6), cmp.number("cond_cutoff", 20.0)
    if tolerance <= 0:
        raise cmp.fail("tolerance", "a finite number > 0", tolerance)
    if cutoff <= 1:
        raise cmp.fail("cond_cutoff", "a finite number > 1", cutoff)
    hqp = _Reader(file, top.get("hqp", dict, _TOP["hqp"], {}), "hqp", {"hierarchy"})
    hierarchy = hqp.get("hierarchy", str, " or ".join(HIERARCHIES), "robust")
    if hierarchy not in HIERARCHIES:
        raise hqp.fail("hierarchy", " or ".join(HIERARCHIES), hierarchy)
    contacts = _parse_contacts(file, top.get("contacts", list, _TOP["contacts"], []), friction)
    builders = _parse_tasks(file, top.get("tasks", list, _TOP["tasks"], []), contacts)
    names = [b().name for b in builders]
    pushes = tuple(
        _parse_push(file, p, i) for i, p in enumerate(top.get("pushes", list, _TOP["pushes"], []))
    )
    frames = [c.frame for c in contacts]
    phases = tuple(
        _parse_phase(file, p, i, frames, names)
        for i, p in enumerate(top.get("phases", list, _TOP["phases"], []))
    )
    starts = [p.start for p in phases]
    if starts != sorted(starts):
        raise ScenarioError(file, "phases", "phases in increasing start time", starts)
    expect = parse_expect(
        file,
        top.get("expect", dict, _TOP["expect"], {}),
        horizon=duration,
        tasks=dict(zip(names, (b().kind for b in builders), strict=True)),
        contacts=frames,
    )
    _check_short_duration(file, expect.short_duration, duration, dt, decimation)
    return Scenario(
        name=name,
        file=file,
        description=top.get("description", str, _TOP["description"], ""),
        robot_spec=robot_spec,
        duration=duration,
        dt=dt,
        decimation=decimation,
        seed=top.integer("seed", 0),
        initial_pose=_parse_initial_pose(file, top),
        friction=friction,
        expect=expect,
        tolerance=tolerance,
        cond_cutoff=cutoff,
        hierarchy=hierarchy,
        pushes=pushes,
        phases=phases,
        _contacts=contacts,
        _task_builders=builders,
        thesis=_parse_thesis(file, top),
    )


def parse_expect(
    file: str,
    raw: Any,
    *,
    horizon: float = float("inf"),
    tasks: Mapping[str, str] | None = None,
    contacts: Sequence[str] = (),
) -> Expectation:
    """The ``[expect]`` table (keys :data:`EXPECT_KEYS`); its ``claims`` are parsed by
    :func:`scenarios.claims.parse_claims` against the file's ``tasks`` (name → kind) and
    contact frames, for a run of ``horizon`` seconds."""
    ex = _Reader(file, raw, "expect", EXPECT_KEYS)
    fall = ex.get("fall", (bool, list), "true, false or a list of controller names", False)
    if isinstance(fall, list):
        fall = ex.names("fall", what="controller names (true, false or a list)", empty=True)
    short = ex.number("short_duration", None)
    if short is not None and short <= 0:
        raise ex.fail("short_duration", "a duration in seconds (> 0)", short)
    return Expectation(
        fall=fall,
        equivalence=ex.get("equivalence", bool, "true or false", True),
        reason=ex.get("reason", str, "a string", ""),
        claims=parse_claims(
            ex.table.get("claims", []), file=file, tasks=dict(tasks or {}), contacts=list(contacts)
        ),
        horizon=horizon,
        short_duration=short,
    )


def _check_short_duration(
    file: str, short: float | None, duration: float, dt: float, decimation: int
) -> None:
    """``[expect] short_duration``: a run length like ``duration`` (:func:`check_duration`)
    and no longer than the file's run, which it shortens."""
    if short is None:
        return
    key = "expect.short_duration"
    try:
        check_duration(short, dt, decimation)
    except InvalidParameter as err:
        raise ScenarioError(file, key, err.expected, err.got) from None
    if short > duration:
        raise ScenarioError(
            file, key, f"at most the file's duration ({duration:g} s): it shortens the run", short
        )


def _parse_thesis(file: str, top: _Reader) -> Thesis:
    r = _Reader(file, top.get("thesis", dict, _TOP["thesis"], {}), "thesis", THESIS_KEYS)
    numbers = {}
    for key in ("figures", "tables"):
        expected = f'the dissertation\'s {key} as strings "chapter.number", e.g. ["2.9"]'
        value = r.names(key, (), what=f'{key[:-1]} numbers as strings, e.g. ["2.9"]')
        bad = [v for v in value if not THESIS_NUMBER.fullmatch(v)]
        if bad:
            raise r.fail(key, expected, bad[0])
        numbers[key] = value
    return Thesis(**numbers, departs=r.get("departs", str, "a string", ""))


# The keys of a [robot] table: the arguments of scenarios.load_robot.
ROBOT_KEYS = {
    "urdf": "the path of a URDF file (relative to this file)",
    "base_link": "the URDF's root link (the floating base)",
    "feet": "a list of frames on the feet (soles from their collision geometry)",
    "soles": "a list of tables { frame = name, x = [min, max], y = [min, max], z = m }",
    "standing": "the stand pose: a table { joint = rad } or the name of an SRDF group state",
    "srdf": "the path of an SRDF file (relative to this file): its group states become poses",
    "armature": "a table { joint = kg m^2 } (rotor inertias)",
    "poses": "a table { pose = { joint = rad } }",
}


def _parse_robot(file: str, top: _Reader) -> str | dict[str, Any]:
    """A built-in robot's name, or the ``load_robot`` arguments of a ``[robot]`` table."""
    spec = top.get("robot", (str, dict), _TOP["robot"], "g1")
    if isinstance(spec, str):
        if spec not in BUILTIN:
            raise ScenarioError(
                file,
                "robot",
                "one of " + ", ".join(BUILTIN) + ' or a table { urdf = "path", ... }',
                spec,
                hint=_suggest(spec, BUILTIN),
            )
        return spec
    rr = _Reader(file, spec, "robot", set(ROBOT_KEYS))
    out: dict[str, Any] = {"urdf": _file_path(rr, "urdf", "URDF")}
    if "base_link" in spec:
        out["base_link"] = rr.get("base_link", str, ROBOT_KEYS["base_link"])
    if "feet" in spec:
        out["feet"] = rr.names("feet", what="frames on the feet")
    if "soles" in spec:
        if "feet" in spec:
            raise rr.fail(
                "soles", "soles or feet, not both (feet take their soles from their geometry)"
            )
        out["soles"] = _parse_soles(rr)
    if "srdf" in spec:
        out["srdf"] = _file_path(rr, "srdf", "SRDF")
    if "standing" in spec:
        standing = rr.get("standing", (str, dict), ROBOT_KEYS["standing"])
        out["standing"] = standing if isinstance(standing, str) else _angles(rr, "standing")
    if "armature" in spec:
        ar = _Reader(
            file,
            rr.get("armature", dict, ROBOT_KEYS["armature"]),
            "robot.armature",
            set(spec["armature"]),
        )
        out["armature"] = {
            j: ar.number(j, expected="a rotor inertia in kg m^2 (>= 0)") for j in spec["armature"]
        }
    if "poses" in spec:
        pr = _Reader(
            file, rr.get("poses", dict, ROBOT_KEYS["poses"]), "robot.poses", set(spec["poses"])
        )
        out["poses"] = {name: _angles(pr, name) for name in spec["poses"]}
    return out


def _suggest(name: str, valid: Iterable[str]) -> str:
    close = closest_names(name, valid, n=3)
    return f"did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


def _file_path(r: _Reader, key: str, what: str) -> str:
    """An existing file named by ``key``, relative to the scenario file's folder."""
    path = Path(r.get(key, str, f"the path of the {what} file"))
    if not path.is_absolute():
        path = (Path(r.file).parent / path).resolve()
    if not path.is_file():
        raise r.fail(key, f"an existing {what} file", str(path))
    return str(path)


def _angles(r: _Reader, key: str) -> dict[str, float]:
    """A table ``{ joint = rad }`` under ``key``."""
    table = r.get(key, dict, "a table { joint = rad }")
    jr = _Reader(r.file, table, r.key(key), set(table))
    return {j: jr.number(j, expected="an angle in rad") for j in table}


def _parse_soles(rr: _Reader) -> tuple[Sole, ...]:
    items = rr.get("soles", list, ROBOT_KEYS["soles"])
    if not items:
        raise rr.fail("soles", "a non-empty list of tables { frame, x, y, z }", items)
    soles: list[Sole] = []
    for i, item in enumerate(items):
        sr = _Reader(rr.file, item, f"robot.soles[{i}]", {"frame", "x", "y", "z"})
        frame = sr.get("frame", str, "a frame name")
        if frame in [s.frame for s in soles]:
            raise sr.fail("frame", "a frame without another sole", frame)
        x, y, z = sr.vector("x", 2), sr.vector("y", 2), sr.number("z", 0.0)
        with sr.keyed():
            soles.append(Sole(frame, x, y, z))
    return tuple(soles)


def _parse_initial_pose(file: str, top: _Reader) -> str | dict[str, float]:
    pose = top.get("initial_pose", (str, dict), _TOP["initial_pose"], "stand")
    if isinstance(pose, str):
        return pose
    joints = _Reader(file, pose, "initial_pose", {"joints"}).get(
        "joints", dict, "a table { joint = rad }"
    )
    jr = _Reader(file, joints, "initial_pose.joints", set(joints))
    return {j: jr.number(j, expected="an angle in rad") for j in joints}


def _parse_contacts(file: str, raw: list, friction: float) -> tuple[Contact, ...]:
    contacts: list[Contact] = []
    for i, item in enumerate(raw):
        r = _Reader(file, item, f"contacts[{i}]", {"frame", "kind", "friction", "min_force"})
        frame = r.get("frame", str, "a frame name")
        if frame in [c.frame for c in contacts]:
            raise r.fail("frame", "a frame not used by another contact", frame)
        kind = r.get("kind", str, "surface or point", "surface")
        cls = {"surface": SurfaceContact, "point": PointContact}.get(kind)
        if cls is None:
            raise r.fail("kind", "surface or point", kind)
        with r.keyed():
            contacts.append(
                cls(
                    frame,
                    friction=r.number("friction", friction),
                    min_force=r.number("min_force", 0.0),
                )
            )
    return tuple(contacts)


def _parse_phase(file: str, raw: Any, i: int, frames: list[str], tasks: list[str]) -> Phase:
    r = _Reader(file, raw, f"phases[{i}]", {"start", "contacts", "tasks"})
    listed: dict[str, tuple[str, ...] | None] = {}
    for key, valid, what in (("contacts", frames, "contact frames"), ("tasks", tasks, "tasks")):
        names = r.names(key, None, what=what, empty=True)
        for name in names or ():
            if name not in valid:
                raise r.fail(key, f"{what} declared in [[{key}]]: " + ", ".join(valid), name)
        listed[key] = names
    start = r.number("start", expected="a time in seconds >= 0")
    if start < 0:
        raise r.fail("start", "a time in seconds >= 0", start)
    return Phase(start=start, contacts=listed["contacts"], tasks=listed["tasks"])


def _parse_push(file: str, raw: Any, i: int) -> Push:
    r = _Reader(file, raw, f"pushes[{i}]", {"body", "start", "duration", "force"})
    start = r.number("start", expected="a time in seconds >= 0")
    duration = r.number("duration", expected="a duration in seconds > 0")
    if start < 0:
        raise r.fail("start", "a time in seconds >= 0", start)
    if duration <= 0:
        raise r.fail("duration", "a duration in seconds > 0", duration)
    force = r.vector("force", 3)
    if max(map(abs, force)) > MAX_PUSH or float(np.linalg.norm(force)) > MAX_PUSH:
        raise r.fail("force", f"a force of at most {MAX_PUSH:g} N", list(force))
    return Push(body=r.get("body", str, "a body name"), start=start, duration=duration, force=force)


def _parse_switch(r: _Reader) -> PoseSwitch:
    expected = "a table { frame, threshold, below = pose, above = pose, axis, hysteresis }"
    sr = _Reader(
        r.file,
        r.get("switch", dict, expected),
        r.key("switch"),
        {"frame", "threshold", "below", "above", "axis", "hysteresis"},
    )
    axis = sr.get("axis", str, "x, y or z", "z")
    if axis not in ("x", "y", "z"):
        raise sr.fail("axis", "x, y or z", axis)
    hysteresis = sr.number("hysteresis", 0.0)
    if hysteresis < 0:
        raise sr.fail("hysteresis", "a distance in m (>= 0)", hysteresis)
    return PoseSwitch(
        frame=sr.get("frame", str, "a frame name"),
        threshold=sr.number("threshold"),
        below=sr.get("below", str, "a pose name"),
        above=sr.get("above", str, "a pose name"),
        axis=axis,
        hysteresis=hysteresis,
    )


def _parse_trajectory(r: _Reader) -> Trajectory | None:
    raw = r.get("trajectory", dict, "a table { kind = sine | waypoints, ... }", None)
    if raw is None:
        return None
    kind = raw.get("kind")
    key = r.key("trajectory")
    if kind == "sine":
        tr = _Reader(
            r.file, raw, key, {"kind", "amplitude", "frequency", "centre", "phase", "ramp"}
        )
        with tr.keyed():
            return Sine(
                amplitude=tr.vector("amplitude"),
                frequency=tr.number("frequency"),
                centre=tr.vector("centre", None, None),
                phase=tr.number("phase", 0.0),
                ramp=tr.number("ramp", 0.0),
            )
    if kind == "waypoints":
        tr = _Reader(r.file, raw, key, {"kind", "times", "points"})
        times = tr.vector("times")
        points = tr.get("points", list, "a list of lists of finite numbers")
        rows = tuple(_vector(r.file, f"{key}.points[{j}]", p) for j, p in enumerate(points))
        with tr.keyed():
            return Waypoints(times=times, points=rows)
    raise r.fail("trajectory.kind", "sine or waypoints", kind)


def _parse_target(r: _Reader) -> Target | None:
    raw = r.get(
        "target", (dict, list), "{ relative = [...] }, { absolute = [...] } or a list", None
    )
    if raw is None:
        return None
    if isinstance(raw, list):  # the plain list is the absolute target, under its own key
        try:
            return Target(absolute=r.vector("target"))
        except InvalidParameter as err:
            raise r.fail("target", err.expected, err.got) from None
    tr = _Reader(r.file, raw, r.key("target"), {"relative", "absolute"})
    if ("relative" in raw) == ("absolute" in raw):
        raise r.fail("target", "exactly one of relative or absolute", raw)
    key = "relative" if "relative" in raw else "absolute"
    with tr.keyed():
        return Target(**{key: tr.vector(key)})


def _parse_bound(r: _Reader) -> Bound | None:
    """``bound = { lower = [...], upper = [...] }`` (either side may be left out; ``inf`` and
    ``-inf`` are numbers in TOML)."""
    raw = r.get("bound", dict, "a table { lower = [...], upper = [...] }", None)
    if raw is None:
        return None
    br = _Reader(r.file, raw, r.key("bound"), {"lower", "upper"})
    if not raw:
        raise r.fail("bound", "a table with lower, upper or both", raw)
    sides = {}
    for side in ("lower", "upper"):
        value = br.get(side, list, "a list of numbers (inf and -inf allowed)", None)
        if value is not None and not all(is_number(x) for x in value):
            raise br.fail(side, "a list of numbers (inf and -inf allowed)", value)
        sides[side] = None if value is None else tuple(float(x) for x in value)
    with br.keyed():
        return Bound(**sides)


def _parse_gains(r: _Reader, default_kp: float) -> Gains:
    with r.keyed():
        return Gains(
            kp=r.number("kp", default_kp),
            kv=r.number("kv", None),
            vmax=r.number("vmax", None),
            amax=r.number("amax", None),
        )


def _parse_tasks(
    file: str, raw: list, contacts: tuple[Contact, ...] = ()
) -> tuple[Callable[[], Task | ConstraintSpec], ...]:
    builders = tuple(_parse_task(file, t, i, contacts) for i, t in enumerate(raw))
    specs = [b() for b in builders]
    if not any(isinstance(s, Task) for s in specs):
        raise ScenarioError(
            file,
            "tasks",
            "at least one motion task [[tasks]] ("
            + ", ".join(k for k in TASK_KINDS if k not in _CONSTRAINT_KINDS)
            + ")",
            [s.kind for s in specs] or None,
        )
    names = [s.name for s in specs]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise ScenarioError(file, f"tasks[{i}].name", "a name not used by another task", n)
    return builders


def _parse_task(
    file: str, raw: Any, i: int, contacts: tuple[Contact, ...] = ()
) -> Callable[[], Task | ConstraintSpec]:
    """A builder of fresh task objects (each run anchors its own goals), validated now."""
    prefix = f"tasks[{i}]"
    if not isinstance(raw, Mapping):
        raise ScenarioError(file, prefix, "a table", raw)
    kind = raw.get("kind")
    if not isinstance(kind, str) or kind not in _TASK_KEYS:
        close = closest_names(kind, _TASK_KEYS, n=3) if isinstance(kind, str) else []
        raise ScenarioError(
            file,
            f"{prefix}.kind",
            "one of " + ", ".join(_TASK_KEYS),
            kind,
            hint=f"did you mean {' or '.join(repr(c) for c in close)}?" if close else "",
        )
    r = _Reader(file, raw, prefix, _TASK_KEYS[kind])
    name = r.get("name", str, "a task name")
    constraint = kind in _CONSTRAINT_KINDS
    default_kp = 400.0 if constraint else 10.0 if kind == "angular_momentum" else 100.0
    args: dict[str, Any] = {"gains": _parse_gains(r, default_kp)}
    if not constraint:
        args["priority"] = r.integer("priority", 1, expected="an integer >= 1")
        args["weight"] = r.number("weight", 1.0)
    if kind != "effort" and not constraint:
        args["target"] = _parse_target(r)
        args["trajectory"] = _parse_trajectory(r)
        bound = _parse_bound(r)
        if bound is not None:  # only the kinds that take one (the others refuse it)
            args["bound"] = bound
    cls: type[Task] | type[ConstraintSpec]
    if kind in ("com", "angular_momentum"):
        cls = ComTask if kind == "com" else AngularMomentumTask
        args["axes"] = r.get("axes", str, "a subset of 'xyz'", "xyz")
    elif kind in _FRAME_TASKS:
        cls = _FRAME_TASKS[kind]
        args["frame"] = r.get("frame", str, "a frame name")
        if kind == "gaze":
            args["axis"] = r.get("axis", str, "x, y or z", "z")
    elif kind == "switching_posture":
        cls = SwitchingPostureTask
        args["joints"] = r.names("joints", None, what="joint names")
        args["rule"] = _parse_switch(r)
    elif kind == "posture":
        cls = PostureTask
        args["joints"] = r.names("joints", None, what="joint names")
        pose = r.get("pose", (str, dict), "a pose name or { joint = rad }", None)
        if isinstance(pose, dict):
            pr = _Reader(file, pose, r.key("pose"), set(pose))
            pose = {j: pr.number(j, expected="an angle in rad") for j in pose}
        args["pose"] = pose
    elif kind == "joint_limits":
        cls = JointLimitsTask
        args["joints"] = r.names("joints", None, what="joint names")
        args["margin"] = r.number("margin", 0.1)
        args["lock_offset"] = r.number("lock_offset", 0.05)
    elif kind == "obstacle":
        cls = ObstacleTask
        args["frames"] = r.names("frames", what="frame names")
        sr = _Reader(
            file,
            r.get("sphere", dict, "a table { centre, radius, ... }"),
            r.key("sphere"),
            {"centre", "radius", "velocity", "amplitude", "frequency"},
        )
        with sr.keyed():
            args["sphere"] = Sphere(
                centre=sr.vector("centre", 3),
                radius=sr.number("radius"),
                velocity=sr.vector("velocity", 3, (0.0, 0.0, 0.0)),
                amplitude=sr.vector("amplitude", 3, (0.0, 0.0, 0.0)),
                frequency=sr.number("frequency", 0.0),
            )
        args["safety"] = r.number("safety", 0.05)
    else:
        cls = EffortTask
        weights = r.get("weights", dict, "a table { joint = weight }", {})
        wr = _Reader(file, weights, r.key("weights"), set(weights))
        args["weights"] = {j: wr.number(j) for j in weights}
        args["model"] = r.get("model", str, "one of " + ", ".join(EFFORT_MODELS), "support")
        if args["model"] not in EFFORT_MODELS:
            raise r.fail("model", "one of " + ", ".join(EFFORT_MODELS), args["model"])
        frames = [c.frame for c in contacts]
        supports = r.names("supports", tuple(frames), what="contact frames")
        for frame in supports:
            if frame not in frames:
                raise r.fail(
                    "supports", "contact frames of [[contacts]]: " + ", ".join(frames), frame
                )
        args["supports"] = tuple(c for c in contacts if c.frame in supports)

    def build() -> Task | ConstraintSpec:
        with _keyed(file, prefix):
            return cls(name, **args)

    build()  # validate now, not at run time
    return build
