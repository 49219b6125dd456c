"""Scenario files (TOML): what to simulate, with which contacts and task stack.

A scenario is declarative and deterministic: a run is a pure function of its file and seed.
Built-in scenarios live in ``scenarios/library/*.toml``; users pass a path. Every key is
validated; errors name the file, the key and what was expected (:class:`ScenarioError`).
"""

from __future__ import annotations

import functools
import importlib.resources
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .builtin import BUILTIN
from .claims import Claim, check_claim_names, parse_claims
from .contacts import Contact, PointContact, SurfaceContact
from .criteria import EFFORT_MODELS
from .errors import CrossWBCError, ScenarioError, UnknownScenario
from .goals import Sine, Target, Trajectory, Waypoints
from .mjcf import Obstacle
from .policies import Gains
from .robot import Robot, load_robot
from .sim import Simulator
from .stack import Stack, State
from .tasks import (
    ComTask,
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

_TOP = {
    "name": "a string",
    "description": "a string",
    "robot": 'a robot name or { urdf = "path", base_link = "link" }',
    "duration": "a duration in seconds (> 0)",
    "dt": "a time step in seconds (> 0)",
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
}
_TASK_COMMON = {
    "name",
    "kind",
    "priority",
    "kp",
    "kv",
    "vmax",
    "amax",
    "weight",
    "target",
    "trajectory",
}
_TASK_KEYS = {
    "com": {"axes"},
    "position": {"frame"},
    "orientation": {"frame"},
    "pose": {"frame"},
    "gaze": {"frame", "axis"},
    "posture": {"joints", "pose"},
    "joint_limits": {"joints", "margin", "lock_offset"},
    "obstacle": {"frames", "sphere", "safety"},
    "effort": {"weights", "model", "supports"},
    "switching_posture": {"joints", "switch"},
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
        """Whether ``controller`` is meant to fall in this scenario."""
        return self.fall is True or (isinstance(self.fall, tuple) and controller in self.fall)


@dataclass(frozen=True)
class Scenario:
    """A parsed, validated scenario. Build fresh stacks with :meth:`build_stack` per run
    (tasks anchor their goals at their start)."""

    name: str
    file: str
    description: str
    robot_spec: str | Mapping[str, str]
    duration: float
    dt: float
    decimation: int
    seed: int
    initial_pose: str | Mapping[str, float]
    friction: float
    expect: Expectation
    tolerance: float
    cond_cutoff: float
    pushes: tuple[Push, ...]
    phases: tuple[Phase, ...]
    _contacts: tuple[Contact, ...] = field(repr=False)
    _task_builders: tuple[Callable[[], Task], ...] = field(repr=False)

    def load_robot(self) -> Robot:
        """The scenario's robot (built-in robots are cached per process)."""
        if isinstance(self.robot_spec, str):
            return _cached_robot(self.robot_spec)
        return load_robot(urdf=self.robot_spec["urdf"], base_link=self.robot_spec["base_link"])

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

    def build_stack(self, robot: Robot) -> Stack:
        """A new stack (fresh task objects) for one run; raises on unknown frames/joints with
        the file and key named."""
        tasks = [build() for build in self._task_builders]
        for i, task in enumerate(tasks):
            try:
                task.bind(robot)
            except CrossWBCError as err:
                raise ScenarioError(
                    self.file, f"tasks[{i}]", f"names valid on {robot.name}", str(err)
                ) from err
        for i, contact in enumerate(self._contacts):
            try:
                contact.bind(robot)
            except CrossWBCError as err:
                raise ScenarioError(
                    self.file, f"contacts[{i}]", f"a frame of {robot.name}", str(err)
                ) from err
        try:
            return self.stack_at(Stack(robot, tasks, self._contacts), 0.0)
        except CrossWBCError as err:
            raise ScenarioError(self.file, "tasks", "a valid stack", str(err)) from err

    def initial_state(self, robot: Robot) -> State:
        """Standing on the floor in the initial pose, at rest, t = 0."""
        if isinstance(self.initial_pose, str):
            joints = robot.pose(self.initial_pose)
        else:
            joints = robot.joint_vector(self.initial_pose, base=robot.pose("stand"))
        return State(robot.standing_configuration(joints), np.zeros(robot.nv), 0.0)

    def make_simulator(self, robot: Robot) -> Simulator:
        """A MuJoCo simulation of this scenario's world (timestep, friction, obstacle spheres),
        reset to the initial state."""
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
        return round(self.duration / self.dt)


@functools.cache
def _cached_robot(name: str) -> Robot:
    return load_robot(name)


# -- lookup ------------------------------------------------------------------------------------
def library_names() -> tuple[str, ...]:
    """Names of the built-in scenarios."""
    folder = importlib.resources.files("scenarios.library")
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")))


def load_scenario(path_or_name: str | Path, *, duration: float | None = None) -> Scenario:
    """Load a built-in scenario by name or a TOML file by path (``duration`` overrides)."""
    text, file = _read(path_or_name)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(file, "<syntax>", "valid TOML", str(err)) from err
    scenario = parse_scenario(raw, file=file)
    robot = scenario.load_robot()
    scenario.build_stack(robot)  # unknown frames/joints fail here, not mid-run
    check_claim_names(scenario.expect.claims, robot, file=file)
    if duration is not None:
        if duration <= 0:
            raise ScenarioError(file, "duration", "a duration in seconds (> 0)", duration)
        scenario = replace(scenario, duration=float(duration))
    return scenario


def _read(path_or_name: str | Path) -> tuple[str, str]:
    p = Path(path_or_name)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ScenarioError(str(p), "<file>", "an existing .toml file")
        return p.read_text(), str(p)
    name = str(path_or_name)
    if name not in library_names():
        raise UnknownScenario(name, library_names())
    res = importlib.resources.files("scenarios.library") / f"{name}.toml"
    return res.read_text(), f"scenarios/library/{name}.toml"


# -- parsing -----------------------------------------------------------------------------------
class _Reader:
    """Typed access to a TOML table that reports errors with file and dotted key."""

    def __init__(self, file: str, table: Mapping[str, Any], prefix: str, allowed: set[str]):
        self.file, self.table, self.prefix = file, table, prefix
        if not isinstance(table, Mapping):
            raise ScenarioError(file, prefix or "<root>", "a table", table)
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise ScenarioError(
                file,
                self.key(unknown[0]),
                "one of the keys " + ", ".join(sorted(allowed)),
                unknown[0],
            )

    def key(self, k: str) -> str:
        return f"{self.prefix}.{k}" if self.prefix else k

    def fail(self, k: str, expected: str, got: object = None) -> ScenarioError:
        return ScenarioError(self.file, self.key(k), expected, got)

    def get(self, k: str, kind: type | tuple[type, ...], expected: str, default: Any = ...):
        if k not in self.table:
            if default is ...:
                raise self.fail(k, expected + " (required)")
            return default
        value = self.table[k]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if isinstance(value, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,)):
            raise self.fail(k, expected, value)
        if not isinstance(value, kind):
            raise self.fail(k, expected, value)
        return value

    def number(self, k: str, default: Any = ..., *, positive: bool = False, minimum=None):
        expected = "a number" + (" > 0" if positive else "")
        if k not in self.table and default is not ...:
            return default
        value = self.get(k, float, expected)
        if (
            not np.isfinite(value)
            or (positive and value <= 0)
            or (minimum is not None and value < minimum)
        ):
            raise self.fail(k, expected if minimum is None else f"a number >= {minimum}", value)
        return value

    def vector(self, k: str, length: int | None, default: Any = ...) -> tuple[float, ...] | None:
        expected = f"a list of {length} numbers" if length else "a list of numbers"
        if k not in self.table and default is not ...:
            return default
        value = self.get(k, list, expected)
        if (length is not None and len(value) != length) or not all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in value
        ):
            raise self.fail(k, expected, value)
        return tuple(float(x) for x in value)


