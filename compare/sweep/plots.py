"""Figures of the sweep report (matplotlib, Agg), returned as PNG bytes: per axis, box plots
of each metric per axis value and group; Δτ against the number of active inequality rows."""

from __future__ import annotations

import io
from collections.abc import Callable, Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from . import aggregate as agg

PALETTE = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
DTAU_FLOOR = 1e-16  # Δτ plotted from this value (log scale; an exact agreement is 0)


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    plt.close(fig)
    return buf.getvalue()


def _boxes(ax, rows, key: str, values: Sequence[Any], groups: Sequence[str], of) -> None:
    width = 0.8 / len(groups)
    for gi, g in enumerate(groups):
        data, positions = [], []
        for vi, value in enumerate(values):
            x = agg.values(agg.select(rows, group=g, **{key: value}), of)
            if x.size:
                data.append(x)
                positions.append(vi + (gi - (len(groups) - 1) / 2) * width)
        if data:
            box = ax.boxplot(data, positions=positions, widths=width * 0.9, patch_artist=True)
            for patch in box["boxes"]:
                patch.set_facecolor(PALETTE[gi % len(PALETTE)])
                patch.set_alpha(0.6)
    ax.set_xticks(range(len(values)), [agg.label(v) for v in values], rotation=30, fontsize=8)
    ax.set_xlim(-0.6, len(values) - 0.4)


def _fall_bars(ax, rows, key: str, values: Sequence[Any], groups: Sequence[str]) -> None:
    width = 0.8 / len(groups)
    for gi, g in enumerate(groups):
        rates = [agg.fall_rate(agg.select(rows, group=g, **{key: v})) for v in values]
        xs = np.arange(len(values)) + (gi - (len(groups) - 1) / 2) * width
        ax.bar(
            xs,
            [np.nan if r is None else r for r in rates],
            width=width * 0.9,
            color=PALETTE[gi % len(PALETTE)],
            label=g,
        )
    ax.set_ylim(0, 1.05)
    ax.set_xticks(range(len(values)), [agg.label(v) for v in values], rotation=30, fontsize=8)
    ax.legend(fontsize=7)


def axis_figure(rows, key: str, values: Sequence[Any], groups: Sequence[str]) -> bytes:
    """Fall rate (bars) and, per axis value and group, box plots of every task's RMS error
    and every metric of :data:`aggregate.METRICS`."""
    done = agg.finished(rows)
    panels: list[tuple[str, str, Callable | None]] = [("fall rate", "runs that fell", None)]
    panels += [
        (f"{t}: RMS error", "", lambda r, t=t: agg.task_error(r, t)) for t in agg.task_names(done)
    ]
    panels += list(agg.METRICS)
    cols = 3
    nrows = -(-len(panels) // cols)
    fig, axes = plt.subplots(
        nrows, cols, figsize=(4.2 * cols, 3.2 * nrows), squeeze=False, constrained_layout=True
    )
    for ax, (title, unit, of) in zip(axes.flat, panels, strict=False):
        if of is None:
            _fall_bars(ax, rows, key, values, groups)
        else:
            _boxes(ax, done, key, values, groups, of)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(unit, fontsize=8)
        ax.set_xlabel(key, fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(panels) :]:
        ax.axis("off")
    return _png(fig)


def dtau_figure(rows) -> bytes | None:
    """The largest Δτ / max(1, |τ|∞) at each number of active inequality rows, every run
    and group; None when no run compared two controllers."""
    points = agg.dtau_points(agg.finished(rows))
    if not points:
        return None
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    for gi, (g, (x, y)) in enumerate(sorted(points.items())):
        jitter = (gi - (len(points) - 1) / 2) * 0.1
        ax.scatter(
            x + jitter,
            np.maximum(y, DTAU_FLOOR),
            s=10,
            alpha=0.6,
            color=PALETTE[gi % len(PALETTE)],
            label=g,
        )
    ax.set_yscale("log")
    ax.set_xlabel("active inequality rows at the step")
    ax.set_ylabel("max Δτ / max(1, |τ|∞)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _png(fig)
