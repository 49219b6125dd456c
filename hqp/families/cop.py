"""The centre of pressure of each sole inside its (scaled) rectangle (Caron, Pham, Nakamura,
"Stability of surface contacts for humanoid robots", ICRA 2015, eq. 13–14).

With the sole-frame wrench ``(f, τ)`` at the frame origin and the sole plane at height z, the
CoP is ``p_x = (z f_x − τ_y)/f_z``, ``p_y = (z f_y + τ_x)/f_z`` (m); the rows keep
``x₀ f_z ≤ p_x f_z ≤ x₁ f_z`` (and y), linear in the wrench: four rows per sole (N·m),
constant in the contact frame.
"""

from __future__ import annotations

import numpy as np

from .base import ContactRows


class CentreOfPressure(ContactRows):
    """CoP rows of the surface contacts whose variables are their wrench.

    Args:
        soles: ``[(block index, block)]`` of those contacts.
        scale: The rectangle is scaled by this about its centre (0 < s ≤ 1).
    """

    def __init__(self, soles, *, scale: float) -> None:
        super().__init__()
        self._frames = []
        for r, (index, b) in enumerate(soles):
            sole = b.contact.sole.scaled(scale)
            z = sole.z
            (x0, x1), (y0, y1) = sole.x, sole.y
            px = np.array([z, 0.0, 0.0, 0.0, -1.0, 0.0])  # CoP x · f_z, local wrench
            py = np.array([0.0, z, 0.0, 1.0, 0.0, 0.0])
            fz = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
            L = np.vstack([px - x1 * fz, x0 * fz - px, py - y1 * fz, y0 * fz - py])
            self._add(4 * r, b.start, index, L[:, :3].copy(), L[:, 3:].copy())
            self._frames.append(b.contact.frame)

    @property
    def rows(self) -> int:
        return 4 * len(self._frames)

    def names(self):
        lower, upper = [], []
        for f in self._frames:
            lower += [""] * 4
            upper += [f"{f}:cop_x_max", f"{f}:cop_x_min", f"{f}:cop_y_max", f"{f}:cop_y_min"]
        return lower, upper

    def setup(self, C, lower, upper) -> None:
        upper[:] = 0.0
