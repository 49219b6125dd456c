"""The interface of an inequality family: a constraint that owns its rows.

A family contributes ``rows`` two-sided rows ``l ≤ C x ≤ u`` on the decision variables
``x = [q̈; y]`` of :mod:`hqp.layout` (y: contact force variables scaled by the robot mass).
It knows its row count and names once the step's structure is bound (contacts, options), and
fills the numbers of its rows in place at every step. The controller stacks whatever families
it is given, level by level (level 0: the constraint items; a motion level: its inequality
tasks, :class:`TaskFamily`); adding a family adds a module, not a flag.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .. import step_rows
from ..inequalities import Inequalities

if TYPE_CHECKING:
    from scenarios.contacts import Contact
    from scenarios.kinematics import Kinematics
    from scenarios.tasks import TaskTerm

INF = np.inf


@dataclass(frozen=True)
class ContactBlock:
    """Where one contact's variables sit in ``x`` and how they map to its wrench."""

    contact: Contact
    start: int  # first index of y_c in x
    size: int
    corners: bool


@dataclass
class StepData:
    """What the families read at one control step.

    Attributes:
        kin: Rigid-body quantities at the state.
        t: Time (s).
        blocks: Where each contact's variables sit in x.
        rotations: Each contact frame's rotation in the world (3 × 3), as ``blocks``.
        T, t0: Torques ``τ = T x + t0`` (N·m).
        scale: Force scaling s (kg): a contact force is ``s·y``.
        rotation_stack: ``rotations`` as one array (contacts × 3 × 3).
        terms: Per motion level of the stack, its evaluated tasks (what the rows of
            inequality tasks read).
    """

    kin: Kinematics
    t: float
    blocks: list[ContactBlock]
    rotations: list[np.ndarray]
    T: np.ndarray
    t0: np.ndarray
    scale: float
    rotation_stack: np.ndarray = field(default_factory=lambda: np.zeros((0, 3, 3)))
    terms: Sequence[Sequence[TaskTerm]] = ()


class Family:
    """Base of the inequality families.

    Attributes:
        group: The relaxation group (``"contact"``, ``"torque"``, ``"joint"``,
            ``"obstacle"``): :mod:`hqp.relax` gives way group by group.
    """

    group = ""

    @property
    def rows(self) -> int:
        """Number of rows (fixed once the family is built)."""
        raise NotImplementedError

    def names(self) -> tuple[list[str], list[str]]:
        """``(lower_names, upper_names)``, one per row ("" where a side is unbounded)."""
        raise NotImplementedError

    def setup(self, C: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Write the parts of the rows that never change (called once, on zero rows and
        ±inf bounds): a family's ``fill`` then only writes what moves."""

    def fill(self, step: StepData, C: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
        """Write this step's numbers into the views ``C`` (rows × nx), ``lower``, ``upper``."""
        raise NotImplementedError


class TaskFamily(Family):
    """A family that lowers one inequality task at its motion level.

    Attributes:
        task: The task's name.
    """

    task = ""

    def reference(self, achieved: np.ndarray) -> np.ndarray:
        """What a level report shows as the task's reference where it achieved ``achieved``
        (task units/s²): the nearest point its rows allow."""
        raise NotImplementedError


class ContactRows(Family):
    """A family of contact rows that are constant in the contact frame.

    Each entry holds rows ``L_f f_local + L_τ τ_local`` on a contact's local force (and
    torque) at its frame origin; in the world-aligned variables they are
    ``s [L_f Rᵀ, L_τ Rᵀ]`` with R the frame's rotation (:func:`hqp.step_rows.
    rotate_contact_rows`, one compiled call per step). Subclasses call :meth:`_add` for each
    entry and set the bounds in :meth:`setup`."""

    group = "contact"

    def __init__(self) -> None:
        self._entries: list[tuple[int, int, int, np.ndarray, np.ndarray | None]] = []
        self._table: tuple | None = None

    def _add(self, row: int, col: int, block: int, Lf: np.ndarray, Lt: np.ndarray | None):
        """Rows ``row…`` act on the contact variables at column ``col`` of contact ``block``:
        ``L_f`` on its force, ``L_τ`` on its torque (None: a 3D force)."""
        self._entries.append((row, col, block, Lf, Lt))
        self._table = None

    def table(self) -> tuple:
        """``(rows, cols, blocks, counts, L_f, L_τ, torque)`` of the entries, as
        :func:`hqp.step_rows.rotate_contact_rows` reads them (rows relative to the family)."""
        if self._table is None:
            e = self._entries
            self._table = (
                np.array([r for r, *_ in e], dtype=np.int64),
                np.array([c for _, c, *_ in e], dtype=np.int64),
                np.array([b for _, _, b, *_ in e], dtype=np.int64),
                np.array([Lf.shape[0] for *_, Lf, _ in e], dtype=np.int64),
                np.vstack([Lf for *_, Lf, _ in e]),
                np.vstack([np.zeros_like(Lf) if Lt is None else Lt for *_, Lf, Lt in e]),
                np.array([Lt is not None for *_, Lt in e]),
            )
        return self._table

    def fill(self, step: StepData, C, lower, upper) -> None:
        rows, cols, blocks, counts, Lf, Lt, torque = self.table()
        step_rows.rotate_contact_rows(
            C, rows, cols, blocks, counts, Lf, Lt, torque, step.rotation_stack, step.scale
        )


class LevelRows:
    """The inequality rows of one level: its families' rows stacked in order, their names
    and their relaxation groups (the rows a family's group spans). The arrays are allocated
    once; :meth:`fill` writes a step's numbers into them.

    Args:
        families: The level's families (:func:`hqp.families.registry.lower`).
        nx: Number of decision variables.
    """

    def __init__(self, families: Sequence[Family], nx: int) -> None:
        self.families = list(families)
        self.slices: list[slice] = []
        self.groups: dict[str, slice] = {}
        row = 0
        for family in self.families:
            self.slices.append(slice(row, row + family.rows))
            group = self.groups.get(family.group)
            start = group.start if group is not None else row
            self.groups[family.group] = slice(start, row + family.rows)
            row += family.rows
        self.C = np.zeros((row, nx))
        self.lower = np.full(row, -INF)
        self.upper = np.full(row, INF)
        for family, rows in zip(self.families, self.slices, strict=True):
            family.setup(self.C[rows], self.lower[rows], self.upper[rows])
        self._empty = None if row else Inequalities(self.C, self.lower, self.upper, self.names)

    @property
    def rows(self) -> int:
        return self.C.shape[0]

    def names(self) -> tuple[list[str], list[str]]:
        """``(lower, upper)`` names of the rows at the last filled step."""
        lower, upper = [], []
        for family in self.families:
            lo, up = family.names()
            lower += lo
            upper += up
        return lower, upper

    def fill(self, step: StepData) -> None:
        """Every family's numbers at this step."""
        for family, rows in zip(self.families, self.slices, strict=True):
            family.fill(step, self.C[rows], self.lower[rows], self.upper[rows])

    def inequalities(self) -> Inequalities:
        """The rows of the last fill (views, valid until the next; names built when asked)."""
        if self._empty is not None:
            return self._empty
        return Inequalities(self.C, self.lower, self.upper, self.names, self.groups)