def parse_scenario(raw: Mapping[str, Any], *, file: str = "<dict>") -> Scenario:
    """Validate a scenario table (as read from TOML) into a :class:`Scenario`."""
    top = _Reader(file, raw, "", set(_TOP))
    name = top.get("name", str, _TOP["name"])
    robot_spec = top.get("robot", (str, dict), _TOP["robot"], "g1")
    if isinstance(robot_spec, str):
        if robot_spec not in BUILTIN:
            raise top.fail(
                "robot", "one of " + ", ".join(BUILTIN) + " or { urdf, base_link }", robot_spec
            )
    else:
        rr = _Reader(file, robot_spec, "robot", {"urdf", "base_link"})
        urdf = rr.get("urdf", str, "a URDF path")
        if not Path(urdf).is_absolute():
            urdf = str((Path(file).parent / urdf).resolve())
        robot_spec = {"urdf": urdf, "base_link": rr.get("base_link", str, "the base link name")}
    duration = top.number("duration", positive=True)
    dt = top.number("dt", 0.002, positive=True)
    decimation = top.get("decimation", int, _TOP["decimation"], 1)
    if decimation < 1:
        raise top.fail("decimation", _TOP["decimation"], decimation)
    seed = top.get("seed", int, _TOP["seed"], 0)
    pose = top.get("initial_pose", (str, dict), _TOP["initial_pose"], "stand")
    if isinstance(pose, dict):
        pr = _Reader(file, pose, "initial_pose", {"joints"})
        joints = pr.get("joints", dict, "a table { joint = rad }")
        jr = _Reader(file, joints, "initial_pose.joints", set(joints))
        pose = {j: jr.number(j) for j in joints}
    world = _Reader(file, top.get("world", dict, _TOP["world"], {}), "world", {"friction"})
    friction = world.number("friction", 1.0, positive=True)
    ex = _Reader(
        file,
        top.get("expect", dict, _TOP["expect"], {}),
        "expect",
        {"fall", "reason", "equivalence", "claims", "short_duration"},
    )
    fall = ex.get("fall", (bool, list), "true, false or a list of controller names", False)
    if isinstance(fall, list):
        if not all(isinstance(name, str) for name in fall):
            raise ex.fail("fall", "true, false or a list of controller names", fall)
        fall = tuple(fall)
    expect = Expectation(
        fall=fall,
        equivalence=ex.get("equivalence", bool, "true or false", True),
        reason=ex.get("reason", str, "a string", ""),
        horizon=duration,
        short_duration=ex.number("short_duration", None, positive=True),
    )
    cmp = _Reader(
        file, top.get("compare", dict, _TOP["compare"], {}), "compare", {"tolerance", "cond_cutoff"}
    )
    contacts = tuple(
        _parse_contact(file, c, i, friction)
        for i, c in enumerate(top.get("contacts", list, _TOP["contacts"], []))
    )
    tasks_raw = top.get("tasks", list, _TOP["tasks"], [])
    builders = tuple(_parse_task(file, t, i, contacts) for i, t in enumerate(tasks_raw))
    names = [b().name for b in builders]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise ScenarioError(file, f"tasks[{i}].name", "a name not used by another task", n)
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
    claims = parse_claims(
        ex.table.get("claims", []),
        file=file,
        tasks=dict(zip(names, (b().kind for b in builders), strict=True)),
        contacts=frames,
    )
    expect = replace(expect, claims=claims)
    return Scenario(
        name=name,
        file=file,
        description=top.get("description", str, _TOP["description"], ""),
        robot_spec=robot_spec,
        duration=duration,
        dt=dt,
        decimation=decimation,
        seed=seed,
        initial_pose=pose,
        friction=friction,
        expect=expect,
        tolerance=cmp.number("tolerance", 1e-6, positive=True),
        cond_cutoff=cmp.number("cond_cutoff", 20.0, positive=True),
        pushes=pushes,
        phases=phases,
        _contacts=contacts,
        _task_builders=builders,
    )


