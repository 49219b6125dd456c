"""The ``[[tasks]]`` of a scenario file: one table per task kind says which constructor it
builds, which keys it takes and how each is read (:data:`KINDS`).

The file's structure (known keys, TOML types, finite numbers) is checked here; the values are
checked by the constructors, whose errors are reported under ``tasks[i].<key>``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

from .contacts import Contact
from .criteria import EFFORT_MODELS
from .errors import InvalidParameter, ScenarioError, is_number
from .goals import Bound, Sine, Target, Trajectory, Waypoints
from .policies import Gains
from .tasks import (
    AngularMomentumTask,
    ComTask,
    ConstraintSpec,
    EffortTask,
    ForceTask,
    GazeTask,
    InternalForceTask,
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
from .tasks.momentum import COM_LAWS
from .toml_table import TableReader, keyed, read_vector, table_kind
from .world import WorldObject, find_object

_GAINS = {"kp", "kv", "vmax", "amax"}
# The keys every kind of a role takes. "bound" is a key of every motion kind: the task refuses
# it where it does not apply, with a message that says which kinds take one.
_ROLE_KEYS = {
    "motion": {"name", "kind", "priority", "weight", "target", "trajectory", "bound"} | _GAINS,
    "criterion": {"name", "kind", "priority", "weight"} | _GAINS,
    "constraint": {"name", "kind"} | _GAINS,
    "force": {"name", "kind", "priority", "weight", "target", "trajectory"},
}


class Scope(NamedTuple):
    """What a key of an item may name besides the robot: the file's contacts and world
    objects."""

    contacts: tuple[Contact, ...] = ()
    objects: tuple[WorldObject, ...] = ()


NO_SCOPE = Scope()

# How a key of a kind is read: from the item's reader, the key and the file's scope, the
# value of its constructor argument.
Read = Callable[[TableReader, str, Scope], Any]


class Key(NamedTuple):
    """A key only some kinds take: how it is read, and the constructor argument it gives
    (``argument``, the key itself when empty)."""

    key: str
    read: Read
    argument: str = ""


@dataclass(frozen=True)
class TaskKind:
    """How a ``[[tasks]]`` item of one kind becomes its object.

    Attributes:
        cls: The constructor (called with the name and the arguments read).
        own: The keys only this kind takes, in reading order (the first bad one is reported).
        role: ``"motion"`` (priority, weight, target, trajectory, bound), ``"criterion"``
            (priority, weight), ``"force"`` (priority, weight, target, trajectory; no gains:
            :mod:`scenarios.tasks.forces`) or ``"constraint"`` (none of them: a
            :class:`ConstraintSpec`).
        default_kp: The gains' ``kp`` when the item gives none (s⁻²).
    """

    cls: type[Task] | type[ConstraintSpec]
    own: tuple[Key, ...]
    role: str = "motion"
    default_kp: float = 100.0

    @property
    def keys(self) -> set[str]:
        """Every key an item of this kind may have: its role's and its own."""
        return _ROLE_KEYS[self.role] | {k.key for k in self.own}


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
    file: str, raw: list, scope: Scope = NO_SCOPE
) -> tuple[Callable[[], Task | ConstraintSpec], ...]:
    builders = tuple(_parse_task(file, t, i, scope) for i, t in enumerate(raw))
    specs = [b() for b in builders]
    if not any(isinstance(s, Task) for s in specs):
        raise ScenarioError(
            file,
            "tasks",
            "at least one motion task [[tasks]] ("
            + ", ".join(k for k, spec in KINDS.items() if spec.role != "constraint")
            + ")",
            [s.kind for s in specs] or None,
        )
    names = [s.name for s in specs]
    for i, n in enumerate(names):
        if n in names[:i]:
            raise ScenarioError(file, f"tasks[{i}].name", "a name not used by another task", n)
    return builders


def _axes(r: TableReader, key: str, scope: Scope) -> str:
    return r.get(key, str, "a subset of 'xyz'", "xyz")


