"""Two-sided inequality rows with names: ``l ≤ C x ≤ u`` (level 0 and inequality tasks)."""

from __future__ import annotations

import numpy as np


class Inequalities:
    """Two-sided rows ``l ≤ C x ≤ u`` with a name for each side of each row.

    Names are built lazily (only when a report asks for the active rows): ``names`` is a
    callable returning ``(lower_names, upper_names)``. ``groups`` maps each row family
    (``"contact"``, ``"torque"``, ``"joint"``, ``"obstacle"``) to its rows.
    """

    def __init__(self, C, lower, upper, names, groups: dict[str, slice] | None = None) -> None:
        self.C = C
        self.lower = lower
        self.upper = upper
        self.groups = groups or {}
        self._names = names
        self._cache: tuple[list[str], list[str]] | None = None
        self._scales: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def lower_names(self) -> list[str]:
        if self._cache is None:
            self._cache = self._names()
        return self._cache[0]

    @property
    def upper_names(self) -> list[str]:
        if self._cache is None:
            self._cache = self._names()
        return self._cache[1]

    @property
    def size(self) -> int:
        return self.C.shape[0]

    def violation(self, x: np.ndarray) -> float:
        """Largest violation (in the rows' units), scaled by 1 + |bound|."""
        if self.C.shape[0] == 0:
            return 0.0
        y = self.C @ x
        if self._scales is None:  # 1 + |bound|, the same for every x of this step
            self._scales = (1.0 + np.abs(self.upper), 1.0 + np.abs(self.lower))
        su, sl = self._scales
        with np.errstate(invalid="ignore"):
            over = (y - self.upper) / su
            under = (self.lower - y) / sl
        # ±inf bounds give nan or -inf here, which max ignores through fmax.
        return float(np.fmax(np.fmax.reduce(over), np.fmax.reduce(under)))

    def with_bounds(self, lower: np.ndarray, upper: np.ndarray) -> Inequalities:
        """The same rows (and names) with other bounds."""
        return self.with_rows(self.C, lower, upper)

    def with_rows(self, C: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> Inequalities:
        """The same names and groups on other rows (e.g. in other coordinates)."""
        out = Inequalities(C, lower, upper, self._names, self.groups)
        out._cache = self._cache
        return out

    def select(self, rows: slice) -> Inequalities:
        """The rows in ``rows`` with their names (no groups)."""

        def names() -> tuple[list[str], list[str]]:
            return self.lower_names[rows], self.upper_names[rows]

        return Inequalities(self.C[rows], self.lower[rows], self.upper[rows], names)

    def active(self, x: np.ndarray, tol: float = 1e-6) -> tuple[str, ...]:
        """Names of the rows at (or beyond) a bound."""
        if self.C.shape[0] == 0:
            return ()
        y = self.C @ x
        out = []
        up, lo = reached(y, self.lower, self.upper, tol)
        for i in np.flatnonzero(up):
            out.append(self.upper_names[i])
        for i in np.flatnonzero(lo):
            out.append(self.lower_names[i])
        return tuple(out)


def reached(
    y: np.ndarray, lower: np.ndarray, upper: np.ndarray, tol: float
) -> tuple[np.ndarray, np.ndarray]:
    """``(up, lo)``: the rows ``y`` at or beyond their upper bound, and at or beyond their
    lower bound, within ``tol·(1 + |bound|)`` (a row with equal bounds can be in both; an
    infinite bound is never reached)."""
    with np.errstate(invalid="ignore"):
        up = y >= upper - tol * (1.0 + np.abs(upper))
        lo = y <= lower + tol * (1.0 + np.abs(lower))
    return up, lo


def stacked_labels(parts: list[Inequalities]):
    """``(names, groups)`` of the rows of ``parts`` stacked in order (rows, names and groups
    concatenated; the rows are stacked by the caller, e.g. :func:`hqp.reduced_rows.shift_stacked`)."""
    parts = [p for p in parts if p.size]
    groups: dict[str, slice] = {}
    row = 0
    for p in parts:
        for name, sl in p.groups.items():
            groups[name] = slice(row + sl.start, row + sl.stop)
        row += p.size

    def names(parts=parts):
        lower, upper = [], []
        for p in parts:
            lower += p.lower_names
            upper += p.upper_names
        return lower, upper

    return names, groups
