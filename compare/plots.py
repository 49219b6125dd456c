"""Figures of a comparison report (matplotlib, Agg), returned as PNG bytes.

Every time plot spans the comparison's whole time axis (:func:`compare.timeline.horizon`),
so that a task a phase leaves out keeps the run's axis (its inactive stretches are shaded),
and marks the events of :func:`compare.timeline.events`: pushes (a red band), phase switches
and early run ends (a vertical line), each named at the top of the axes.
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D

from .centroidal import UNIT as MOMENTUM_UNIT
from .centroidal import angular_momentum, support_series
from .harness import Run
from .metrics import TASK_UNITS, PairVerdict, contact_series
from .timeline import Event, events, horizon

COLORS = {"analytic": "tab:blue", "hqp": "tab:orange", "placo": "tab:green"}
OTHER_COLORS = ("tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
AXIS_STYLES = ("-", "--", ":", "-.")
KAPPA_MAX = 1e8  # κ plotted up to this value
USAGE_MAX = 3.0  # friction and torsion usage plotted up to this value
SHOWN_JOINTS = 4  # posture panels: the joints with the largest RMS error
# Kinds whose coordinates get an axis each: a COM's z at 0.67 m would flatten its x and y.
SPLIT_KINDS = ("com", "position", "pose", "angular_momentum")
LEVEL_LABEL_CHARS = 44  # a level's legend label names its tasks up to about this length
PUSH_COLOR, PHASE_COLOR, INACTIVE_COLOR = "tab:red", "0.35", "0.88"


def _png(fig) -> bytes:
    buf = io.BytesIO()
    # The constrained layout (_figure) makes room for legends beside the axes: never cut.
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def _figure(width: float, height: float):
    return plt.figure(figsize=(width, height), layout="constrained")


def palette(names: Sequence[str]) -> dict[str, str]:
    """One colour per controller spec: the registry's own for ``analytic``, ``hqp`` and
    ``placo``, the others (``hqp:quadprog``, ``hqp:strict``) distinct ones in order."""
    out = {n: COLORS[n] for n in names if n in COLORS}
    free = [c for c in OTHER_COLORS if c not in out.values()]
    for i, name in enumerate(n for n in names if n not in COLORS):
        out[name] = free[i % len(free)]
    return out


def _colors(runs: list[Run]) -> dict[str, str]:
    return palette(list(dict.fromkeys([*runs[0].tracks, *(r.driver for r in runs)])))


def _longest(runs: list[Run]) -> Run:
    """The run with the most steps (the first of those): the one whose goals and phases the
    tracking panels draw, so that a run that fell early does not cut them short."""
    return max(runs, key=lambda r: r.steps)


def mark_events(ax, marks: list[Event], end: float, *, labels: bool = True) -> None:
    """Set the time axis to ``[0, end]`` and draw ``marks`` on ``ax``: a band for a push, a
    line for an action switch or a run's end (a band for an unloading), named at the top (``labels``)."""
    ax.set_xlim(0.0, end)
    for event in marks:
        if event.end is not None:
            color = PUSH_COLOR if event.kind == "push" else PHASE_COLOR
            ax.axvspan(event.start, event.end, color=color, alpha=0.1, lw=0)
        else:
            ax.axvline(event.start, color=PHASE_COLOR, ls="-.", lw=0.8)
        if labels:
            text = ax.text(
                event.start,
                0.98,
                event.tag + " ",
                transform=ax.get_xaxis_transform(),
                rotation=90,
                va="top",
                ha="right",
                fontsize=6,
                color=PUSH_COLOR if event.kind == "push" else PHASE_COLOR,
                clip_on=True,
            )
            text.set_in_layout(False)  # a label never moves the axes


def _shade_inactive(ax, t: np.ndarray, active: np.ndarray) -> None:
    """Grey bands where a phase leaves the task out (``active`` False), named once."""
    if active.all() or not len(t):
        return
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    edges = np.flatnonzero(np.diff(np.r_[False, ~active, False].astype(int)))
    for first, last in zip(edges[::2], edges[1::2], strict=True):
        a, b = float(t[first]), float(t[last - 1]) + dt
        ax.axvspan(a, b, color=INACTIVE_COLOR, alpha=0.6, lw=0, zorder=0)
        ax.text(
            (a + b) / 2,
            0.5,
            "inactive",
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="center",
            fontsize=7,
            color="0.45",
        )


