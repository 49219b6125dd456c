"""The scenario-file form (TOML, ``docs/scenarios.md``) of a scenario's parts, and the TOML writer.

The tables of robots, contacts, tasks and claims are written here, for
:func:`scenarios.scenario.scenario_toml`, which writes a parsed :class:`~scenarios.Scenario`
(every key it holds: world, expectations and claims, contacts, tasks, phases, pushes), and
:func:`scenarios.stack.stack_toml`, which writes a :class:`~scenarios.Stack` built in Python
as a scenario of its own (its robot, contacts and tasks, with the run settings given). Reading the text back (:func:`scenarios.parse_scenario`
of ``tomllib.loads(text)``) gives a scenario whose stack holds the same tasks with the same
numbers: floats are written with Python's shortest round-tripping repr, so the controllers
return the same torques, bit for bit, on the same state.

What is written is the declaration, not a run's state: goals anchor again when the new stack
starts (relative targets at the state then, trajectories from its start time). What the file
form cannot say is refused with :class:`~scenarios.errors.InvalidInput` naming the task or
contact: a switching posture chosen by a Python callable, a contact whose sole rectangle is
another frame's, an effort task supported by contacts the stack does not have. A robot loaded from a
URDF is written as ``{ urdf, base_link }``; what else ``load_robot`` was given (``soles=``,
``armature=``, ``poses=``) is not part of that form: pass ``robot=`` to write another.

The TOML writer covers the value types of the form: strings, booleans, integers, floats (``inf``
and ``-inf`` included), arrays, tables (inline inside ``[[tasks]]`` items) and arrays of tables.
"""

from __future__ import annotations

import math
import numbers
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import fields
from typing import TYPE_CHECKING, Any

from .builtin import BUILTIN
from .contacts import Contact, PointContact
from .errors import InvalidInput
from .goals import Bound, Sine, Target, Trajectory, Waypoints
from .policies import Gains
from .robot import Robot
from .robot_files import robots_dir
from .tasks import (
    AngularMomentumTask,
    ComTask,
    ConstraintSpec,
    EffortTask,
    ForceTask,
    FrameTask,
    GazeTask,
    InternalForceTask,
    JointLimitsTask,
    ObstacleTask,
    PoseSwitch,
    PositionTask,
    PostureTask,
    SwitchingPostureTask,
    Task,
)
from .world import WorldObject

if TYPE_CHECKING:
    from .claims import Claim

Table = dict[str, Any]


# Top-level tables written inline, as docs/scenarios.md shows them.
INLINE = ("robot", "initial_pose")


def robot_spec(robot: Robot) -> str | dict[str, str]:
    """The ``robot`` value of a file that loads ``robot``: its built-in name, or ``{ urdf,
    base_link }``."""
    spec = BUILTIN.get(robot.name)
    if spec is not None and robot.urdf_path == robots_dir() / spec.urdf:
        return robot.name
    return {"urdf": str(robot.urdf_path), "base_link": robot.base_link}


def robot_table(spec: Mapping[str, Any]) -> Table:
    """The ``[robot]`` table of a URDF robot's parsed keys (``load_robot`` arguments): its
    declared soles as ``{ frame, x, y, z }`` tables, paths as strings."""
    out: Table = {}
    for key, value in spec.items():
        if key == "soles":
            value = [{"frame": s.frame, "x": list(s.x), "y": list(s.y), "z": s.z} for s in value]
        elif isinstance(value, os.PathLike):
            value = os.fspath(value)
        out[key] = value
    return out


def initial_pose_table(pose: str | Mapping[str, float]) -> str | Table:
    if isinstance(pose, str):
        return pose
    return {"joints": {joint: float(value) for joint, value in pose.items()}}


def claim_table(claim: Claim) -> Table:
    """A claim as its ``[[expect.claims]]`` table (its fields are its keys; unset ones are
    left out)."""
    table: Table = {"kind": claim.kind}
    for f in fields(claim):
        value = getattr(claim, f.name)
        if value is not None:
            table[f.name] = list(value) if isinstance(value, tuple) else value
    return table


