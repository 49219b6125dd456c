"""Friction pyramids and unilaterality of every contact force (dissertation §2.1, eq. 2.7–2.10).

Each 3D force variable ``f = s y`` (world-aligned; the contact normal is the frame's local z)
gets ``k`` facets inscribed in Coulomb's cone,
``(cos θᵢ t₁ + sin θᵢ t₂ − μ cos(π/k) n)·f ≤ 0`` with ``θᵢ = 2πi/k`` (N), and
``n·f ≥ f_min`` (N; shared over a sole's corners in the corner model).
"""

from __future__ import annotations

import numpy as np

from .base import ContactRows, Family


class FrictionPyramid(ContactRows):
    """Friction facets and the unilateral row of each force of the contacts.

    Args:
        blocks: The contacts' variable blocks.
        facets: k ≥ 3.
        friction: Include the facets.
        unilateral: Include ``n·f ≥ f_min``.
    """

    def __init__(self, blocks, *, facets: int, friction: bool, unilateral: bool) -> None:
        super().__init__()
        self.facets = facets
        self.friction = friction
        self.unilateral = unilateral
        angles = 2 * np.pi * np.arange(facets) / facets
        self._labels: list[str] = []
        self._min_force: list[float] = []
        row = 0
        for col, contact, block, share, label in self.blocks_forces(blocks):
            local = []
            if friction:
                mu = contact.friction * np.cos(np.pi / facets)
                local.append(
                    np.column_stack([np.cos(angles), np.sin(angles), -mu * np.ones(facets)])
                )
            if unilateral:
                local.append(np.array([[0.0, 0.0, 1.0]]))
            L = np.vstack(local)
            self._add(row, col, block, L, None)
            self._labels.append(label)
            self._min_force.append(contact.min_force * share)
            row += L.shape[0]
        self._rows = row

    @staticmethod
    def blocks_forces(blocks):
        """``(column in x, contact, block index, share of min_force, label)`` of every 3D
        force of the contacts (four per sole in the corner model; a sliding contact's force is
        its normal's alone: :class:`NormalForce`)."""
        out = []
        for index, b in enumerate(blocks):
            if b.contact.dim == 1:
                continue
            if b.corners:
                for i in range(4):
                    out.append(
                        (b.start + 3 * i, b.contact, index, 0.25, f"{b.contact.frame}:corner{i}")
                    )
            else:
                out.append((b.start, b.contact, index, 1.0, b.contact.frame))
        return out

    @property
    def rows(self) -> int:
        return self._rows

    def names(self):
        lower, upper = [], []
        for label in self._labels:
            if self.friction:
                lower += [""] * self.facets
                upper += [f"{label}:friction[{i}]" for i in range(self.facets)]
            if self.unilateral:
                lower.append(f"{label}:normal")
                upper.append("")
        return lower, upper

    def setup(self, C, lower, upper) -> None:
        for (row, *_), f_min in zip(self._entries, self._min_force, strict=True):
            if self.friction:
                upper[row : row + self.facets] = 0.0
            if self.unilateral:
                lower[row + (self.facets if self.friction else 0)] = f_min


class NormalForce(Family):
    """``f ≥ f_min`` (N) of each sliding contact's normal force ``f = s y`` (its one variable:
    :class:`scenarios.contacts.SlidingContact`, which the model gives no friction).

    Args:
        blocks: The contacts' variable blocks (those of one-variable contacts are used).
    """

    group = "contact"

    def __init__(self, blocks) -> None:
        self._entries = [(b.start, b.contact) for b in blocks if b.contact.dim == 1]

    @property
    def rows(self) -> int:
        return len(self._entries)

    def names(self):
        return [f"{c.frame}:normal" for _, c in self._entries], [""] * len(self._entries)

    def setup(self, C, lower, upper) -> None:
        for row, (_, contact) in enumerate(self._entries):
            lower[row] = contact.min_force

    def fill(self, step, C, lower, upper) -> None:
        for row, (col, _) in enumerate(self._entries):
            C[row, col] = step.scale
