"""The normal-force ramp of a contact being unloaded before it is removed, or loaded after it
was added: ``n·f ≤ f_max(t)`` (N) on every force of the contact
(:class:`scenarios.contacts.ForceRamp`; shared over a sole's corners in the corner model), so
that the load leaves or reaches it over the ramp instead of at once (no torque jump at the
switch)."""

from __future__ import annotations

from .base import Family, StepData
from .friction import FrictionPyramid


class ForceRampRows(Family):
    """One row ``s n_wᵀ y ≤ share · f_max(t)`` per force of each ramped contact, with
    ``n_w`` the contact normal in the world (the z column of its rotation) and ``s`` the
    force scaling (``f = s y``)."""

    group = "contact"

    def __init__(self, blocks) -> None:
        self._forces = [
            (col, contact, index, share, label)
            for col, contact, index, share, label in FrictionPyramid.blocks_forces(blocks)
            if contact.ramp is not None
        ]

    @property
    def rows(self) -> int:
        return len(self._forces)

    def names(self):
        return [""] * self.rows, [f"{label}:ramp" for *_, label in self._forces]

    def fill(self, step: StepData, C, lower, upper) -> None:
        for row, (col, contact, index, share, _) in enumerate(self._forces):
            C[row, col : col + 3] = step.scale * step.rotations[index][:, 2]
            upper[row] = share * contact.ramp.bound(step.t)


def ramp_families(blocks) -> list[Family]:
    """The rows of the ramped contacts among ``blocks`` (none: no family)."""
    ramp = ForceRampRows(blocks)
    return [ramp] if ramp.rows else []