def _shown_axes(run: Run, name: str) -> tuple[list[int], list[str]]:
    """The coordinates a tracking panel shows (indices into the task's error) and their
    labels: every axis, the position part of a pose, the worst joints of a posture."""
    kind = run.task_kinds.get(name, "")
    labels = list(run.task_axes.get(name, ()))
    if kind == "posture":
        e = np.asarray(run.task_error[name], float)
        with np.errstate(invalid="ignore"):
            rms = np.nan_to_num(np.sqrt(np.nanmean(e**2, axis=0)) if e.size else np.zeros(0))
        shown = sorted(np.argsort(-rms)[:SHOWN_JOINTS].tolist())
        return shown, [labels[j] for j in shown]
    shown = list(range(3 if kind == "pose" else len(labels)))
    return shown, [labels[j] for j in shown]


def _unit(kind: str) -> str:
    return TASK_UNITS.get(kind, "").split(",")[0]


def _quantity(kind: str) -> str:
    return {"angular_momentum": "momentum", "posture": "angle"}.get(kind, "position")


def _split_panel(fig, cell, runs, name, colors, marks, end) -> list:
    """One axis per coordinate (shared time axis): the goal (black, dashed) and each run's
    value. The top axis holds the title and the legend."""
    run0 = _longest(runs)
    kind = run0.task_kinds.get(name, "")
    shown, labels = _shown_axes(run0, name)
    grid = cell.subgridspec(len(shown), 1)
    axes = []
    for i, (axis, label) in enumerate(zip(shown, labels, strict=True)):
        ax = fig.add_subplot(grid[i], sharex=axes[0] if axes else None)
        ax.set_label(f"{name}:value")
        for run in runs:
            t = np.asarray(run.t)
            x = np.asarray(run.task_x[name], float)
            ax.plot(t, x[:, axis], color=colors[run.driver], lw=1.2)
        t0 = np.asarray(run0.t)
        xd = np.asarray(run0.task_x_des[name], float)
        ax.plot(t0, xd[:, axis], color="k", ls="--", lw=0.8)
        _shade_inactive(ax, t0, np.isfinite(xd[:, axis]))
        mark_events(ax, marks, end, labels=i == 0)
        ax.set_ylabel(f"{label} [{_unit(kind)}]", fontsize=8)
        ax.ticklabel_format(axis="y", useOffset=False)  # values as they are, no "+0.67"
        ax.tick_params(labelsize=7)
        if i < len(shown) - 1:
            ax.tick_params(labelbottom=False)
        axes.append(ax)
    what = "position part " if kind == "pose" else ""
    axes[0].set_title(
        f"{name} ({kind}): goal (black, dashed) and achieved {what}per coordinate", fontsize=9
    )
    handles = [Line2D([], [], color=colors[r.driver], label=r.driver) for r in runs]
    handles.append(Line2D([], [], color="k", ls="--", lw=0.8, label="goal"))
    axes[0].legend(handles=handles, fontsize=6, ncol=len(handles), loc="best")
    axes[-1].set_xlabel("t [s]")
    return axes


def _shared_panel(ax, runs, name, colors, marks, end) -> None:
    """Every shown coordinate on one axis (line style per coordinate): a posture's worst
    joints against their goals, or an orientation's or gaze's error per axis against 0."""
    run0 = _longest(runs)
    kind = run0.task_kinds.get(name, "")
    shown, labels = _shown_axes(run0, name)
    by_error = kind in ("orientation", "gaze")
    ax.set_label(f"{name}:value")
    for run in runs:
        t = np.asarray(run.t)
        e = np.asarray(run.task_error[name], float)
        x = np.asarray(run.task_x[name], float)
        xd = np.asarray(run.task_x_des[name], float)
        for j, axis in enumerate(shown):
            style = AXIS_STYLES[j % len(AXIS_STYLES)]
            values = e[:, axis] if by_error else x[:, axis]
            ax.plot(t, values, color=colors[run.driver], ls=style, lw=1.2)
            if run is run0 and not by_error:
                ax.plot(t, xd[:, axis], color="k", ls=style, lw=0.7, alpha=0.8)
    # The legend: a colour per run, a line style per coordinate, the goal in thin black.
    handles = [Line2D([], [], color=colors[r.driver], label=r.driver) for r in runs]
    handles += [
        Line2D([], [], color="0.4", ls=AXIS_STYLES[j % len(AXIS_STYLES)], label=label)
        for j, label in enumerate(labels)
    ]
    goal = "goal (0)" if by_error else "goal (thin black)"
    handles.append(Line2D([], [], color="k", lw=0.7, label=goal))
    if by_error:
        ax.axhline(0.0, color="k", lw=0.7)
        ax.set_title(f"{name} ({kind}): error per axis vs goal 0", fontsize=9)
        ax.set_ylabel("error [rad]")
    else:
        ax.set_title(
            f"{name} ({kind}): goal (black) and achieved, {len(shown)} joints with the largest "
            "RMS error",
            fontsize=9,
        )
        ax.set_ylabel(f"{_quantity(kind)} [{_unit(kind)}]")
    e0 = np.asarray(run0.task_error[name], float)
    _shade_inactive(ax, np.asarray(run0.t), np.isfinite(e0).all(axis=1) if e0.size else e0)
    mark_events(ax, marks, end)
    ax.legend(handles=handles, fontsize=6, ncol=2)
    ax.set_xlabel("t [s]")


