"""Scenario files (TOML) read into a :class:`~scenarios.scenario.Scenario`.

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

import importlib.resources
import os
import re
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .behavior import Behavior, parse_behavior, phases_behavior
from .builtin import BUILTIN
from .claims import ActionSequence, check_claim_names, parse_claims
from .command import HIERARCHIES
from .constraint_reader import parse_constraints
from .constraints import ObstacleTask
from .contacts import Contact, PointContact, SlidingContact, SurfaceContact
from .errors import InvalidInput, InvalidParameter, ScenarioError, UnknownScenario, closest_names
from .feet import Sole
from .scenario import Expectation, Phase, Push, Scenario, Thesis, check_duration
from .task_reader import Scope, parse_tasks
from .toml_table import TableReader, keyed
from .world import UnknownObject, WorldObject, find_object, parse_world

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
    "world": "a table { friction = float, objects = [[world.objects]] }",
    "contacts": "an array of tables [[contacts]]",
    "tasks": "an array of tables [[tasks]]",
    "constraints": "an array of tables [[constraints]]",
    "pushes": "an array of tables [[pushes]]",
    "phases": "an array of tables [[phases]] { start = s, contacts = [frames], tasks = [names] }",
    "behavior": "a table [behavior] { initial = action, unload = s, [[behavior.actions]], "
    '[[behavior.transitions]] } (docs/scenarios.md, "Behaviors")',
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


# -- files and the library -------------------------------------------------------------------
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
        with keyed(file, ""):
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


def parse_scenario(raw: Mapping[str, Any], *, file: str = "<dict>") -> Scenario:
    """Validate a scenario table (as read from TOML) into a :class:`Scenario` (the names
    that depend on the robot are checked by :meth:`Scenario.check`)."""
    top = TableReader(file, raw, "", set(_TOP))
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
    with keyed(file, ""):
        duration = check_duration(duration, dt, decimation)
    friction, objects = parse_world(file, top.get("world", dict, _TOP["world"], {}))
    tolerance, cutoff, hierarchy = _parse_settings(file, top)
    contacts = _parse_contacts(
        file, top.get("contacts", list, _TOP["contacts"], []), friction, objects
    )
    builders = parse_tasks(
        file, top.get("tasks", list, _TOP["tasks"], []), Scope(contacts, objects)
    )
    constraints = parse_constraints(file, top.get("constraints", list, _TOP["constraints"], []))
    _check_moving(file, builders, contacts)
    names = [b().name for b in builders]
    items = constraints()
    for item in items:
        if item.name in names:
            raise ScenarioError(file, "constraints", "names no task uses", item.name)
    pushes = tuple(
        _parse_push(file, p, i) for i, p in enumerate(top.get("pushes", list, _TOP["pushes"], []))
    )
    frames = [c.frame for c in contacts]
    phases, behavior = _parse_sequence(top, frames, names)
    expect = parse_expect(
        file,
        top.get("expect", dict, _TOP["expect"], {}),
        horizon=duration,
        tasks=dict(zip(names, (b().kind for b in builders), strict=True))
        | {c.name: c.kind for c in items},
        contacts=frames,
        objects=[o.name for o in objects if o.free],
    )
    _check_short_duration(file, expect.short_duration, duration, dt, decimation)
    _check_action_names(file, expect, phases_behavior(phases) if behavior is None else behavior)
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
        _constraint_builder=constraints,
        thesis=_parse_thesis(file, top),
        objects=objects,
        behavior=behavior,
    )


def _parse_settings(file: str, top: TableReader) -> tuple[float, float, str]:
    """``[compare]``'s tolerance and κ cutoff, ``[hqp]``'s hierarchy."""
    cmp = TableReader(
        file, top.get("compare", dict, _TOP["compare"], {}), "compare", {"tolerance", "cond_cutoff"}
    )
    tolerance, cutoff = cmp.number("tolerance", 1e-6), cmp.number("cond_cutoff", 20.0)
    if tolerance <= 0:
        raise cmp.fail("tolerance", "a finite number > 0", tolerance)
    if cutoff <= 1:
        raise cmp.fail("cond_cutoff", "a finite number > 1", cutoff)
    hqp = TableReader(file, top.get("hqp", dict, _TOP["hqp"], {}), "hqp", {"hierarchy"})
    hierarchy = hqp.get("hierarchy", str, " or ".join(HIERARCHIES), "robust")
    if hierarchy not in HIERARCHIES:
        raise hqp.fail("hierarchy", " or ".join(HIERARCHIES), hierarchy)
    return tolerance, cutoff, hierarchy


def _check_moving(
    file: str, builders: Sequence[Callable[[], Any]], contacts: Sequence[Contact]
) -> None:
    """A contact cannot rest on a world object an obstacle task moves (the contact model is
    rigid: its frame does not move); raises :class:`ScenarioError` at its ``object``."""
    specs = [b() for b in builders]
    moving = {s.sphere.object for s in specs if isinstance(s, ObstacleTask)} - {None}
    for i, contact in enumerate(contacts):
        if contact.touches is not None and contact.touches.name in moving:
            raise ScenarioError(
                file,
                f"contacts[{i}].object",
                "a world object no obstacle task moves (a contact's frame stays put)",
                contact.touches.name,
            )


def parse_expect(
    file: str,
    raw: Any,
    *,
    horizon: float = float("inf"),
    tasks: Mapping[str, str] | None = None,
    contacts: Sequence[str] = (),
    objects: Sequence[str] = (),
) -> Expectation:
    """The ``[expect]`` table (keys :data:`EXPECT_KEYS`); its ``claims`` are parsed by
    :func:`scenarios.claims.parse_claims` against the file's ``tasks`` (name → kind),
    contact frames and free world objects, for a run of ``horizon`` seconds."""
    ex = TableReader(file, raw, "expect", EXPECT_KEYS)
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
            ex.table.get("claims", []),
            file=file,
            tasks=dict(tasks or {}),
            contacts=list(contacts),
            objects=list(objects),
        ),
        horizon=horizon,
        short_duration=short,
    )


def _parse_sequence(
    top: TableReader, frames: list[str], tasks: list[str]
) -> tuple[tuple[Phase, ...], Behavior | None]:
    """``[[phases]]`` (in increasing start time) or ``[behavior]``, not both."""
    file = top.file
    phases = tuple(
        _parse_phase(file, p, i, frames, tasks)
        for i, p in enumerate(top.get("phases", list, _TOP["phases"], []))
    )
    starts = [p.start for p in phases]
    if starts != sorted(starts):
        raise ScenarioError(file, "phases", "phases in increasing start time", starts)
    if "behavior" not in top.table:
        return phases, None
    if phases:
        raise ScenarioError(
            file, "behavior", "[behavior] or [[phases]], not both (phases are a behavior)"
        )
    raw = top.get("behavior", dict, _TOP["behavior"])
    return phases, parse_behavior(file, raw, frames=frames, tasks=tasks)


def _check_action_names(file: str, expect: Expectation, behavior: Behavior) -> None:
    """The actions an ``action_sequence`` claim lists are the behavior's."""
    names = [a.name for a in behavior.actions]
    for i, claim in enumerate(expect.claims):
        if not isinstance(claim, ActionSequence):
            continue
        for name in claim.actions:
            if name not in names:
                raise ScenarioError(
                    file,
                    f"expect.claims[{i}].actions",
                    "actions of the scenario's behavior: " + ", ".join(names),
                    name,
                    hint=_suggest(name, names),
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


def _parse_thesis(file: str, top: TableReader) -> Thesis:
    r = TableReader(file, top.get("thesis", dict, _TOP["thesis"], {}), "thesis", THESIS_KEYS)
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


def _parse_robot(file: str, top: TableReader) -> str | dict[str, Any]:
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
    rr = TableReader(file, spec, "robot", set(ROBOT_KEYS))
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
        ar = TableReader(
            file,
            rr.get("armature", dict, ROBOT_KEYS["armature"]),
            "robot.armature",
            set(spec["armature"]),
        )
        out["armature"] = {
            j: ar.number(j, expected="a rotor inertia in kg m^2 (>= 0)") for j in spec["armature"]
        }
    if "poses" in spec:
        pr = TableReader(
            file, rr.get("poses", dict, ROBOT_KEYS["poses"]), "robot.poses", set(spec["poses"])
        )
        out["poses"] = {name: _angles(pr, name) for name in spec["poses"]}
    return out


def _suggest(name: str, valid: Iterable[str]) -> str:
    close = closest_names(name, valid, n=3)
    return f"did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


def _file_path(r: TableReader, key: str, what: str) -> str:
    """An existing file named by ``key``, relative to the scenario file's folder."""
    path = Path(r.get(key, str, f"the path of the {what} file"))
    if not path.is_absolute():
        path = (Path(r.file).parent / path).resolve()
    if not path.is_file():
        raise r.fail(key, f"an existing {what} file", str(path))
    return str(path)


def _angles(r: TableReader, key: str) -> dict[str, float]:
    """A table ``{ joint = rad }`` under ``key``."""
    table = r.get(key, dict, "a table { joint = rad }")
    jr = TableReader(r.file, table, r.key(key), set(table))
    return {j: jr.number(j, expected="an angle in rad") for j in table}


def _parse_soles(rr: TableReader) -> tuple[Sole, ...]:
    items = rr.get("soles", list, ROBOT_KEYS["soles"])
    if not items:
        raise rr.fail("soles", "a non-empty list of tables { frame, x, y, z }", items)
    soles: list[Sole] = []
    for i, item in enumerate(items):
        sr = TableReader(rr.file, item, f"robot.soles[{i}]", {"frame", "x", "y", "z"})
        frame = sr.get("frame", str, "a frame name")
        if frame in [s.frame for s in soles]:
            raise sr.fail("frame", "a frame without another sole", frame)
        x, y, z = sr.vector("x", 2), sr.vector("y", 2), sr.number("z", 0.0)
        with sr.keyed():
            soles.append(Sole(frame, x, y, z))
    return tuple(soles)


def _parse_initial_pose(file: str, top: TableReader) -> str | dict[str, float]:
    pose = top.get("initial_pose", (str, dict), _TOP["initial_pose"], "stand")
    if isinstance(pose, str):
        return pose
    joints = TableReader(file, pose, "initial_pose", {"joints"}).get(
        "joints", dict, "a table { joint = rad }"
    )
    jr = TableReader(file, joints, "initial_pose.joints", set(joints))
    return {j: jr.number(j, expected="an angle in rad") for j in joints}


_CONTACT_KEYS = {"frame", "kind", "friction", "min_force", "object", "normal", "sole", "kp", "kd"}


_CONTACT_KINDS: dict[str, type[Contact]] = {
    cls.kind: cls for cls in (SurfaceContact, PointContact, SlidingContact)
}
_CONTACT_EXPECTED = ", ".join(_CONTACT_KINDS)


def _parse_contacts(
    file: str, raw: list, friction: float, objects: Sequence[WorldObject] = ()
) -> tuple[Contact, ...]:
    contacts: list[Contact] = []
    for i, item in enumerate(raw):
        r = TableReader(file, item, f"contacts[{i}]", _CONTACT_KEYS)
        frame = r.get("frame", str, "a frame name")
        if frame in [c.frame for c in contacts]:
            raise r.fail("frame", "a frame not used by another contact", frame)
        kind = r.get("kind", str, _CONTACT_EXPECTED, "surface")
        cls = _CONTACT_KINDS.get(kind)
        if cls is None:
            raise r.fail("kind", _CONTACT_EXPECTED, kind)
        name = r.get("object", str, _OBJECT, None)
        touches = None
        if name is not None:
            try:
                touches = find_object(objects, name)
            except UnknownObject as err:
                raise ScenarioError(
                    file, r.key("object"), _OBJECT, name, hint=err.suggestion
                ) from None
        extra: dict[str, Any] = {}
        if "sole" in r.table:
            if cls is not SurfaceContact:
                raise r.fail("sole", "no sole: only a surface contact has a rectangle")
            s = TableReader(file, r.get("sole", dict, _SOLE), r.key("sole"), {"x", "y", "z"})
            with s.keyed():
                extra["sole"] = Sole(frame, s.vector("x", 2), s.vector("y", 2), s.number("z", 0.0))
        for gain in ("kp", "kd"):
            if gain in r.table:
                if cls is not PointContact or touches is None or not touches.free:
                    raise r.fail(gain, "no gain: only a point contact on a free object is held")
                extra[gain] = r.number(gain)
        with r.keyed():
            contacts.append(
                cls(
                    frame,
                    friction=r.number("friction", friction),
                    min_force=r.number("min_force", 0.0),
                    touches=touches,
                    world_normal=r.vector("normal", 3, None),
                    **extra,
                )
            )
    return tuple(contacts)


_OBJECT = "the name of a [[world.objects]] item"
_SOLE = "a table { x = [min, max], y = [min, max], z = height } in the contact frame (m)"


def _parse_phase(file: str, raw: Any, i: int, frames: list[str], tasks: list[str]) -> Phase:
    r = TableReader(file, raw, f"phases[{i}]", {"start", "contacts", "tasks"})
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
    r = TableReader(file, raw, f"pushes[{i}]", {"body", "start", "duration", "force"})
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
