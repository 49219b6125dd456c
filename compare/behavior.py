"""A run's behavior (:mod:`scenarios.behavior`) followed step by step.

:class:`Follower` holds the action in force in one run (each controller's closed-loop run
has its own event times) and decides at every step, from what the step measures
(:class:`scenarios.behavior.Moment`), whether a transition fires. A transition into an action
without one of the current contacts, with ``Behavior.unload`` > 0, first unloads them: the
current action stays in force with those contacts' normal forces ramped to zero
(:class:`scenarios.contacts.ForceRamp`, from the force the controller last commanded), and
the target action starts when the ramp ends. With ``Behavior.load`` > 0, a contact an action
adds has its normal force bounded by a ramp from zero up to the robot's weight. :attr:`Follower.phases` is what the run reports:
each action it went through, when, and the event that started it
(:func:`compare.outputs.run_summary` writes them, with the torque jumps at the run's contact
switches: :func:`compare.metrics.contact_switches`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

from scenarios.behavior import MAX_CHAIN, TIME_TOLERANCE, Action, Moment, Transition
from scenarios.contacts import ForceRamp
from scenarios.scenario import Scenario
from scenarios.stack import Stack


@dataclass
class PhaseRecord:
    """An action of a run: in force from ``start`` to ``end`` (s; None while it lasts),
    entered on ``event`` (``"initial"`` for the first); ``unload`` is the start of the
    unloading that ended it (s), when one did."""

    action: str
    start: float
    event: str
    end: float | None = None
    unload: float | None = None

    def as_dict(self) -> dict:
        """The record as the JSON outputs write it (``unload`` only when set)."""
        out = {"action": self.action, "start": self.start, "end": self.end, "event": self.event}
        if self.unload is not None:
            out["unload"] = self.unload
        return out


class Follower:
    """The action in force along one run, and the actions it went through.

    Args:
        scenario: The scenario (its :meth:`Scenario.state_machine`).
        weight: The robot's weight (N): where the ramp of a contact being loaded ends.
    """

    def __init__(self, scenario: Scenario, weight: float) -> None:
        self.scenario = scenario
        self.weight = weight
        self.behavior = scenario.state_machine()
        self.action: Action = self.behavior.action(self.behavior.initial)
        self.since = 0.0
        self.ramps: dict[str, ForceRamp] = {}  # the contacts being unloaded or loaded
        self._pending: tuple[Transition, float] | None = None  # and when its unloading ends
        self._loaded = float("inf")  # when the loading ramps end
        self.phases = [PhaseRecord(self.action.name, 0.0, "initial")]

    def view(self, stack: Stack) -> Stack:
        """``stack`` as the current action (and its ramps) puts it in force."""
        return self.scenario.stack_for(stack, self.action, self.ramps)

    def advance(
        self,
        t: float,
        moment: Callable[[float], Moment],
        load: Callable[[str], float],
    ) -> bool:
        """Fire the transitions of the step at ``t`` (s), one after the other while they fire
        (at most :data:`scenarios.behavior.MAX_CHAIN`). ``moment(since)`` gives what the
        events read; ``load(frame)`` the normal force (N) a contact carries now, where its
        unloading ramp starts. True when the stack view changed."""
        changed = False
        if t >= self._loaded - TIME_TOLERANCE:
            self.ramps, self._loaded, changed = {}, float("inf"), True
        for _ in range(MAX_CHAIN):
            if self._pending is not None:
                transition, until = self._pending
                if t < until - TIME_TOLERANCE:
                    break
                self._pending, self.ramps = None, {}
                self._enter(transition, t)
                changed = True
                continue
            transition = self.behavior.next(self.action.name, moment(self.since))
            if transition is None:
                break
            dropped = self._dropped(self.behavior.action(transition.target))
            if self.behavior.unload > 0 and dropped:
                duration = self.behavior.unload
                self.ramps = {f: ForceRamp(t, duration, max(load(f), 0.0), 0.0) for f in dropped}
                self._loaded = float("inf")
                self._pending = (transition, t + duration)
                self.phases[-1].unload = t
                changed = True
                break
            self._enter(transition, t)
            changed = True
        return changed

    def _dropped(self, target: Action) -> list[str]:
        """The contacts in force now that ``target`` leaves out."""
        now = self._frames(self.action)
        after = self._frames(target)
        return [f for f in now if f not in after]

    def _frames(self, action: Action) -> list[str]:
        frames = [c.frame for c in self.scenario.contacts]
        return frames if action.contacts is None else [f for f in frames if f in action.contacts]

    def _enter(self, transition: Transition, t: float) -> None:
        before = self._frames(self.action)
        self.phases[-1].end = t
        self.action = self.behavior.action(transition.target)
        added = [f for f in self._frames(self.action) if f not in before]
        duration = self.behavior.load
        self.ramps = {f: ForceRamp(t, duration, 0.0, self.weight) for f in added if duration > 0}
        self._loaded = t + duration if self.ramps else float("inf")
        self.since = t
        self.phases.append(PhaseRecord(self.action.name, t, transition.event.describe()))

    def close(self, t: float | None) -> None:
        """End the last action at the run's end ``t`` (s)."""
        self.phases[-1].end = t

    def contacts(self) -> tuple[str, ...]:
        """The contact frames in force now (unloading ones included)."""
        return tuple(self._frames(self.action))


def normal_forces(wrenches: Mapping[str, list], rotations: Mapping[str, list]) -> dict[str, float]:
    """The latest normal force (N, along the contact normal: the z column of its rotation)
    of every frame with a recorded world-aligned wrench."""
    return {
        f: float(rotations[f][-1][:, 2] @ w[-1][:3])
        for f, w in wrenches.items()
        if w and f in rotations
    }