def _law(r: TableReader, key: str, scope: Scope) -> str:
    return r.get(key, str, "one of " + ", ".join(COM_LAWS), "feedforward")


def _frame(r: TableReader, key: str, scope: Scope) -> str:
    return r.get(key, str, "a frame name")


def _axis(r: TableReader, key: str, scope: Scope) -> str:
    return r.get(key, str, "x, y or z", "z")


def _names(what: str, default: Any = None) -> Read:
    """A list of ``what`` (required when ``default`` is ``...``)."""
    return lambda r, key, scope: r.names(key, default, what=what)


def _number(default: float) -> Read:
    return lambda r, key, scope: r.number(key, default)


def _switch(r: TableReader, key: str, scope: Scope) -> PoseSwitch:
    return _parse_switch(r)


def _pose(r: TableReader, key: str, scope: Scope) -> str | dict[str, float] | None:
    """A pose name or ``{ joint = rad }``."""
    pose = r.get(key, (str, dict), "a pose name or { joint = rad }", None)
    if isinstance(pose, dict):
        pr = TableReader(r.file, pose, r.key(key), set(pose))
        pose = {j: pr.number(j, expected="an angle in rad") for j in pose}
    return pose


def _sphere(r: TableReader, key: str, scope: Scope) -> Sphere:
    """An obstacle sphere: inline (``centre``, ``radius``) or a world object (``object``, a
    fixed sphere whose centre and radius it takes), with its path."""
    table = r.get(key, dict, "a table { centre, radius, ... } or { object, ... }")
    inline = "object" not in table
    own = {"centre", "radius"} if inline else {"object"}
    sr = TableReader(r.file, table, r.key(key), own | {"velocity", "amplitude", "frequency"})
    path = {
        "velocity": sr.vector("velocity", 3, (0.0, 0.0, 0.0)),
        "amplitude": sr.vector("amplitude", 3, (0.0, 0.0, 0.0)),
        "frequency": sr.number("frequency", 0.0),
    }
    if inline:
        with sr.keyed():
            return Sphere(centre=sr.vector("centre", 3), radius=sr.number("radius"), **path)
    name = sr.get("object", str, "the name of a [[world.objects]] sphere")
    spheres = [o.name for o in scope.objects if o.kind == "sphere" and not o.free]
    if name not in spheres:
        raise sr.fail(
            "object", "a fixed sphere of [[world.objects]]: " + (", ".join(spheres) or "none"), name
        )
    obj = find_object(scope.objects, name)
    with sr.keyed():
        return Sphere(centre=obj.position, radius=0.5 * obj.size[0], object=name, **path)


def _weights(r: TableReader, key: str, scope: Scope) -> dict[str, float]:
    weights = r.get(key, dict, "a table { joint = weight }", {})
    wr = TableReader(r.file, weights, r.key(key), set(weights))
    return {j: wr.number(j) for j in weights}


def _model(r: TableReader, key: str, scope: Scope) -> str:
    model = r.get(key, str, "one of " + ", ".join(EFFORT_MODELS), "support")
    if model not in EFFORT_MODELS:
        raise r.fail(key, "one of " + ", ".join(EFFORT_MODELS), model)
    return model


def _supports(r: TableReader, key: str, scope: Scope) -> tuple[Contact, ...]:
    """Contacts of ``[[contacts]]`` by frame (all of them by default)."""
    contacts = scope.contacts
    frames = [c.frame for c in contacts]
    supports = r.names(key, tuple(frames), what="contact frames")
    for frame in supports:
        if frame not in frames:
            raise r.fail(key, "contact frames of [[contacts]]: " + ", ".join(frames), frame)
    return tuple(c for c in contacts if c.frame in supports)


def _directions(r: TableReader, key: str, scope: Scope) -> Any:
    """World directions: axis names or 3-vectors (checked by the task)."""
    default = ("x", "y", "z") if key == "directions" else ()
    return r.get(key, list, "a list of axis names (x, y, z) or 3-vectors", default)