def _parse_contact(file: str, raw: Any, i: int, friction: float) -> Contact:
    r = _Reader(file, raw, f"contacts[{i}]", {"frame", "kind", "friction", "min_force"})
    frame = r.get("frame", str, "a frame name")
    kind = r.get("kind", str, "surface or point", "surface")
    mu = r.number("friction", friction, positive=True)
    fmin = r.number("min_force", 0.0, minimum=0.0)
    if kind == "surface":
        return SurfaceContact(frame, friction=mu, min_force=fmin)
    if kind == "point":
        return PointContact(frame, friction=mu, min_force=fmin)
    raise r.fail("kind", "surface or point", kind)


def _parse_phase(file: str, raw: Any, i: int, frames: list[str], tasks: list[str]) -> Phase:
    r = _Reader(file, raw, f"phases[{i}]", {"start", "contacts", "tasks"})
    listed = {}
    for key, valid, what in (("contacts", frames, "contact frames"), ("tasks", tasks, "tasks")):
        if key not in r.table:
            listed[key] = None
            continue
        names = r.get(key, list, f"a list of {what}")
        for name in names:
            if name not in valid:
                raise r.fail(key, f"{what} declared in [[{key}]]: " + ", ".join(valid), name)
        listed[key] = tuple(names)
    return Phase(
        start=r.number("start", minimum=0.0), contacts=listed["contacts"], tasks=listed["tasks"]
    )


