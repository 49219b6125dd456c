"""The ``[[tasks]]`` of a scenario file: one table per task kind says which constructor it
builds, which keys it takes and how each is read (:data:`KINDS`).

The file's structure (known keys, TOML types, finite numbers) is checked here; the values are
checked by the constructors, whose errors are reported under ``tasks[i].<key>``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from .contacts import (
    Contact,
)
from .criteria import EFFORT_MODELS
from .errors import (
    InvalidParameter,
    ScenarioError,
    closest_names,
    is_number,
)
from .goals import Bound, Sine, Target, Trajectory, Waypoints
from .policies import Gains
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
from .toml_table import TableReader, keyed, read_vector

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


def _parse_switch(r: TableReader) -> PoseSwitch:
    expected = "a table { frame, threshold, below = pose, above = pose, axis, hysteresis }"
    sr = TableReader(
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


def _parse_trajectory(r: TableReader) -> Trajectory | None:
    raw = r.get("trajectory", dict, "a table { kind = sine | waypoints, ... }", None)
    if raw is None:
        return None
    kind = raw.get("kind")
    key = r.key("trajectory")
    if kind == "sine":
        tr = TableReader(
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
        tr = TableReader(r.file, raw, key, {"kind", "times", "points"})
        times = tr.vector("times")
        points = tr.get("points", list, "a list of lists of finite numbers")
        rows = tuple(read_vector(r.file, f"{key}.points[{j}]", p) for j, p in enumerate(points))
        with tr.keyed():
            return Waypoints(times=times, points=rows)
    raise r.fail("trajectory.kind", "sine or waypoints", kind)


def _parse_target(r: TableReader) -> Target | None:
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
    tr = TableReader(r.file, raw, r.key("target"), {"relative", "absolute"})
    if ("relative" in raw) == ("absolute" in raw):
        raise r.fail("target", "exactly one of relative or absolute", raw)
    key = "relative" if "relative" in raw else "absolute"
    with tr.keyed():
        return Target(**{key: tr.vector(key)})


def _parse_bound(r: TableReader) -> Bound | None:
    """``bound = { lower = [...], upper = [...] }`` (either side may be left out; ``inf`` and
    ``-inf`` are numbers in TOML)."""
    raw = r.get("bound", dict, "a table { lower = [...], upper = [...] }", None)
    if raw is None:
        return None
    br = TableReader(r.file, raw, r.key("bound"), {"lower", "upper"})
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


def _parse_gains(r: TableReader, default_kp: float) -> Gains:
    with r.keyed():
        return Gains(
            kp=r.number("kp", default_kp),
            kv=r.number("kv", None),
            vmax=r.number("vmax", None),
            amax=r.number("amax", None),
        )


def parse_tasks(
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
    r = TableReader(file, raw, prefix, _TASK_KEYS[kind])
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
            pr = TableReader(file, pose, r.key("pose"), set(pose))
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
        sr = TableReader(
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
        wr = TableReader(file, weights, r.key("weights"), set(weights))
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
        with keyed(file, prefix):
            return cls(name, **args)

    build()  # validate now, not at run time
    return build