def _error_panel(ax, runs, name, colors, marks, end) -> None:
    kind = runs[0].task_kinds.get(name, "")
    ax.set_label(f"{name}:norm")
    for run in runs:
        t = np.asarray(run.t)
        e = np.asarray(run.task_error[name], float)
        color = colors[run.driver]
        if kind == "pose":
            ax.semilogy(
                t,
                np.maximum(np.linalg.norm(e[:, :3], axis=1), 1e-12),
                color=color,
                label=f"{run.driver} position [m]",
            )
            ax.semilogy(
                t,
                np.maximum(np.linalg.norm(e[:, 3:], axis=1), 1e-12),
                color=color,
                ls="--",
                label=f"{run.driver} orientation [rad]",
            )
        else:
            ax.semilogy(
                t, np.maximum(np.linalg.norm(e, axis=1), 1e-12), color=color, label=run.driver
            )
    longest = _longest(runs)
    e0 = np.asarray(longest.task_error[name], float)
    _shade_inactive(ax, np.asarray(longest.t), np.isfinite(e0).all(axis=1))
    mark_events(ax, marks, end)
    ax.set_title(f"{name}: error norm", fontsize=9)
    ax.set_ylabel("|error|" + ("" if kind == "pose" else f" [{TASK_UNITS.get(kind, '')}]"))
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=6)


def task_tracking(runs: list[Run]) -> bytes | None:
    """Per task: the goal (dashed, black) and the achieved value, with units, and the error
    norm per driver. A COM, position, pose (its position) or momentum gets one axis per
    coordinate; orientation and gaze tasks show their error per axis against the goal 0
    (rotation vectors, rad); postures the joints with the largest RMS error."""
    names = list(runs[0].task_error)
    if not names:
        return None
    colors, marks, end = _colors(runs), events(runs), horizon(runs)
    heights = []
    for name in names:
        split = runs[0].task_kinds.get(name, "") in SPLIT_KINDS
        heights.append(max(2.8, 1.1 * len(_shown_axes(_longest(runs), name)[0])) if split else 2.8)
    fig = _figure(11, sum(heights))
    grid = fig.add_gridspec(len(names), 2, height_ratios=heights)
    for row, name in enumerate(names):
        if runs[0].task_kinds.get(name, "") in SPLIT_KINDS:
            _split_panel(fig, grid[row, 0], runs, name, colors, marks, end)
        else:
            _shared_panel(fig.add_subplot(grid[row, 0]), runs, name, colors, marks, end)
        _error_panel(fig.add_subplot(grid[row, 1]), runs, name, colors, marks, end)
    return _png(fig)


def differences(verdicts: list[tuple[str, PairVerdict]], runs: list[Run]) -> bytes:
    """Δτ and Δq̈ on a log scale, expected-equal steps shaded, tolerance line."""
    marks, end = events(runs), horizon(runs)
    fig = _figure(11, 3.0 * len(verdicts))
    axes = fig.subplots(len(verdicts), 1, squeeze=False)
    for ax, (label, v), run in zip(axes[:, 0], verdicts, runs, strict=True):
        t = np.asarray(run.t)
        ax.semilogy(t, np.maximum(v.dtau, 1e-16), label="Δτ / max(1, |τ|)")
        ax.semilogy(t, np.maximum(v.dqdd, 1e-16), label="|Δq̈|∞")
        ax.axhline(v.tolerance, color="k", ls="--", lw=0.8, label="tolerance")
        ee = v.expected_equal
        if ee.any():
            ax.fill_between(
                t,
                1e-16,
                1e6,
                where=ee,
                color="tab:green",
                alpha=0.12,
                label="expected equal",
                step="mid",
            )
        ax.set_ylim(1e-16, max(1e2, float(np.nanmax(np.r_[v.dtau, v.dqdd, 1.0])) * 10))
        mark_events(ax, marks, end)
        ax.set_title(f"{v.a} vs {v.b} on {label}'s states", fontsize=9)
        ax.set_ylabel("Δτ rel. [1], Δq̈ [rad/s², m/s²]")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        ax.set_xlabel("t [s]")
    return _png(fig)