def _parse_push(file: str, raw: Any, i: int) -> Push:
    r = _Reader(file, raw, f"pushes[{i}]", {"body", "start", "duration", "force"})
    return Push(
        body=r.get("body", str, "a body name"),
        start=r.number("start", minimum=0.0),
        duration=r.number("duration", positive=True),
        force=r.vector("force", 3),  # type: ignore[arg-type]
    )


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
    return PoseSwitch(
        frame=sr.get("frame", str, "a frame name"),
        threshold=sr.number("threshold"),
        below=sr.get("below", str, "a pose name"),
        above=sr.get("above", str, "a pose name"),
        axis=axis,
        hysteresis=sr.number("hysteresis", 0.0, minimum=0.0),
    )


def _parse_trajectory(r: _Reader) -> Trajectory | None:
    raw = r.get("trajectory", dict, "a table { kind = sine | waypoints, ... }", None)
    if raw is None:
        return None
    kind = raw.get("kind")
    if kind == "sine":
        tr = _Reader(
            r.file,
            raw,
            r.key("trajectory"),
            {"kind", "amplitude", "frequency", "centre", "phase", "ramp"},
        )
        amp = tr.vector("amplitude", None)
        return Sine(
            amplitude=amp,  # type: ignore[arg-type]
            frequency=tr.number("frequency", minimum=0.0),
            centre=tr.vector("centre", len(amp), None),  # type: ignore[arg-type]
            phase=tr.number("phase", 0.0),
            ramp=tr.number("ramp", 0.0, minimum=0.0),
        )
    if kind == "waypoints":
        tr = _Reader(r.file, raw, r.key("trajectory"), {"kind", "times", "points"})
        times = tr.vector("times", None)
        points = tr.get("points", list, "a list of lists of numbers")
        if not all(isinstance(p, list) for p in points) or len(points) != len(times or ()):
            raise tr.fail("points", "one list of numbers per time", points)
        return Waypoints(times=times, points=tuple(tuple(float(x) for x in p) for p in points))  # type: ignore[arg-type]
    raise r.fail("trajectory.kind", "sine or waypoints", kind)


def _parse_target(r: _Reader) -> Target | None:
    raw = r.get(
        "target", (dict, list), "{ relative = [...] }, { absolute = [...] } or a list", None
    )
    if raw is None:
        return None
    if isinstance(raw, list):
        return Target(absolute=r.vector("target", None))
    tr = _Reader(r.file, raw, r.key("target"), {"relative", "absolute"})
    if ("relative" in raw) == ("absolute" in raw):
        raise r.fail("target", "exactly one of relative or absolute", raw)
    key = "relative" if "relative" in raw else "absolute"
    return Target(**{key: tr.vector(key, None)})


