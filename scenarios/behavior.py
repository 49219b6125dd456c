"""Behaviors: state machines whose states are actions (dissertation ch. 7, figs. 7.7–7.10).

An :class:`Action` is a named set of active tasks and contacts (§7.1: the primitives a
behavior sequences). A :class:`Behavior` starts in its ``initial`` action and follows the
first of its :class:`Transition` out of the current action whose :class:`Event` fires. The
events read what a run measures at a step (:class:`Moment`): the time, a task's error and
velocity, the normal forces MuJoCo measures at the contact frames, and the level reports of
the controller that acts (feasibility, §7.2.3 and fig. 7.10; blocked levels). Event kinds are
registered by their ``kind`` in :data:`EVENTS`; a new kind adds a class, not a branch.

A scenario's time-only ``[[phases]]`` are the behavior whose transitions are
:class:`AtTime` events (:func:`phases_behavior`).

A transition into an action without one of the current action's contacts first *unloads* it:
for ``Behavior.unload`` seconds the current action stays in force and the contact's normal
force is bounded by a ramp down to zero (:attr:`scenarios.contacts.Contact.ramp`), then the
new action starts. A contact an action adds is *loaded* over ``Behavior.load`` seconds: its
normal-force bound ramps up from zero.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import MISSING, dataclass, fields
from typing import Any, ClassVar

import numpy as np

from .errors import ScenarioError, closest_names
from .toml_table import TableReader, table_kind

# The transitions fired at one step follow each other (an action may last no time); past this
# many the behavior loops without time passing.
MAX_CHAIN = 32
# Times in an action are differences of clock readings (sums of dt): equal to 1e-9 s is equal.
TIME_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Level:
    """What an event reads of one priority level of the acting controller's last command:
    its tasks, κ (``cond``: :attr:`scenarios.command.LevelReport.cond_J`, eq. 3.41), whether
    the controller flags it infeasible and whether inequality rows block it."""

    tasks: tuple[str, ...]
    cond: float
    feasible: bool
    blocked: bool


@dataclass(frozen=True)
class Moment:
    """What the events of a step read.

    Attributes:
        t: The step's time (s).
        since: When the current action started (s).
        task: ``task(name) -> (error, velocity)``, the task's error (its units) and velocity
            (its units/s) at the step's state.
        normal_force: Measured normal force (N, along the contact normal into the robot) at
            every declared contact frame, after the previous step (0 before the first).
        levels: The acting controller's level reports of its last command (empty before it).
    """

    t: float
    since: float
    task: Callable[[str], tuple[np.ndarray, np.ndarray]]
    normal_force: Mapping[str, float]
    levels: Sequence[Level] = ()

    def level_of(self, task: str) -> Level | None:
        """The level holding ``task``; None when no level does (inactive, or no command)."""
        return next((lv for lv in self.levels if task in lv.tasks), None)


@dataclass(frozen=True)
class Event:
    """Base of event kinds: a frozen record of the event's parameters (its TOML keys, beside
    ``kind``) with :meth:`fired`. ``refers`` names the parameters holding a task name
    (``"task"``) or a contact frame (``"frame"``), checked against the scenario."""

    kind: ClassVar[str] = ""
    refers: ClassVar[tuple[str, str] | None] = None  # (parameter, "task" or "frame")
    doc: ClassVar[str] = ""

    def fired(self, m: Moment) -> bool:
        """Whether the event happens at the step of ``m``."""
        raise NotImplementedError

    def table(self) -> dict[str, Any]:
        """The event's keys in a ``[[behavior.transitions]]`` table."""
        out: dict[str, Any] = {"event": self.kind}
        for f in fields(self):
            out[f.name] = getattr(self, f.name)
        return out

    def describe(self) -> str:
        """``converged balance``, ``contact_made right_ankle_roll_link``, ``after 0.5 s``."""
        ref = self.refers
        return self.kind if ref is None else f"{self.kind} {getattr(self, ref[0])}"


EVENTS: dict[str, type[Event]] = {}


def event_kind(cls: type[Event]) -> type[Event]:
    """Register an event class under its ``kind``."""
    EVENTS[cls.kind] = cls
    return cls


@event_kind
@dataclass(frozen=True)
class AtTime(Event):
    """The scenario's clock reached ``time`` (s): ``t ≥ time`` (a ``[[phases]]`` start)."""

    time: float
    kind: ClassVar[str] = "at"
    doc: ClassVar[str] = "time = s (the run's clock)"

    def fired(self, m: Moment) -> bool:
        return m.t >= self.time

    def describe(self) -> str:
        return f"at {self.time:g} s"


@event_kind
@dataclass(frozen=True)
class AfterTime(Event):
    """The current action has lasted ``time`` (s, to :data:`TIME_TOLERANCE`)."""

    time: float
    kind: ClassVar[str] = "after"
    doc: ClassVar[str] = "time = s (in the action)"

    def fired(self, m: Moment) -> bool:
        return m.t - m.since >= self.time - TIME_TOLERANCE

    def describe(self) -> str:
        return f"after {self.time:g} s"