def _levels_by_priority(track, skip: tuple[int, ...] = ()) -> dict[int, list]:
    """``{priority: [the level's row at each step, or None where it has none]}``."""
    priorities = sorted({lv.priority for step in track.levels for lv in step} - set(skip))
    return {
        p: [next((lv for lv in step if lv.priority == p), None) for step in track.levels]
        for p in priorities
    }


def level_label(priority: int, tasks: Sequence[str]) -> str:
    """``p1: balance, torso``: a level and its tasks, whole names only; past
    :data:`LEVEL_LABEL_CHARS` the rest is counted (``+2 more``), never cut mid-word."""
    text = f"p{priority}:"
    for i, task in enumerate(tasks):
        rest = len(tasks) - i - 1
        more = f" +{rest} more" if rest else ""
        if i and len(text) + len(task) + 2 + len(more) > LEVEL_LABEL_CHARS:
            return f"{text} +{len(tasks) - i} more"
        text += ("," if i else "") + f" {task}"
    return text


def conditioning(runs: list[Run], cutoff: float) -> bytes:
    """κ(J*) per level and controller (eq. 3.41), with the feasibility cutoff; steps a
    controller reports infeasible are marked ×. A level with rank 0 at a step (every
    direction already fixed by the levels above, e.g. hqp's Gauss-energy regularization
    below a full posture) has no κ there: it is left out, and named in the legend."""
    names = list(runs[0].tracks)
    marks, end = events(runs), horizon(runs)
    fig = _figure(11, 2.9 * len(names))
    axes = fig.subplots(len(names), 1, squeeze=False)
    run = runs[0]
    t = np.asarray(run.t)
    for ax, name in zip(axes[:, 0], names, strict=True):
        track = run.tracks[name]
        for p, rows in _levels_by_priority(track).items():
            kappa = np.array([np.nan if lv is None or lv.rank == 0 else lv.cond_J for lv in rows])
            label = level_label(p, next(lv.tasks for lv in rows if lv is not None))
            if not np.isfinite(kappa).any():
                ax.plot([], [], " ", label=f"{label} (rank 0: no κ, not plotted)")
                continue
            (line,) = ax.semilogy(t, np.clip(kappa, 1, KAPPA_MAX), label=label)
            bad = np.array([lv is not None and not lv.feasible for lv in rows])
            if bad.any():
                ax.semilogy(
                    t[bad], np.clip(kappa[bad], 1, KAPPA_MAX), "x", ms=3, color=line.get_color()
                )
        ax.axhline(cutoff, color="k", ls="--", lw=0.8, label=f"cutoff {cutoff:g}")
        ax.plot([], [], "kx", ms=3, label="step reported infeasible")
        mark_events(ax, marks, end)
        ax.set_title(f"κ(J*) per level — {name} (on {run.driver}'s states)", fontsize=9)
        ax.set_ylabel("κ(J*) [1]")
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        ax.set_xlabel("t [s]")
    return _png(fig)


RESIDUAL_FLOOR = 1e-12  # a met level's residual is drawn here (log scale)


