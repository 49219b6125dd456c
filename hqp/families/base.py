"""The interface of an inequality family: a constraint that owns its rows.

A family contributes ``rows`` two-sided rows ``l ≤ C x ≤ u`` on the decision variables
``x = [q̈; y]`` of :mod:`hqp.layout` (y: contact force variables scaled by the robot mass).
It knows its row count and names once the step's structure is bound (contacts, options), and
fills the numbers of its rows in place at every step. The controller stacks whatever families
it is given; adding a family adds a module, not a flag.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from scenarios.kinematics import Kinematics

    from ..layout import ContactBlock

INF = np.inf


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
    """

    kin: Kinematics
    t: float
    blocks: list[ContactBlock]
    rotations: list[np.ndarray]
    T: np.ndarray
    t0: np.ndarray
    scale: float
    extra: dict = field(default_factory=dict)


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


class ContactRows(Family):
    """A family of contact rows that are constant in the contact frame.

    Each entry holds rows ``L_f f_local + L_τ τ_local`` on a contact's local force (and
    torque) at its frame origin; in the world-aligned variables they are
    ``s [L_f Rᵀ, L_τ Rᵀ]`` with R the frame's rotation — two small products per entry and
    step. Subclasses fill ``self._entries`` with ``(first row, column in x, block index, L_f,
    L_τ or None)`` and set the bounds in :meth:`setup`."""

    group = "contact"

    def __init__(self) -> None:
        self._entries: list[tuple[int, int, int, np.ndarray, np.ndarray | None]] = []

    def fill(self, step: StepData, C, lower, upper) -> None:
        s = step.scale
        for row, col, index, Lf, Lt in self._entries:
            Rt = step.rotations[index].T
            r = Lf.shape[0]
            C[row : row + r, col : col + 3] = (s * Lf) @ Rt
            if Lt is not None:
                C[row : row + r, col + 3 : col + 6] = (s * Lt) @ Rt
