"""Numbers over a sweep's rows: groups (controller and backend), axes and their values, the
rates and distributions the sweep report shows, and the worst runs."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

Row = Mapping[str, Any]
# Axes every run has; the report plots against them only when they take several values.
BUILT_IN_AXES = ("controller", "solver", "mode", "seed")


def group(row: Row) -> str:
    """``controller`` or ``controller / solver``: what the report compares."""
    return row["controller"] + (f" / {row['solver']}" if row["solver"] else "")


def groups(rows: Iterable[Row]) -> list[str]:
    return sorted({group(r) for r in rows})


def combo(row: Row) -> dict[str, Any]:
    return json.loads(row["combo"])


def label(value: Any) -> str:
    """An axis value as text (lists and tables compactly, as in TOML files)."""
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, str):
        return value
    return json.dumps(value, separators=(", ", " = ")).replace('"', "")


def axes(rows: Sequence[Row]) -> dict[str, list[Any]]:
    """The axes along which the runs differ (scenario keys, and ``mode`` when it varies;
    controller and solver are the groups, seeds the repetitions), each with its values in
    first-seen order."""
    out: dict[str, list[Any]] = {}
    for row in rows:
        for key, value in combo(row).items():
            if key in ("controller", "solver", "seed"):
                continue
            values = out.setdefault(key, [])
            if value not in values:
                values.append(value)
    return {k: v for k, v in out.items() if len(v) > 1}


def finished(rows: Iterable[Row]) -> list[Row]:
    """The rows of runs that finished (status ok): the ones with numbers."""
    return [r for r in rows if r["status"] == "ok"]


def task_names(rows: Iterable[Row]) -> list[str]:
    names: list[str] = []
    for row in rows:
        for t in row["tasks"] or ():
            if t["task"] not in names:
                names.append(t["task"])
    return names


def task_error(row: Row, task: str) -> float | None:
    for t in row["tasks"] or ():
        if t["task"] == task:
            return t["rms_error"]
    return None


def agreement(row: Row) -> tuple[int, int, int]:
    """(expected-equal steps, agreeing steps, disagreeing steps) over the run's pairs."""
    pairs = row["agreement"] or ()
    return (
        sum(p["expected_equal"] for p in pairs),
        sum(p["agree"] for p in pairs),
        sum(p["disagree"] for p in pairs),
    )


def agreement_rate(row: Row) -> float | None:
    equal, agree, _ = agreement(row)
    return agree / equal if equal else None


# What the report shows per run: (title, unit, value of a row or None).
METRICS: tuple[tuple[str, str, Callable[[Row], float | None]], ...] = (
    ("max friction usage (predicted)", "|f_t| / (μ f_n)", lambda r: r["max_friction_usage"]),
    ("max torsion usage (predicted)", "ratio", lambda r: r["max_torsion_usage"]),
    ("max torque usage", "|τ| / τ_max", lambda r: r["max_torque_usage"]),
    ("max joint-limit excess", "rad", lambda r: r["max_joint_limit_excess"]),
    ("agreement rate", "agreeing / expected-equal steps", agreement_rate),
    ("solve time, median", "µs", lambda r: r["solve_time_median_us"]),
    ("solve time, p99", "µs", lambda r: r["solve_time_p99_us"]),
)


def values(rows: Iterable[Row], of: Callable[[Row], float | None]) -> np.ndarray:
    out = [of(r) for r in rows]
    return np.array([x for x in out if x is not None and math.isfinite(x)], float)


def select(rows: Iterable[Row], **where: Any) -> list[Row]:
    """The rows of a group (``group=``) with the given axis values (other keywords)."""
    out = []
    for row in rows:
        if "group" in where and group(row) != where["group"]:
            continue
        c = combo(row)
        if all(c.get(k) == v for k, v in where.items() if k != "group"):
            out.append(row)
    return out


def fall_rate(rows: Sequence[Row]) -> float | None:
    done = finished(rows)
    return sum(bool(r["fell"]) for r in done) / len(done) if done else None


def _relative_errors(rows: Sequence[Row]) -> Callable[[Row], float]:
    medians = {}
    for task in task_names(rows):
        x = values(rows, lambda r, task=task: task_error(r, task))
        medians[task] = float(np.median(x)) if x.size else 0.0

    def worst_ratio(row: Row) -> float:
        ratios = [
            (t["rms_error"] or 0.0) / medians[t["task"]]
            for t in row["tasks"] or ()
            if medians.get(t["task"])
        ]
        return max(ratios, default=0.0)

    return worst_ratio


def worst(rows: Sequence[Row], n: int) -> list[Row]:
    """The ``n`` worst finished runs, worst first: a fall the scenario does not declare
    (earliest first), then the most failed claims, the most disagreeing steps, and the
    largest task RMS error relative to the sweep's median for that task."""
    done = finished(rows)
    ratio = _relative_errors(done)

    def badness(r: Row) -> tuple:
        unmeant = bool(r["fell"]) and not r["fall_meant"]
        return (
            not unmeant,
            r["fall_time"] if unmeant else 0.0,
            -(r["claims_failed"] or 0),
            -agreement(r)[2],
            -ratio(r),
            r["index"],
        )

    return sorted(done, key=badness)[:n]


def dtau_points(rows: Iterable[Row]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per group: (active inequality rows, largest Δτ at that count) of every run."""
    out: dict[str, tuple[list, list]] = {}
    for row in rows:
        for p in row["dtau_by_active"] or ():
            xs, ys = out.setdefault(group(row), ([], []))
            xs.append(p["active_rows"])
            ys.append(p["max_dtau"])
    return {g: (np.array(x, float), np.array(y, float)) for g, (x, y) in out.items()}