def level_residuals(runs: list[Run]) -> bytes:
    """‖J q̈ + J̇ v − a_ref‖ per task level and controller over the run it drove (the first
    run when it drove none); steps where the inequalities blocked the level are marked ×."""
    names = list(runs[0].tracks)
    marks, end = events(runs), horizon(runs)
    fig = _figure(11, 2.9 * len(names))
    axes = fig.subplots(len(names), 1, squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        run = next((r for r in runs if r.driver == name), runs[0])
        track = run.tracks[name]
        t = np.asarray(run.t)
        for p, rows in _levels_by_priority(track, skip=(0,)).items():
            r = np.array([np.nan if lv is None else lv.residual for lv in rows])
            label = level_label(p, next(lv.tasks for lv in rows if lv is not None))
            (line,) = ax.semilogy(t, np.maximum(r, RESIDUAL_FLOOR), lw=0.8, label=label)
            bad = np.array([lv is not None and lv.blocked for lv in rows])
            if bad.any():
                ax.semilogy(
                    t[bad], np.maximum(r[bad], RESIDUAL_FLOOR), "x", ms=3, color=line.get_color()
                )
        ax.plot([], [], "kx", ms=3, label="blocked by inequalities")
        mark_events(ax, marks, end)
        ax.set_title(f"level residual — {name} ({run.driver}'s run)", fontsize=9)
        ax.set_ylabel("‖J q̈ + J̇ v − a_ref‖\n[m/s², rad/s²]")
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        ax.set_xlabel("t [s]")
    return _png(fig)


def _usage_line(ax, t, values, *, color, ls, lw, label) -> float:
    """Plot a usage series clipped at :data:`USAGE_MAX`; steps beyond it get a ▲ at the
    clip. Returns the series' largest value (0 when it has none)."""
    values = np.asarray(values, float)
    ax.plot(t, np.clip(values, 0, USAGE_MAX), color=color, ls=ls, lw=lw, label=label)
    with np.errstate(invalid="ignore"):
        over = values > USAGE_MAX
    if over.any():
        ax.plot(np.asarray(t)[over], np.full(over.sum(), USAGE_MAX), "^", ms=3, color=color)
    finite = values[np.isfinite(values)]
    return float(finite.max()) if finite.size else 0.0


def contacts(runs: list[Run]) -> bytes | None:
    """Friction usage |f_t|/(μ f_n) and torsion usage over time (clipped at
    :data:`USAGE_MAX`, said on the plot), and the measured CoP inside each sole."""
    run = runs[0]
    series = {r.driver: contact_series(r, r.driver) for r in runs}
    frames = [c.frame for c in run.scenario.contacts]
    if not frames:
        return None
    colors, marks, end = _colors(runs), events(runs), horizon(runs)
    fig = _figure(11, 2.8 * len(frames))
    axes = fig.subplots(len(frames), 2, squeeze=False)
    for row, frame in enumerate(frames):
        ax_u, ax_c = axes[row]
        largest = 0.0
        for r in runs:
            cs = next(c for c in series[r.driver] if c.frame == frame)
            t = np.asarray(r.t)
            color = colors[r.driver]
            lines = [
                (cs.usage_predicted, "-", 1.5, "predicted"),
                (cs.usage_measured, ":", 1.5, "MuJoCo"),
            ]
            if cs.torsion_predicted.size:
                lines.append((cs.torsion_predicted, "--", 0.8, "torsion predicted"))
            for values, ls, lw, what in lines:
                top = _usage_line(
                    ax_u, t, values, color=color, ls=ls, lw=lw, label=f"{r.driver} {what}"
                )
                largest = max(largest, top)
            if cs.cop_measured.size:
                ax_c.plot(
                    cs.cop_measured[:, 0],
                    cs.cop_measured[:, 1],
                    ".",
                    ms=2,
                    color=color,
                    label=r.driver,
                )
        ax_u.axhline(1.0, color="k", ls="--", lw=0.8, label="cone surface")
        if largest > USAGE_MAX:
            ax_u.plot([], [], "k^", ms=3, label=f"beyond {USAGE_MAX:g}: drawn at {USAGE_MAX:g}")
        ax_u.set_ylim(0.0, 1.05 * min(max(largest, 1.0), USAGE_MAX))
        mark_events(ax_u, marks, end)
        ax_u.set_title(
            f"{frame}: friction and torsion usage (loaded steps; 1 = cone surface)", fontsize=9
        )
        ax_u.set_ylabel(f"usage [1], clipped at {USAGE_MAX:g}")
        ax_u.set_xlabel("t [s]")
        ax_u.legend(fontsize=6)
        declared = next(c for c in run.scenario.contacts if c.frame == frame)
        sole = getattr(declared, "sole", None) or run.robot.soles.get(frame)
        if sole is not None:
            (x0, x1), (y0, y1) = sole.x, sole.y
            ax_c.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "k-", lw=1, label="sole")
        ax_c.set_aspect("equal", adjustable="datalim")
        ax_c.set_title(f"{frame}: measured CoP in the sole", fontsize=9)
        ax_c.set_xlabel("x [m] (contact frame)")
        ax_c.set_ylabel("y [m]")
        if ax_c.get_legend_handles_labels()[0]:  # a point contact with no CoP: nothing to name
            ax_c.legend(fontsize=6)
    return _png(fig)