# -- contacts and tasks ------------------------------------------------------------------------
def contact_table(contact: Contact, robot: Robot | None = None) -> Table:
    """A contact as its ``[[contacts]]`` table: its ``object`` by name, its ``normal`` when
    it has one, a held contact's gains, and its ``sole`` rectangle ``{ x, y, z }`` unless it is the robot's (with
    ``robot``) or unset."""
    table: Table = {
        "frame": contact.frame,
        "kind": contact.kind,
        "friction": contact.friction,
        "min_force": contact.min_force,
    }
    if contact.touches is not None:
        table["object"] = contact.touches.name
    if contact.world_normal is not None:
        table["normal"] = list(contact.world_normal)
    if isinstance(contact, PointContact) and contact.held:  # its anchor is taken at the start
        table["kp"], table["kd"] = contact.kp, contact.kd
    sole = getattr(contact, "sole", None)
    if sole is not None and (robot is None or sole != robot.soles.get(contact.frame)):
        if sole.frame != contact.frame:
            raise InvalidInput(
                f"contact {contact.frame!r} has a sole rectangle of frame {sole.frame!r}: a "
                "scenario file gives a contact's rectangle in its own frame"
            )
        table["sole"] = {"x": list(sole.x), "y": list(sole.y), "z": sole.z}
    return table


def object_table(obj: WorldObject) -> Table:
    """A world object as its ``[[world.objects]]`` table (unset keys left out)."""
    table: Table = {
        "name": obj.name,
        "kind": obj.kind,
        "size": list(obj.size),
        "position": list(obj.position),
        "orientation": list(obj.orientation),
    }
    if obj.friction is not None:
        table["friction"] = obj.friction
    if obj.collides is not None:
        table["collides"] = list(obj.collides)
    if obj.mass is not None:
        table["mass"] = obj.mass
    return table


def task_table(task: Task | ConstraintSpec, contacts: Sequence[Contact] = ()) -> Table:
    """A task or constraint as its ``[[tasks]]`` table (``contacts``: the file's, which an
    effort task's ``supports`` name)."""
    table: Table = {"name": task.name, "kind": task.kind, **_own_keys(task, contacts)}
    if isinstance(task, Task):
        table["priority"] = task.priority
        table["weight"] = task.weight
    if not (isinstance(task, Task) and task.on_forces):  # a force goal is fed forward
        table.update(_gains(task.gains))
    if isinstance(task, Task) and not isinstance(task, EffortTask):
        if task.target is not None:
            table["target"] = _target(task.target)
        if task.trajectory is not None:
            table["trajectory"] = _trajectory(task.trajectory)
        if task.bound is not None:
            table["bound"] = _bound(task.bound)
    return table


def _own_keys(task: Task | ConstraintSpec, contacts: Sequence[Contact]) -> Table:
    """The keys of the task's kind (the arguments of its constructor)."""
    out: Table = {}
    if isinstance(task, ComTask | AngularMomentumTask):
        out["axes"] = task.axes
        if isinstance(task, ComTask) and task.law != "feedforward":
            out["law"] = task.law
    elif isinstance(task, FrameTask):
        out["frame"] = task.frame
        if isinstance(task, PositionTask) and task.axes != "xyz":
            out["axes"] = task.axes
        if isinstance(task, GazeTask):
            out["axis"] = task.axis
    elif isinstance(task, SwitchingPostureTask):
        if not isinstance(task.rule, PoseSwitch) or task.poses != task.rule.poses:
            raise InvalidInput(
                f"task {task.name!r}: a scenario file switches poses by a PoseSwitch over its "
                "own two poses, not by a Python callable or other candidates"
            )
        if task.joints is not None:
            out["joints"] = list(task.joints)
        rule = task.rule
        out["switch"] = {
            "frame": rule.frame,
            "threshold": float(rule.threshold),
            "below": rule.below,
            "above": rule.above,
            "axis": rule.axis,
            "hysteresis": float(rule.hysteresis),
        }
    elif isinstance(task, PostureTask):
        if task.joints is not None:
            out["joints"] = list(task.joints)
        if task.pose is not None:
            out["pose"] = task.pose if isinstance(task.pose, str) else dict(task.pose)
    elif isinstance(task, JointLimitsTask):
        if task.joints is not None:
            out["joints"] = list(task.joints)
        out["margin"] = task.margin
        out["lock_offset"] = task.lock_offset
    elif isinstance(task, ForceTask):
        out["contact"] = task.contact
        out["directions"] = task.directions.tolist()
        if task.moments.shape[0]:
            out["moments"] = task.moments.tolist()
            out["about"] = task.about
    elif isinstance(task, InternalForceTask):
        out["contacts"] = list(task.contacts)
    elif isinstance(task, ObstacleTask):
        sphere = task.sphere
        out["frames"] = list(task.frames)
        where: Table = (
            {"object": sphere.object}
            if sphere.object is not None
            else {"centre": list(sphere.centre), "radius": sphere.radius}
        )
        out["sphere"] = {
            **where,
            "velocity": list(sphere.velocity),
            "amplitude": list(sphere.amplitude),
            "frequency": sphere.frequency,
        }
        out["safety"] = task.safety
        out["deceleration"] = task.deceleration
    elif isinstance(task, EffortTask):
        frames = [c.frame for c in contacts]
        missing = [c.frame for c in task.supports if c.frame not in frames]
        if missing:
            raise InvalidInput(
                f"task {task.name!r}: supports {missing} are not contacts of the stack; a "
                "scenario file names supports among its [[contacts]]"
            )
        out["weights"] = dict(task.weights)
        out["model"] = task.model
        out["supports"] = [c.frame for c in task.supports]
    else:
        raise InvalidInput(f"task {task.name!r}: kind {task.kind!r} has no scenario-file form")
    return out