def _parse_task(
    file: str, raw: Any, i: int, contacts: tuple[Contact, ...] = ()
) -> Callable[[], Task]:
    prefix = f"tasks[{i}]"
    if not isinstance(raw, Mapping):
        raise ScenarioError(file, prefix, "a table", raw)
    kind = raw.get("kind")
    if kind not in _TASK_KEYS:
        raise ScenarioError(file, f"{prefix}.kind", "one of " + ", ".join(_TASK_KEYS), kind)
    r = _Reader(file, raw, prefix, _TASK_COMMON | _TASK_KEYS[kind])
    name = r.get("name", str, "a task name")
    default_kp = 400.0 if kind in ("joint_limits", "obstacle") else 100.0
    gains = Gains(
        kp=r.number("kp", default_kp, minimum=0.0),
        kv=r.number("kv", None, minimum=0.0),
        vmax=r.number("vmax", None, positive=True),
        amax=r.number("amax", None, positive=True),
    )
    common: dict[str, Any] = {
        "priority": r.get("priority", int, "an integer >= 1", 1),
        "gains": gains,
        "target": _parse_target(r),
        "trajectory": _parse_trajectory(r),
        "weight": r.number("weight", 1.0, positive=True),
    }
    if common["priority"] < 1:
        raise r.fail("priority", "an integer >= 1", common["priority"])
    extra: dict[str, Any] = {}
    cls: type[Task]
    if kind == "com":
        cls = ComTask
        axes = r.get("axes", str, "a subset of 'xyz'", "xyz")
        if not axes or any(a not in "xyz" for a in axes) or len(set(axes)) != len(axes):
            raise r.fail("axes", "a subset of 'xyz'", axes)
        extra["axes"] = axes
    elif kind in ("position", "orientation", "pose", "gaze"):
        cls = {
            "position": PositionTask,
            "orientation": OrientationTask,
            "pose": PoseTask,
            "gaze": GazeTask,
        }[kind]
        extra["frame"] = r.get("frame", str, "a frame name")
        if kind == "gaze":
            axis = r.get("axis", str, "x, y or z", "z")
            if axis not in ("x", "y", "z"):
                raise r.fail("axis", "x, y or z", axis)
            extra["axis"] = axis
    elif kind in ("posture", "joint_limits", "switching_posture"):
        joints = r.get("joints", list, "a list of joint names", None)
        if joints is not None and not all(isinstance(j, str) for j in joints):
            raise r.fail("joints", "a list of joint names", joints)
        extra["joints"] = joints
        if kind == "switching_posture":
            cls = SwitchingPostureTask
            extra["rule"] = _parse_switch(r)
        elif kind == "posture":
            cls = PostureTask
            pose = r.get("pose", (str, dict), "a pose name or { joint = rad }", None)
            if isinstance(pose, dict):
                pr = _Reader(file, pose, r.key("pose"), set(pose))
                pose = {j: pr.number(j) for j in pose}
            extra["pose"] = pose
        else:
            cls = JointLimitsTask
            extra["margin"] = r.number("margin", 0.1, positive=True)
            extra["lock_offset"] = r.number("lock_offset", 0.05, positive=True)
            if not 0 < extra["lock_offset"] < extra["margin"]:
                raise r.fail("lock_offset", "a number between 0 and margin", extra["lock_offset"])
    elif kind == "obstacle":
        cls = ObstacleTask
        frames = r.get("frames", list, "a list of frame names")
        if not frames or not all(isinstance(f, str) for f in frames):
            raise r.fail("frames", "a non-empty list of frame names", frames)
        extra["frames"] = frames
        sr = _Reader(
            file,
            r.get("sphere", dict, "a table { centre, radius, ... }"),
            r.key("sphere"),
            {"centre", "radius", "velocity", "amplitude", "frequency"},
        )
        extra["sphere"] = Sphere(
            centre=sr.vector("centre", 3),  # type: ignore[arg-type]
            radius=sr.number("radius", positive=True),
            velocity=sr.vector("velocity", 3, (0.0, 0.0, 0.0)),  # type: ignore[arg-type]
            amplitude=sr.vector("amplitude", 3, (0.0, 0.0, 0.0)),  # type: ignore[arg-type]
            frequency=sr.number("frequency", 0.0, minimum=0.0),
        )
        extra["safety"] = r.number("safety", 0.05, positive=True)
    else:
        cls = EffortTask
        weights = r.get("weights", dict, "a table { joint = weight }", {})
        wr = _Reader(file, weights, r.key("weights"), set(weights))
        extra["weights"] = {j: wr.number(j, positive=True) for j in weights}
        extra["model"] = r.get("model", str, "one of " + ", ".join(EFFORT_MODELS), "support")
        if extra["model"] not in EFFORT_MODELS:
            raise r.fail("model", "one of " + ", ".join(EFFORT_MODELS), extra["model"])
        frames = [c.frame for c in contacts]
        supports = r.get("supports", list, "a list of contact frames", frames)
        for frame in supports:
            if frame not in frames:
                raise r.fail(
                    "supports", "contact frames of [[contacts]]: " + ", ".join(frames), frame
                )
        extra["supports"] = tuple(c for c in contacts if c.frame in supports)

    def build() -> Task:
        try:
            return cls(name, **common, **extra)
        except CrossWBCError as err:
            raise ScenarioError(file, prefix, f"a valid {kind} task", str(err)) from err

    build()  # validate now, not at run time
    return build
