"""Progress of long runs on stderr (tqdm): a live bar on a terminal, and a plain line every
few seconds otherwise (CI logs, redirected output), so that a long run is never silent."""

from __future__ import annotations

import sys
from typing import TextIO

from tqdm import tqdm

LINE_INTERVAL = 5.0  # s between progress lines without a terminal (none for shorter runs)


class _Lines:
    """A file for tqdm that turns its ``\\r``-refreshed bar into one line per refresh."""

    def __init__(self, file: TextIO) -> None:
        self.file = file
        self._last = ""

    def write(self, text: str) -> None:
        line = text.replace("\r", "").strip()
        if line and line != self._last:
            self.file.write(line + "\n")
            self._last = line

    def flush(self) -> None:
        self.file.flush()


class Progress:
    """``progress(label, k, n)``: step ``k`` of ``n`` of the run ``label``; one bar per label.

    Args:
        file: Where to write (stderr by default).
        interval: Seconds between lines when ``file`` is not a terminal; runs shorter than
            that print nothing.
        unit: What ``k`` counts (simulation steps by default).
    """

    def __init__(
        self, file: TextIO | None = None, *, interval: float = LINE_INTERVAL, unit: str = "step"
    ) -> None:
        self.file = file if file is not None else sys.stderr
        self.unit = unit
        self.tty = bool(getattr(self.file, "isatty", lambda: False)())
        self.interval = interval
        self._bars: dict[str, tqdm] = {}

    def __call__(self, label: str, k: int, n: int) -> None:
        bar = self._bars.get(label)
        if bar is None:
            bar = self._bars[label] = self._bar(label, n)
        bar.update(k - bar.n)
        if k >= n:
            bar.close()

    def _bar(self, label: str, n: int) -> tqdm:
        if self.tty:
            return tqdm(total=n, desc=label, unit=self.unit, file=self.file, leave=True)
        return tqdm(
            total=n,
            desc=label,
            unit=self.unit,
            file=_Lines(self.file),
            mininterval=self.interval,
            delay=self.interval,
            ascii=True,
            ncols=90,
        )

    def close(self) -> None:
        """End every bar (runs that stopped early: a fall, an interrupt)."""
        for bar in self._bars.values():
            bar.close()
