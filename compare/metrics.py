"""Numbers derived from runs: equivalence verdicts per step and per-controller summaries."""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from scenarios.contacts import (
    SurfaceContact,
    centre_of_pressure,
    cop_margin,
    friction_usage,
    torsion_usage,
)

from .harness import ControllerTrack, Run

_AMOUNT = re.compile(r" by [-+0-9.e]+")
LIMIT_TOLERANCE = 1e-3  # rad or rad/s beyond a limit before it counts as a violation

# Task kinds a controller leaves out by design: a stack holding one of them cannot give the
# same command in both (PlaCo has no obstacle or effort counterpart).
NOT_IMPLEMENTED = {"placo": {"effort", "obstacle"}}
# Controllers whose law differs from the strict hierarchy by design: never expected equal.
APPROXIMATE = {"placo": "placo weights the priorities (soft hierarchy, own ‖τ‖² cost)"}


@dataclass
class PairVerdict:
    """Step-by-step comparison of controllers ``a`` and ``b`` on the same states."""

    a: str
    b: str
    expected_equal: np.ndarray  # (T,) bool
    reasons: list[list[str]]  # per step, why not expected equal
    dtau: np.ndarray  # (T,) max |τa − τb| / max(1, |τa|∞)
    dqdd: np.ndarray  # (T,) max |q̈a − q̈b|
    tolerance: float

    @property
    def agree(self) -> np.ndarray:
        return self.expected_equal & (self.dtau <= self.tolerance) & (self.dqdd <= self.tolerance)

    @property
    def disagree(self) -> np.ndarray:
        return self.expected_equal & ~self.agree

    def summary(self) -> dict:
        ee = self.expected_equal
        hist = Counter(r for rs in self.reasons for r in rs)
        return {
            "controllers": [self.a, self.b],
            "steps_compared": len(ee),
            "expected_equal_steps": int(ee.sum()),
            "agree": int(self.agree.sum()),
            "disagree": int(self.disagree.sum()),
            "max_dtau_expected_equal": float(self.dtau[ee].max()) if ee.any() else None,
            "max_dqdd_expected_equal": float(self.dqdd[ee].max()) if ee.any() else None,
            "max_dtau_all": float(self.dtau.max()) if len(ee) else None,
            "tolerance": self.tolerance,
            "reasons": dict(hist.most_common()),
        }


def _reasons(track: ControllerTrack, k: int) -> list[str]:
    out = [f"{name} active ({track.name})" for name in track.active[k]]
    for level in track.levels[k]:
        if level.near_rank_change:
            out.append(f"level {level.priority} near a rank change ({track.name})")
    if track.failure[k]:
        # Without the amounts ("relaxed …:viability_upper by 12.3"): steps that fail the same
        # way count under one reason.
        out.append(f"{track.name} degraded: {_AMOUNT.sub('', track.failure[k])}")
    return out


def pair_verdict(run: Run, a: str, b: str, *, tolerance: float) -> PairVerdict:
    """Compare two controllers evaluated on the same states of ``run``."""
    ta, tb = run.tracks[a], run.tracks[b]
    steps = run.steps
    skipped = [
        f"{name} ({kind}) not implemented by {c}"
        for c in (a, b)
        for name, kind in run.task_kinds.items()
        if kind in NOT_IMPLEMENTED.get(c, ())
    ] + [APPROXIMATE[c] for c in (a, b) if c in APPROXIMATE]
    reasons = [skipped + _reasons(ta, k) + _reasons(tb, k) for k in range(steps)]
    expected = np.array([not r for r in reasons], dtype=bool)
    tau_a, tau_b = np.asarray(ta.tau), np.asarray(tb.tau)
    qdd_a, qdd_b = np.asarray(ta.qdd), np.asarray(tb.qdd)
    if steps == 0:
        empty = np.zeros(0)
        return PairVerdict(a, b, np.zeros(0, bool), [], empty, empty, tolerance)
    scale = np.maximum(1.0, np.abs(tau_a).max(axis=1))
    dtau = np.abs(tau_a - tau_b).max(axis=1) / scale
    dqdd = np.abs(qdd_a - qdd_b).max(axis=1)
    return PairVerdict(a, b, expected, reasons, dtau, dqdd, tolerance)


@dataclass
class ContactSeries:
    """Friction usage, torsion usage (surface contacts) and CoP margin of one contact along
    a run (predicted and measured)."""

    frame: str
    usage_predicted: np.ndarray
    usage_measured: np.ndarray
    cop_margin_predicted: np.ndarray
    cop_margin_measured: np.ndarray
    cop_measured: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    torsion_predicted: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torsion_measured: np.ndarray = field(default_factory=lambda: np.zeros(0))


