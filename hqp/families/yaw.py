"""The yaw moment of each sole inside its contact wrench cone (Caron, Pham, Nakamura, ICRA
2015, eq. 15–16; rows from :func:`scenarios.contacts.yaw_rows`, constant in the contact
frame): eight rows per sole (N·m). Without them the yaw moment is free, which no sole can
deliver on a low-friction floor."""

from __future__ import annotations

import numpy as np

from scenarios.contacts import yaw_rows

from .base import ContactRows


class YawMoment(ContactRows):
    """Yaw rows of the surface contacts whose variables are their wrench.

    Args:
        soles: ``[(block index, block)]`` of those contacts.
        scale: The rectangle scale (as the CoP rows).
        facets: k of the friction pyramid (the yaw rows use its inscribed μ cos(π/k)).
    """

    def __init__(self, soles, *, scale: float, facets: int) -> None:
        super().__init__()
        self._frames = []
        for r, (index, b) in enumerate(soles):
            mu = b.contact.friction * np.cos(np.pi / facets)
            L = yaw_rows(b.contact.sole.scaled(scale), np.eye(3), mu)
            self._add(8 * r, b.start, index, L[:, :3].copy(), L[:, 3:].copy())
            self._frames.append(b.contact.frame)

    @property
    def rows(self) -> int:
        return 8 * len(self._frames)

    def names(self):
        lower, upper = [], []
        for f in self._frames:
            lower += [""] * 8
            upper += [f"{f}:friction_yaw_max[{i}]" for i in range(4)]
            upper += [f"{f}:friction_yaw_min[{i}]" for i in range(4)]
        return lower, upper

    def setup(self, C, lower, upper) -> None:
        upper[:] = 0.0
