"""The events of a comparison on its time axis: pushes, action switches (phases) with the
unloading before them, and runs that ended early. Every time plot of the report marks them (:func:`compare.plots.mark_events`)."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from scenarios.scenario import Scenario

from .harness import Run


@dataclass(frozen=True)
class Event:
    """Something that happens at ``start`` (s), over ``[start, end]`` for a push (``end``
    None: an instant). ``kind`` is ``push``, ``phase`` (an action switch), ``unload`` (the
    contacts the next action drops, unloaded over ``[start, end]``) or ``end`` (a run that
    fell, failed or was stopped); ``tag`` names it on the plots (``push``, ``phase 2``,
    ``hqp fell``),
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


def _action_changes(scenario: Scenario, tasks: list[str], before: str, after: str) -> str:
    """``+task −task lift F land F``: what action ``after`` changes from action ``before``
    (names of the scenario's behavior), among ``tasks``."""
    behavior = scenario.state_machine()

    def active(name: str) -> tuple[list[str], list[str]]:
        action = behavior.action(name)
        listed = tasks if action.tasks is None else action.tasks
        frames = [c.frame for c in scenario.contacts]
        if action.contacts is not None:
            frames = [f for f in frames if f in action.contacts]
        return [n for n in listed if n in tasks], frames

    (tasks0, contacts0), (tasks1, contacts1) = active(before), active(after)
    words = [f"+{n}" for n in tasks1 if n not in tasks0]
    words += [f"−{n}" for n in tasks0 if n not in tasks1]
    words += [f"lift {f}" for f in contacts0 if f not in contacts1]
    words += [f"land {f}" for f in contacts1 if f not in contacts0]
    return " ".join(words)


def _switches(runs: list[Run], end: float) -> list[Event]:
    """The action switches of the runs (and the unloading before one) inside ``[0, end)``:
    one event for a switch every run made at the same time, else one per run (its tag names
    its driver)."""
    scenario, tasks = runs[0].scenario, list(runs[0].task_kinds)
    per_run = []
    for run in runs:
        marks = []
        for before, record in itertools.pairwise(run.phases):
            if before.unload is not None and 0 < before.unload < end:
                marks.append(
                    ("unload", before.unload, f"unload → {record.action}", "", record.start)
                )
            if 0 < record.start < end:
                detail = _action_changes(scenario, tasks, before.action, record.action)
                if not record.event.startswith("at "):
                    detail += f" (on {record.event})" if detail else f"on {record.event}"
                marks.append(("phase", record.start, record.action, detail, None))
        per_run.append(marks)
    shared = all(marks == per_run[0] for marks in per_run)
    out = []
    for run, marks in zip(runs[:1] if shared else runs, per_run, strict=False):
        prefix = "" if shared else f"{run.driver}: "
        out += [
            Event(kind, t, prefix + tag, detail, until) for kind, t, tag, detail, until in marks
        ]
    return out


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
    out += _switches(runs, end)
    for run in runs:
        if run.end != "completed" and run.end_time is not None:
            out.append(Event("end", run.end_time, f"{run.driver} {run.end}", run.end_message))
    return sorted(out, key=lambda e: e.start)