def _gains(gains: Gains) -> Table:
    out: Table = {"kp": gains.kp}
    for key in ("kv", "vmax", "amax"):
        value = getattr(gains, key)
        if value is not None:
            out[key] = value
    return out


def _target(target: Target) -> Table:
    if target.absolute is not None:
        return {"absolute": list(target.absolute)}
    return {"relative": list(target.relative or ())}


def _bound(bound: Bound) -> Table:
    out: Table = {}
    if bound.lower is not None:
        out["lower"] = list(bound.lower)
    if bound.upper is not None:
        out["upper"] = list(bound.upper)
    return out


def _trajectory(trajectory: Trajectory) -> Table:
    if isinstance(trajectory, Sine):
        out: Table = {
            "kind": "sine",
            "amplitude": list(trajectory.amplitude),
            "frequency": trajectory.frequency,
        }
        if trajectory.centre is not None:
            out["centre"] = list(trajectory.centre)
        out["phase"] = trajectory.phase
        out["ramp"] = trajectory.ramp
        return out
    if isinstance(trajectory, Waypoints):
        return {
            "kind": "waypoints",
            "times": list(trajectory.times),
            "points": [list(p) for p in trajectory.points],
        }
    raise InvalidInput(
        f"a {type(trajectory).__name__} trajectory has no scenario-file form (sine, waypoints)"
    )


# -- TOML --------------------------------------------------------------------------------------
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {
    '"': '\\"',
    "\\": "\\\\",
    "\b": "\\b",
    "\t": "\\t",
    "\n": "\\n",
    "\f": "\\f",
    "\r": "\\r",
}


def dumps(table: Mapping[str, Any], *, inline: Sequence[str] = ()) -> str:
    """TOML text of ``table``: its plain keys, then each table value as a ``[section]`` and
    each list of tables as ``[[array]]`` items (one level down too: ``[[expect.claims]]``);
    tables inside those, and the top-level keys ``inline``, are inline tables."""
    lines: list[str] = []
    _section(lines, (), table, depth=0, inline=inline)
    return "\n".join(lines).lstrip("\n") + "\n"


def _section(
    lines: list[str],
    path: tuple[str, ...],
    table: Mapping[str, Any],
    depth: int,
    inline: Sequence[str] = (),
) -> None:
    later: list[tuple[str, Any]] = []
    for key, value in table.items():
        if key in inline:
            lines.append(f"{_key(key)} = {_value(value)}")
        elif (isinstance(value, Mapping) and depth == 0) or (_tables(value) and depth <= 1):
            later.append((key, value))
        else:
            lines.append(f"{_key(key)} = {_value(value)}")
    for key, value in later:
        header = ".".join(_key(k) for k in (*path, key))
        if isinstance(value, Mapping):
            lines += ["", f"[{header}]"]
            _section(lines, (*path, key), value, depth + 1)
        else:
            for item in value:
                lines += ["", f"[[{header}]]"]
                _section(lines, (*path, key), item, depth=2)


def _tables(value: Any) -> bool:
    """A non-empty list of tables (an array of tables)."""
    return (
        isinstance(value, list | tuple)
        and bool(value)
        and all(isinstance(v, Mapping) for v in value)
    )


def _key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else _string(key)


def _string(text: str) -> str:
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        x = float(value)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)  # the shortest string that reads back to the same double
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, Mapping):
        items = ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    raise InvalidInput(f"no TOML form for a {type(value).__name__}: {value!r}")