def limits(runs: list[Run]) -> bytes:
    """Smallest joint position margin to a limit, and torque usage per joint group."""
    robot = runs[0].robot
    colors, marks, end = _colors(runs), events(runs), horizon(runs)
    groups: dict[str, list[int]] = {}
    for i, name in enumerate(robot.joint_names):
        key = next((g for g in ("leg", "hip", "knee", "ankle") if g in name), None)
        group = (
            "legs"
            if key
            else "arms"
            if any(k in name for k in ("shoulder", "elbow", "wrist", "arm", "gripper"))
            else "torso/head"
        )
        groups.setdefault(group, []).append(i)
    fig = _figure(4.2 * (1 + len(groups)), 3.2)
    axes = fig.subplots(1, 1 + len(groups))
    for run in runs:
        t = np.asarray(run.t)
        q = np.asarray(run.q)[:, 7:]
        margin = np.minimum(q - robot.q_min, robot.q_max - q).min(axis=1)
        axes[0].plot(t, margin, color=colors[run.driver], label=run.driver)
        tau = np.asarray(run.tracks[run.driver].tau)
        for ax, (group, idx) in zip(axes[1:], groups.items(), strict=True):
            usage = (np.abs(tau[:, idx]) / robot.effort_limit[idx]).max(axis=1)
            ax.plot(t, usage, color=colors[run.driver], label=run.driver)
            ax.set_title(f"{group}: max |τ|/τ_max", fontsize=9)
            ax.set_ylabel("|τ|/τ_max [1]")
            ax.axhline(1.0, color="k", ls="--", lw=0.8)
    axes[0].axhline(0.0, color="k", ls="--", lw=0.8, label="limit")
    axes[0].set_title("smallest joint-limit margin (negative: beyond)", fontsize=9)
    axes[0].set_ylabel("margin [rad]")
    for ax in axes:
        mark_events(ax, marks, end)
        ax.legend(fontsize=7)
        ax.set_xlabel("t [s]")
    return _png(fig)


def solve_times(runs: list[Run]) -> bytes:
    """Per-step solve time of each controller (all runs)."""
    colors, marks, end = _colors(runs), events(runs), horizon(runs)
    fig = _figure(11, 3.0)
    ax = fig.subplots()
    for run in runs:
        for name, track in run.tracks.items():
            ls = "-" if name == run.driver else ":"
            ax.semilogy(
                np.asarray(run.t),
                np.asarray(track.solve_time) * 1e3,
                ls=ls,
                color=colors[name],
                lw=0.8,
                label=f"{name} ({run.driver}'s run)",
            )
    mark_events(ax, marks, end)
    ax.set_ylabel("ms / step")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title("solve time per control step", fontsize=9)
    return _png(fig)


def centroidal(runs: list[Run]) -> bytes:
    """Per run: |L| and the components of the centroidal angular momentum over time, and how
    much of the support the driver's commanded COG acceleration asks for (ZMP and friction
    at nominal load, :func:`compare.centroidal.support_series`; 1 = what the stance gives)."""
    colors, marks, end = _colors(runs), events(runs), horizon(runs)
    fig = _figure(13, 3.2)
    axes = fig.subplots(1, 3)
    for run in runs:
        t = np.asarray(run.t)
        L = angular_momentum(run)
        color = colors[run.driver]
        axes[0].plot(t, np.linalg.norm(L, axis=1), color=color, label=run.driver)
        for axis, style in zip("xyz", AXIS_STYLES, strict=False):
            axes[1].plot(
                t,
                L[:, "xyz".index(axis)],
                color=color,
                ls=style,
                lw=0.9,
                label=f"{run.driver} {axis}",
            )
        usage = support_series(run, run.driver)
        axes[2].plot(t, np.clip(usage[:, 0], 0, 3), color=color, label=f"{run.driver} ZMP")
        axes[2].plot(
            t, np.clip(usage[:, 1], 0, 3), color=color, ls=":", label=f"{run.driver} friction"
        )
    axes[0].set_title("|L|: centroidal angular momentum", fontsize=9)
    axes[1].set_title("L per world axis", fontsize=9)
    for ax in axes[:2]:
        ax.set_ylabel(f"[{MOMENTUM_UNIT}]")
    axes[2].axhline(1.0, color="k", ls="--", lw=0.8, label="what the support gives")
    axes[2].set_title("support asked for by the commanded COG acceleration", fontsize=9)
    axes[2].set_ylabel("usage [1]")
    for ax in axes:
        mark_events(ax, marks, end)
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=6)
    return _png(fig)