def contact_series(run: Run, controller: str) -> list[ContactSeries]:
    """Per contact: |f_t|/(μ f_n), the yaw moment's place in its friction range
    (:func:`scenarios.contacts.torsion_usage`) and the CoP margin of the controller's
    predicted wrenches and of MuJoCo's measured ones, along ``run``."""
    declared = [c.bind(run.robot) for c in run.scenario.contacts]
    track = run.tracks[controller]
    out = []
    series: dict[str, dict[str, list[float]]] = {
        c.frame: {"up": [], "um": [], "cp": [], "cm": [], "tp": [], "tm": []} for c in declared
    }
    cops: dict[str, list[np.ndarray]] = {c.frame: [] for c in declared}
    for k in range(run.steps):
        for c in declared:
            R = run.contact_rotation[c.frame][k]
            n = R[:, 2]
            wp = track.wrenches[c.frame][k]
            wm = run.wrench_measured[c.frame][k]
            s = series[c.frame]
            s["up"].append(friction_usage(c, wp, n))
            s["um"].append(friction_usage(c, wm, n))
            if isinstance(c, SurfaceContact):
                s["cp"].append(cop_margin(c, wp, R))
                s["cm"].append(cop_margin(c, wm, R))
                s["tp"].append(torsion_usage(c, wp, R))
                s["tm"].append(torsion_usage(c, wm, R))
                cop = centre_of_pressure(c, wm, R)
                if cop is not None:
                    cops[c.frame].append(cop)
    for frame, s in series.items():
        out.append(
            ContactSeries(
                frame,
                np.array(s["up"]),
                np.array(s["um"]),
                np.array(s["cp"]),
                np.array(s["cm"]),
                np.array(cops[frame]).reshape(-1, 2),
                np.array(s["tp"]),
                np.array(s["tm"]),
            )
        )
    return out


def _finite_max(x: np.ndarray) -> float | None:
    x = np.asarray(x, float)
    if x.size == 0:
        return None
    finite = x[np.isfinite(x)]
    if finite.size < x.size:
        return float("inf")
    return float(finite.max())


def controller_summary(run: Run, controller: str) -> dict:
    """Per-controller numbers along a run it drove (task errors, limits, friction, timing)."""
    robot = run.robot
    track = run.tracks[controller]
    q = np.asarray(run.q)
    v = np.asarray(run.v)
    tau = np.asarray(track.tau)
    tasks = {}
    for name, errors in run.task_error.items():
        e = np.linalg.norm(np.asarray(errors), axis=1)
        e = e[np.isfinite(e)]  # NaN while a phase leaves the task out
        tasks[name] = {
            "rms_error": float(np.sqrt(np.mean(e**2))) if e.size else None,
            "max_error": float(e.max()) if e.size else None,
        }
    if run.steps:
        over_q = np.maximum(q[:, 7:] - robot.q_max, robot.q_min - q[:, 7:])
        over_v = np.abs(v[:, 6:]) - robot.v_max
        usage = np.abs(tau) / robot.effort_limit
    else:
        over_q = over_v = usage = np.zeros((0, robot.n))
    contacts = contact_series(run, controller)
    times = np.asarray(track.solve_time) * 1e6
    return {
        "driver": run.driver,
        "steps": run.steps,
        "end": run.end,
        "fall_time": run.end_time if run.end == "fell" else None,
        "end_message": run.end_message,
        "tasks": tasks,
        "max_friction_usage_predicted": _finite_max(
            np.concatenate([c.usage_predicted for c in contacts]) if contacts else np.zeros(0)
        ),
        "max_friction_usage_measured": _finite_max(
            np.concatenate([c.usage_measured for c in contacts]) if contacts else np.zeros(0)
        ),
        "max_torsion_usage_predicted": _finite_max(
            np.concatenate([c.torsion_predicted for c in contacts]) if contacts else np.zeros(0)
        ),
        "max_torsion_usage_measured": _finite_max(
            np.concatenate([c.torsion_measured for c in contacts]) if contacts else np.zeros(0)
        ),
        "max_torque_usage": float(usage.max()) if usage.size else None,
        "joint_limit_violations": {
            "count": int((over_q > LIMIT_TOLERANCE).any(axis=1).sum()),
            "max": float(max(0.0, over_q.max())) if over_q.size else 0.0,
        },
        "velocity_limit_violations": {
            "count": int((over_v > LIMIT_TOLERANCE).any(axis=1).sum()),
            "max": float(max(0.0, over_v.max())) if over_v.size else 0.0,
        },
        "solve_time_us": {
            "median": float(np.median(times)) if times.size else None,
            "p90": float(np.percentile(times, 90)) if times.size else None,
            "max": float(times.max()) if times.size else None,
        },
    }
