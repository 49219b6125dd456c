"""The fixed layout of the control step: arrays allocated once per stack structure.

A stack's equality levels (:attr:`scenarios.Stack.equality_levels`: the analytic law has no
inequality tasks, so bound tasks are left out) and its contacts fix the shapes of everything
the step stacks: the levels' Jacobians, drifts and references (one array each, level k owning
a block of rows) and the support Jacobian Js with its drift. :class:`StepLayout` allocates
them once and :meth:`StepLayout.fill` writes only numbers at each step. The layout is keyed on the
*structure* (the priorities with their task names and dimensions, the contact frames with their
dimensions), not on the stack object: the views ``Stack.with_contacts`` / ``with_tasks`` that a
scenario builds at every step reuse it, and a phase that switches contacts or tasks gets a new
one.
"""

from __future__ import annotations

from collections.abc import Hashable
from itertools import pairwise

import numpy as np

from scenarios.kinematics import Kinematics
from scenarios.stack import Stack

from .prioritized import LevelSpec, StackedLevels


def structure_key(stack: Stack) -> Hashable:
    """What fixes a stack's layout: ``((priority, ((task, dim), …)), …)`` of its equality
    levels and the contacts' ``(frame, dim)``."""
    return (
        tuple((p, tuple((t.name, t.dim) for t in tasks)) for p, tasks in stack.equality_levels),
        tuple((c.frame, c.dim) for c in stack.contacts),
    )


def _row_blocks(dims: list[int]) -> list[slice]:
    """Consecutive row blocks of the given sizes."""
    ends = np.cumsum([0, *dims]).tolist()
    return [slice(a, b) for a, b in pairwise(ends)]


class StepLayout:
    """The step's stacked arrays for one stack structure (see the module docstring).

    Attributes:
        key: The structure (:func:`structure_key`).
        levels: The prioritized levels (:class:`StackedLevels`), one per priority.
        macro: The same rows as one macro task (2.71, 3.7).
        Js, Js_drift: The support Jacobian (ms × nv) and J̇s v (ms), contacts in stack order.

    The arrays are overwritten by every :meth:`fill`; the level specs are views of them.
    """

    def __init__(self, stack: Stack, nv: int) -> None:
        self.key = structure_key(stack)
        levels = stack.equality_levels
        tasks = [t for _, level in levels for t in level]
        self._task_rows = _row_blocks([t.dim for t in tasks])
        M = self._task_rows[-1].stop if tasks else 0
        J, drift, a_ref, f_extra = np.zeros((M, nv)), np.zeros(M), np.zeros(M), np.zeros(M)
        level_rows = _row_blocks([sum(t.dim for t in level) for _, level in levels])
        specs = tuple(
            LevelSpec(
                priority,
                tuple(t.name for t in level),
                J[r],
                drift[r],
                a_ref[r],
                rows=tuple((t.name, t.dim) for t in level),
                blocks=tuple(b for t in level for b in t.unit_blocks),
                operational=not all(t.joint_space for t in level),
            )
            for (priority, level), r in zip(levels, level_rows, strict=True)
        )
        offsets = np.array([0, *(r.stop for r in level_rows)], dtype=np.int64)
        self.levels = StackedLevels(specs, J, drift, a_ref, f_extra, offsets)
        macro = LevelSpec(
            min((s.priority for s in specs), default=1),
            tuple(t.name for t in tasks),
            J,
            drift,
            a_ref,
            rows=tuple((t.name, t.dim) for t in tasks),
            blocks=tuple(b for t in tasks for b in t.unit_blocks),
            operational=not all(t.joint_space for t in tasks),
        )
        self.macro = StackedLevels(
            (macro,) if specs else (),
            J,
            drift,
            a_ref,
            f_extra,
            np.array([0, M] if specs else [0], dtype=np.int64),
        )
        self._contact_rows = _row_blocks([c.dim for c in stack.contacts])
        ms = self._contact_rows[-1].stop if stack.contacts else 0
        self.Js, self.Js_drift = np.zeros((ms, nv)), np.zeros(ms)

    def fill(self, kin: Kinematics, stack: Stack, t: float) -> None:
        """Evaluate ``stack``'s tasks and contacts (same structure as the layout's) at the
        state of ``kin`` and time ``t`` (s) into the layout's arrays."""
        J, drift, a_ref = self.levels.J, self.levels.drift, self.levels.a_ref
        rows = iter(self._task_rows)
        for _, tasks in stack.equality_levels:
            for task in tasks:
                term = task.evaluate(kin, t)
                r = next(rows)
                J[r] = term.J
                drift[r] = term.drift
                a_ref[r] = term.a_ref
        for c, r in zip(stack.contacts, self._contact_rows, strict=True):
            self.Js[r] = c.jacobian(kin)
            self.Js_drift[r] = c.drift(kin)