@event_kind
@dataclass(frozen=True)
class Converged(Event):
    """``task`` converged: ‖error‖ ≤ ``error`` and ‖velocity‖ ≤ ``velocity`` (its units)."""

    task: str
    error: float = 0.01
    velocity: float = 0.01
    kind: ClassVar[str] = "converged"
    refers: ClassVar[tuple[str, str] | None] = ("task", "task")
    doc: ClassVar[str] = "task = name, error = 0.01, velocity = 0.01 (the task's units)"

    def fired(self, m: Moment) -> bool:
        error, velocity = m.task(self.task)
        return bool(
            np.linalg.norm(error) <= self.error and np.linalg.norm(velocity) <= self.velocity
        )


@event_kind
@dataclass(frozen=True)
class ContactMade(Event):
    """MuJoCo measures a normal force of at least ``force`` (N) at ``frame``."""

    frame: str
    force: float = 10.0
    kind: ClassVar[str] = "contact_made"
    refers: ClassVar[tuple[str, str] | None] = ("frame", "frame")
    doc: ClassVar[str] = "frame = contact frame, force = 10 (N)"

    def fired(self, m: Moment) -> bool:
        return m.normal_force.get(self.frame, 0.0) >= self.force


@event_kind
@dataclass(frozen=True)
class ContactBroken(Event):
    """MuJoCo measures a normal force below ``force`` (N) at ``frame`` (never before the
    first step has measured one)."""

    frame: str
    force: float = 1.0
    kind: ClassVar[str] = "contact_broken"
    refers: ClassVar[tuple[str, str] | None] = ("frame", "frame")
    doc: ClassVar[str] = "frame = contact frame, force = 1 (N)"

    def fired(self, m: Moment) -> bool:
        force = m.normal_force.get(self.frame)
        return force is not None and force < self.force


@event_kind
@dataclass(frozen=True)
class Infeasible(Event):
    """The level holding ``task`` lost feasibility (§7.2.3, fig. 7.10): its κ exceeds
    ``cutoff`` or the controller flags it infeasible."""

    task: str
    cutoff: float = 20.0
    kind: ClassVar[str] = "infeasible"
    refers: ClassVar[tuple[str, str] | None] = ("task", "task")
    doc: ClassVar[str] = "task = name, cutoff = 20 (κ of its level, eq. 3.41)"

    def fired(self, m: Moment) -> bool:
        level = m.level_of(self.task)
        return level is not None and (not level.feasible or level.cond > self.cutoff)


@event_kind
@dataclass(frozen=True)
class Blocked(Event):
    """Inequality rows keep the level holding ``task`` from its optimum (hqp)."""

    task: str
    kind: ClassVar[str] = "blocked"
    refers: ClassVar[tuple[str, str] | None] = ("task", "task")
    doc: ClassVar[str] = "task = name"

    def fired(self, m: Moment) -> bool:
        level = m.level_of(self.task)
        return level is not None and level.blocked


@dataclass(frozen=True)
class Action:
    """A named set of active tasks and contacts (names from ``[[tasks]]`` and
    ``[[contacts]]``); None (the key omitted) means all of them, ``()`` none (free flight)."""

    name: str
    contacts: tuple[str, ...] | None = None
    tasks: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Transition:
    """From action ``source`` to action ``target`` when ``event`` fires."""

    source: str
    target: str
    event: Event


@dataclass(frozen=True)
class Behavior:
    """Actions, the transitions between them and the initial action. ``unload`` (s): how
    long a contact the next action drops is unloaded first (0: dropped at once); ``load``
    (s): how long a contact an action adds takes to carry its load (0: at once)."""

    actions: tuple[Action, ...]
    transitions: tuple[Transition, ...]
    initial: str
    unload: float = 0.0
    load: float = 0.0

    def action(self, name: str) -> Action:
        """The action named ``name``."""
        return next(a for a in self.actions if a.name == name)

    def next(self, current: str, m: Moment) -> Transition | None:
        """The first transition out of ``current`` (file order) whose event fires at ``m``."""
        for tr in self.transitions:
            if tr.source == current and tr.event.fired(m):
                return tr
        return None


def phases_behavior(phases: Sequence[Any]) -> Behavior:
    """The behavior of time-only phases (:class:`scenarios.scenario.Phase`, in increasing
    start): actions ``phase 1``, ``phase 2``… (after ``start``, every task and contact, when
    the first starts after 0), each followed by the next at its start time."""
    actions = [Action(f"phase {i + 1}", p.contacts, p.tasks) for i, p in enumerate(phases)]
    if not phases or phases[0].start > 0:
        actions.insert(0, Action("start"))
    offset = len(actions) - len(phases)
    transitions = [
        Transition(actions[i + offset - 1].name, actions[i + offset].name, AtTime(p.start))
        for i, p in enumerate(phases)
        if i + offset > 0
    ]
    return Behavior(tuple(actions), tuple(transitions), actions[0].name)