def _about(r: TableReader, key: str, scope: Scope) -> str:
    return r.get(key, str, "'origin' or 'sole'", "origin")


_JOINTS = Key("joints", _names("joint names"))
# Every kind a file's [[tasks]] may take, in the order error messages list them.
KINDS: dict[str, TaskKind] = {
    "com": TaskKind(ComTask, (Key("axes", _axes), Key("law", _law))),
    "angular_momentum": TaskKind(AngularMomentumTask, (Key("axes", _axes),), default_kp=10.0),
    "position": TaskKind(PositionTask, (Key("frame", _frame), Key("axes", _axes))),
    "orientation": TaskKind(OrientationTask, (Key("frame", _frame),)),
    "pose": TaskKind(PoseTask, (Key("frame", _frame),)),
    "gaze": TaskKind(GazeTask, (Key("frame", _frame), Key("axis", _axis))),
    "posture": TaskKind(PostureTask, (_JOINTS, Key("pose", _pose))),
    "effort": TaskKind(
        EffortTask,
        (Key("weights", _weights), Key("model", _model), Key("supports", _supports)),
        role="criterion",
    ),
    "switching_posture": TaskKind(SwitchingPostureTask, (_JOINTS, Key("switch", _switch, "rule"))),
    "force": TaskKind(
        ForceTask,
        (
            Key("contact", _frame),
            Key("directions", _directions),
            Key("moments", _directions),
            Key("about", _about),
        ),
        role="force",
    ),
    "internal_force": TaskKind(
        InternalForceTask, (Key("contacts", _names("two contact frames", ...)),), role="force"
    ),
    "joint_limits": TaskKind(
        JointLimitsTask,
        (_JOINTS, Key("margin", _number(0.1)), Key("lock_offset", _number(0.05))),
        role="constraint",
        default_kp=400.0,
    ),
    "obstacle": TaskKind(
        ObstacleTask,
        (
            Key("frames", _names("frame names", ...)),
            Key("sphere", _sphere),
            Key("safety", _number(0.05)),
            Key("deceleration", _number(5.0)),
        ),
        role="constraint",
        default_kp=400.0,
    ),
}
TASK_KINDS = tuple(KINDS)  # the ``kind`` values a file's [[tasks]] may take


def _parse_task(
    file: str, raw: Any, i: int, scope: Scope = NO_SCOPE
) -> Callable[[], Task | ConstraintSpec]:
    """A builder of fresh task objects (each run anchors its own goals), validated now."""
    prefix = f"tasks[{i}]"
    return parse_item(file, raw, prefix, KINDS[table_kind(file, prefix, raw, KINDS)], scope)


def parse_item(
    file: str, raw: Any, prefix: str, spec: TaskKind, scope: Scope = NO_SCOPE
) -> Callable[[], Task | ConstraintSpec]:
    """A builder of the object a table of kind ``spec`` at ``prefix`` declares (the file's
    ``[[tasks]]``, or a constraint kind of its ``[[constraints]]``), validated now."""
    r = TableReader(file, raw, prefix, spec.keys)
    name = r.get("name", str, "a task name")
    args: dict[str, Any] = {}
    if spec.role != "force":
        args["gains"] = _parse_gains(r, spec.default_kp)
    if spec.role != "constraint":
        args["priority"] = r.integer("priority", 1, expected="an integer >= 1")
        args["weight"] = r.number("weight", 1.0)
    if spec.role == "force":
        args["target"] = _parse_target(r)
        args["trajectory"] = _parse_trajectory(r)
    if spec.role == "motion":
        args["target"] = _parse_target(r)
        args["trajectory"] = _parse_trajectory(r)
        bound = _parse_bound(r)
        if bound is not None:  # only the kinds that take one (the others refuse it)
            args["bound"] = bound
    for key in spec.own:
        args[key.argument or key.key] = key.read(r, key.key, scope)

    def build() -> Task | ConstraintSpec:
        with keyed(file, prefix):
            return spec.cls(name, **args)

    build()  # validate now, not at run time
    return build
