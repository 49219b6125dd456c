"""The events of a comparison on its time axis: pushes, phase switches and runs that ended
early. Every time plot of the report marks them (:func:`compare.plots.mark_events`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenarios.scenario import Scenario

from .harness import Run


@dataclass(frozen=True)
class Event:
    """Something that happens at ``start`` (s), over ``[start, end]`` for a push (``end``
    None: an instant). ``kind`` is ``push``, ``phase`` or ``end`` (a run that fell, failed or
    was stopped); ``tag`` names it on the plots (``push``, ``phase 2``, ``hqp fell``),
    ``detail`` says what it is (the report lists them)."""

    kind: str
    start: float
    tag: str
    detail: str
    end: float | None = None

    def describe(self) -> str:
        """``phase 2 at 0.45 s: +hand_hold −right_hand``, ``push at 1–2 s: 15 N on …``."""
        when = f"{self.start:g} s" if self.end is None else f"{self.start:g}–{self.end:g} s"
        return f"{self.tag} at {when}" + (f": {self.detail}" if self.detail else "")


def horizon(runs: list[Run]) -> float:
    """The time axis of a comparison (s): the scenario's duration, whatever a run did."""
    return runs[0].scenario.duration


def _phase_changes(scenario: Scenario, tasks: list[str], t: float, before: float) -> str:
    """``+task −task lift F land F``: what the phase starting at ``t`` changes from the one
    in force at ``before`` (s; before the first phase, every task and contact), among
    ``tasks``."""

    def active(at: float) -> tuple[list[str], list[str]]:
        phase = scenario.phase_at(at)
        listed = tasks if phase is None or phase.tasks is None else phase.tasks
        return [n for n in listed if n in tasks], [c.frame for c in scenario.contacts_at(at)]

    (tasks0, contacts0), (tasks1, contacts1) = active(before), active(t)
    words = [f"+{n}" for n in tasks1 if n not in tasks0]
    words += [f"−{n}" for n in tasks0 if n not in tasks1]
    words += [f"lift {f}" for f in contacts0 if f not in contacts1]
    words += [f"land {f}" for f in contacts1 if f not in contacts0]
    return " ".join(words)


def events(runs: list[Run]) -> list[Event]:
    """The events inside the time axis (:func:`horizon`), in time order."""
    scenario = runs[0].scenario
    end = horizon(runs)
    out = []
    for push in scenario.pushes:
        if push.start < end:
            force = float(np.linalg.norm(push.force))
            detail = (
                f"{force:.3g} N on {push.body} (world {', '.join(f'{f:g}' for f in push.force)})"
            )
            until = min(push.start + push.duration, end)
            out.append(Event("push", push.start, "push", detail, until))
    tasks = list(runs[0].task_kinds)
    previous = -1.0
    for i, phase in enumerate(scenario.phases):
        if 0 < phase.start < end:
            changes = _phase_changes(scenario, tasks, phase.start, previous)
            out.append(Event("phase", phase.start, f"phase {i + 1}", changes))
        previous = phase.start
    for run in runs:
        if run.end != "completed" and run.end_time is not None:
            out.append(Event("end", run.end_time, f"{run.driver} {run.end}", run.end_message))
    return sorted(out, key=lambda e: e.start)