# -- the file form ------------------------------------------------------------------------------
BEHAVIOR_KEYS = {"initial", "unload", "load", "actions", "transitions"}
EXPECTED = {
    "initial": "the name of an action (omitted: the first)",
    "unload": "a time in seconds >= 0",
    "load": "a time in seconds >= 0",
    "actions": "an array of tables [[behavior.actions]] { name, tasks, contacts }",
    "transitions": "an array of tables [[behavior.transitions]] { from, to, event, ... }",
}


def _name_of(r: TableReader, key: str, valid: Sequence[str], what: str) -> str:
    name = r.get(key, str, f"the name of {what}")
    if name not in valid:
        raise _unknown(r, key, name, valid, what)
    return name


def _unknown(r: TableReader, key: str, name: str, valid: Sequence[str], what: str):
    close = closest_names(name, valid, n=3)
    return ScenarioError(
        r.file,
        r.key(key),
        f"{what}: " + (", ".join(valid) or "none declared"),
        name,
        hint=f"did you mean {' or '.join(repr(c) for c in close)}?" if close else "",
    )


def parse_behavior(file: str, raw: Any, *, frames: Sequence[str], tasks: Sequence[str]) -> Behavior:
    """The ``[behavior]`` table against the scenario's contact frames and task names."""
    top = TableReader(file, raw, "behavior", BEHAVIOR_KEYS)
    items = top.get("actions", list, EXPECTED["actions"])
    if not items:
        raise top.fail("actions", "a non-empty " + EXPECTED["actions"], items)
    actions: list[Action] = []
    for i, item in enumerate(items):
        r = TableReader(file, item, f"behavior.actions[{i}]", {"name", "tasks", "contacts"})
        name = r.get("name", str, "an action name")
        if not name or name in [a.name for a in actions]:
            raise r.fail("name", "a name no other action has", name)
        listed: dict[str, tuple[str, ...] | None] = {}
        for key, valid, what in (("contacts", frames, "contact frames"), ("tasks", tasks, "tasks")):
            names = r.names(key, None, what=what, empty=True)
            for n in names or ():
                if n not in valid:
                    raise _unknown(r, key, n, valid, f"{what} declared in [[{key}]]")
            listed[key] = names
        actions.append(Action(name, listed["contacts"], listed["tasks"]))
    names = [a.name for a in actions]
    initial = top.get("initial", str, EXPECTED["initial"], names[0])
    if initial not in names:
        raise _unknown(top, "initial", initial, names, "an action")
    ramps = {}
    for key in ("unload", "load"):
        ramps[key] = top.number(key, 0.0, expected=EXPECTED[key])
        if ramps[key] < 0:
            raise top.fail(key, EXPECTED[key], ramps[key])
    transitions = tuple(
        _parse_transition(file, item, i, names, frames, tasks)
        for i, item in enumerate(top.get("transitions", list, EXPECTED["transitions"], []))
    )
    return Behavior(tuple(actions), transitions, initial, **ramps)


def _parse_transition(
    file: str, raw: Any, i: int, actions: Sequence[str], frames, tasks
) -> Transition:
    prefix = f"behavior.transitions[{i}]"
    kind = table_kind(file, prefix, raw, EVENTS, key="event", expected="an event kind: ")
    cls = EVENTS[kind]
    params = {f.name: f for f in fields(cls)}
    r = TableReader(file, raw, prefix, {"from", "to", "event", *params})
    source = _name_of(r, "from", actions, "an action")
    target = _name_of(r, "to", actions, "an action")
    values: dict[str, Any] = {}
    for name, f in params.items():
        required = f.default is MISSING
        if f.type in ("str", str):
            valid = frames if cls.refers and cls.refers[1] == "frame" else tasks
            what = "contact frames" if valid is frames else "tasks"
            values[name] = _name_of(r, name, valid, f"one of the {what} declared")
        else:
            expected = "a number >= 0"
            value = r.number(name, ... if required else f.default, expected=expected)
            if value < 0:
                raise r.fail(name, expected, value)
            values[name] = value
    return Transition(source, target, cls(**values))


def behavior_table(behavior: Behavior) -> dict[str, Any]:
    """A behavior as the ``[behavior]`` table it parses from."""
    actions = []
    for a in behavior.actions:
        table: dict[str, Any] = {"name": a.name}
        if a.contacts is not None:
            table["contacts"] = list(a.contacts)
        if a.tasks is not None:
            table["tasks"] = list(a.tasks)
        actions.append(table)
    out: dict[str, Any] = {
        "initial": behavior.initial,
        "unload": behavior.unload,
        "load": behavior.load,
    }
    out["actions"] = actions
    out["transitions"] = [
        {"from": tr.source, "to": tr.target, **tr.event.table()} for tr in behavior.transitions
    ]
    return out
