"""Figures of a comparison report (matplotlib, Agg), returned as PNG bytes."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from .centroidal import UNIT as MOMENTUM_UNIT
from .centroidal import angular_momentum, support_series
from .harness import Run
from .metrics import TASK_UNITS, PairVerdict, contact_series

COLORS = {"analytic": "tab:blue", "hqp": "tab:orange", "placo": "tab:green"}
OTHER_COLORS = ("tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
AXIS_STYLES = ("-", "--", ":", "-.")
KAPPA_MAX = 1e8  # κ plotted up to this value
SHOWN_JOINTS = 4  # posture panels: the joints with the largest RMS error


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def _color(name: str) -> str:
    """One colour per controller name; variants (``hqp:strict``) get their own."""
    if name in COLORS:
        return COLORS[name]
    return OTHER_COLORS[sum(map(ord, name)) % len(OTHER_COLORS)]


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


def task_tracking(runs: list[Run]) -> bytes | None:
    """Per task: the goal (dashed, black) and the achieved value per axis, with units, and
    the error norm per driver. Orientation and gaze tasks show their error per axis against
    the goal 0 (rotation vectors, rad); postures the joints with the largest RMS error."""
    names = list(runs[0].task_error)
    if not names:
        return None
    fig, axes = plt.subplots(len(names), 2, figsize=(11, 2.8 * len(names)), squeeze=False)
    for row, name in enumerate(names):
        ax_x, ax_e = axes[row]
        kind = runs[0].task_kinds.get(name, "")
        unit = TASK_UNITS.get(kind, "")
        shown, labels = _shown_axes(runs[0], name)
        by_error = kind in ("orientation", "gaze")
        for run in runs:
            t = np.asarray(run.t)
            color = _color(run.driver)
            e = np.asarray(run.task_error[name], float)
            if kind == "pose":
                ax_e.semilogy(
                    t,
                    np.maximum(np.linalg.norm(e[:, :3], axis=1), 1e-12),
                    color=color,
                    label=f"{run.driver} position [m]",
                )
                ax_e.semilogy(
                    t,
                    np.maximum(np.linalg.norm(e[:, 3:], axis=1), 1e-12),
                    color=color,
                    ls="--",
                    label=f"{run.driver} orientation [rad]",
                )
            else:
                ax_e.semilogy(
                    t, np.maximum(np.linalg.norm(e, axis=1), 1e-12), color=color, label=run.driver
                )
            x = np.asarray(run.task_x[name], float)
            xd = np.asarray(run.task_x_des[name], float)
            for j, (axis, label) in enumerate(zip(shown, labels, strict=True)):
                style = AXIS_STYLES[j % len(AXIS_STYLES)]
                if by_error:
                    ax_x.plot(
                        t,
                        e[:, axis],
                        color=color,
                        ls=style,
                        lw=1.2,
                        label=f"{label} ({run.driver})",
                    )
                    continue
                ax_x.plot(
                    t, x[:, axis], color=color, ls=style, lw=1.2, label=f"{label} ({run.driver})"
                )
                if run is runs[0]:
                    ax_x.plot(
                        t,
                        xd[:, axis],
                        color="k",
                        ls=style,
                        lw=0.7,
                        alpha=0.8,
                        label=f"{label} goal",
                    )
            if by_error and run is runs[0]:
                ax_x.axhline(0.0, color="k", lw=0.7, label="goal (0)")
        if by_error:
            ax_x.set_title(f"{name} ({kind}): error per axis vs goal 0", fontsize=9)
            ax_x.set_ylabel("error [rad]")
        else:
            what = (
                f"{len(shown)} joints with the largest RMS error"
                if kind == "posture"
                else "per axis"
            )
            ax_x.set_title(f"{name} ({kind}): goal (black) and achieved, {what}", fontsize=9)
            quantity = {"angular_momentum": "momentum", "posture": "angle"}.get(kind, "position")
            ax_x.set_ylabel(f"{quantity} [{unit.split(',')[0]}]")
        ax_e.set_title(f"{name}: error norm", fontsize=9)
        ax_e.set_ylabel("|error|" + ("" if kind == "pose" else f" [{unit}]"))
        ax_x.legend(fontsize=6, ncol=2)
        ax_e.legend(fontsize=6)
        for ax in (ax_x, ax_e):
            ax.set_xlabel("t [s]")
    return _png(fig)


def differences(verdicts: list[tuple[str, PairVerdict]], runs: list[Run]) -> bytes:
    """Δτ and Δq̈ on a log scale, expected-equal steps shaded, tolerance line."""
    fig, axes = plt.subplots(len(verdicts), 1, figsize=(11, 3.0 * len(verdicts)), squeeze=False)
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
        ax.set_title(f"{v.a} vs {v.b} on {label}'s states", fontsize=9)
        ax.set_ylabel("Δτ rel. [1], Δq̈ [rad/s², m/s²]")
        ax.legend(fontsize=7, loc="upper right")
        ax.set_xlabel("t [s]")
    return _png(fig)


def _levels_by_priority(track, skip: tuple[int, ...] = ()) -> dict[int, list]:
    """``{priority: [the level's row at each step, or None where it has none]}``."""
    priorities = sorted({lv.priority for step in track.levels for lv in step} - set(skip))
    return {
        p: [next((lv for lv in step if lv.priority == p), None) for step in track.levels]
        for p in priorities
    }


def conditioning(runs: list[Run], cutoff: float) -> bytes:
    """κ(J*) per level and controller (eq. 3.41), with the feasibility cutoff; steps a
    controller reports infeasible are marked ×. A level with rank 0 at a step (every
    direction already fixed by the levels above, e.g. hqp's Gauss-energy regularization
    below a full posture) has no κ there: it is left out, and named in the legend."""
    names = list(runs[0].tracks)
    fig, axes = plt.subplots(1, len(names), figsize=(5.5 * len(names), 3.4), squeeze=False)
    run = runs[0]
    t = np.asarray(run.t)
    for ax, name in zip(axes[0], names, strict=True):
        track = run.tracks[name]
        for p, rows in _levels_by_priority(track).items():
            kappa = np.array([np.nan if lv is None or lv.rank == 0 else lv.cond_J for lv in rows])
            tasks = next(lv.tasks for lv in rows if lv is not None)
            label = f"p{p}: {','.join(tasks)}"[:40]
            if not np.isfinite(kappa).any():
                ax.plot([], [], " ", label=f"{label} (rank 0 or no κ: not plotted)"[:60])
                continue
            (line,) = ax.semilogy(t, np.clip(kappa, 1, KAPPA_MAX), label=label)
            bad = np.array([lv is not None and not lv.feasible for lv in rows])
            if bad.any():
                ax.semilogy(
                    t[bad], np.clip(kappa[bad], 1, KAPPA_MAX), "x", ms=3, color=line.get_color()
                )
        ax.axhline(cutoff, color="k", ls="--", lw=0.8, label=f"cutoff {cutoff:g}")
        ax.plot([], [], "kx", ms=3, label="step reported infeasible")
        ax.set_title(f"κ(J*) per level — {name} (on {run.driver}'s states)", fontsize=9)
        ax.set_ylabel("κ(J*) [1]")
        ax.legend(fontsize=6)
        ax.set_xlabel("t [s]")
    return _png(fig)


RESIDUAL_FLOOR = 1e-12  # a met level's residual is drawn here (log scale)


def level_residuals(runs: list[Run]) -> bytes:
    """‖J q̈ + J̇ v − a_ref‖ per task level and controller over the run it drove (the first
    run when it drove none); steps where the inequalities blocked the level are marked ×."""
    names = list(runs[0].tracks)
    fig, axes = plt.subplots(1, len(names), figsize=(5.5 * len(names), 3.4), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        run = next((r for r in runs if r.driver == name), runs[0])
        track = run.tracks[name]
        t = np.asarray(run.t)
        for p, rows in _levels_by_priority(track, skip=(0,)).items():
            r = np.array([np.nan if lv is None else lv.residual for lv in rows])
            tasks = next(lv.tasks for lv in rows if lv is not None)
            (line,) = ax.semilogy(
                t, np.maximum(r, RESIDUAL_FLOOR), lw=0.8, label=f"p{p}: {','.join(tasks)}"[:40]
            )
            bad = np.array([lv is not None and lv.blocked for lv in rows])
            if bad.any():
                ax.semilogy(
                    t[bad], np.maximum(r[bad], RESIDUAL_FLOOR), "x", ms=3, color=line.get_color()
                )
        ax.plot([], [], "kx", ms=3, label="blocked by inequalities")
        ax.set_title(f"level residual — {name} ({run.driver}'s run)", fontsize=9)
        ax.set_ylabel("‖J q̈ + J̇ v − a_ref‖ [m/s², rad/s²]")
        ax.legend(fontsize=6)
        ax.set_xlabel("t [s]")
    return _png(fig)


def contacts(runs: list[Run]) -> bytes | None:
    """Friction usage |f_t|/(μ f_n) and torsion usage over time, and the measured CoP inside
    each sole."""
    run = runs[0]
    series = {r.driver: contact_series(r, r.driver) for r in runs}
    frames = [c.frame for c in run.scenario.contacts]
    if not frames:
        return None
    fig, axes = plt.subplots(len(frames), 2, figsize=(11, 2.8 * len(frames)), squeeze=False)
    for row, frame in enumerate(frames):
        ax_u, ax_c = axes[row]
        for r in runs:
            cs = next(c for c in series[r.driver] if c.frame == frame)
            t = np.asarray(r.t)
            ax_u.plot(
                t,
                np.clip(cs.usage_predicted, 0, 3),
                color=_color(r.driver),
                label=f"{r.driver} predicted",
            )
            ax_u.plot(
                t,
                np.clip(cs.usage_measured, 0, 3),
                color=_color(r.driver),
                ls=":",
                label=f"{r.driver} MuJoCo",
            )
            if cs.torsion_predicted.size:
                ax_u.plot(
                    t,
                    np.clip(cs.torsion_predicted, 0, 3),
                    color=_color(r.driver),
                    ls="--",
                    lw=0.8,
                    label=f"{r.driver} torsion predicted",
                )
            if cs.cop_measured.size:
                ax_c.plot(
                    cs.cop_measured[:, 0],
                    cs.cop_measured[:, 1],
                    ".",
                    ms=2,
                    color=_color(r.driver),
                    label=r.driver,
                )
        ax_u.axhline(1.0, color="k", ls="--", lw=0.8, label="cone surface")
        ax_u.set_title(
            f"{frame}: friction and torsion usage (loaded steps; 1 = cone surface)", fontsize=9
        )
        ax_u.set_ylabel("usage [1]")
        ax_u.set_xlabel("t [s]")
        ax_u.legend(fontsize=6)
        sole = run.robot.soles.get(frame)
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
    fig, axes = plt.subplots(1, 1 + len(groups), figsize=(4.2 * (1 + len(groups)), 3.2))
    for run in runs:
        t = np.asarray(run.t)
        q = np.asarray(run.q)[:, 7:]
        margin = np.minimum(q - robot.q_min, robot.q_max - q).min(axis=1)
        axes[0].plot(t, margin, color=_color(run.driver), label=run.driver)
        tau = np.asarray(run.tracks[run.driver].tau)
        for ax, (group, idx) in zip(axes[1:], groups.items(), strict=True):
            usage = (np.abs(tau[:, idx]) / robot.effort_limit[idx]).max(axis=1)
            ax.plot(t, usage, color=_color(run.driver), label=run.driver)
            ax.set_title(f"{group}: max |τ|/τ_max", fontsize=9)
            ax.set_ylabel("|τ|/τ_max [1]")
            ax.axhline(1.0, color="k", ls="--", lw=0.8)
    axes[0].axhline(0.0, color="k", ls="--", lw=0.8, label="limit")
    axes[0].set_title("smallest joint-limit margin (negative: beyond)", fontsize=9)
    axes[0].set_ylabel("margin [rad]")
    for ax in axes:
        ax.legend(fontsize=7)
        ax.set_xlabel("t [s]")
    return _png(fig)


def solve_times(runs: list[Run]) -> bytes:
    """Per-step solve time of each controller (all runs)."""
    fig, ax = plt.subplots(figsize=(11, 3.0))
    for run in runs:
        for name, track in run.tracks.items():
            ls = "-" if name == run.driver else ":"
            ax.semilogy(
                np.asarray(run.t),
                np.asarray(track.solve_time) * 1e3,
                ls=ls,
                color=_color(name),
                lw=0.8,
                label=f"{name} ({run.driver}'s run)",
            )
    ax.set_ylabel("ms / step")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=7)
    ax.set_title("solve time per control step", fontsize=9)
    return _png(fig)


def centroidal(runs: list[Run]) -> bytes:
    """Per run: |L| and the components of the centroidal angular momentum over time, and how
    much of the support the driver's commanded COG acceleration asks for (ZMP and friction
    at nominal load, :func:`compare.centroidal.support_series`; 1 = what the stance gives)."""
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.2))
    for run in runs:
        t = np.asarray(run.t)
        L = angular_momentum(run)
        color = _color(run.driver)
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
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=6)
    return _png(fig)
