"""Numbers derived from runs: equivalence verdicts per step and per-controller summaries."""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from scenarios.command import LevelStatus, row_family
from scenarios.contacts import (
    SurfaceContact,
    centre_of_pressure,
    cop_margin,
    friction_usage,
    torsion_usage,
)
from scenarios.scenario import Scenario

from .centroidal import momentum_summary, support_summary
from .controllers import REGISTRY, base_name, parse_controller
from .harness import ControllerTrack, Run

_AMOUNT = re.compile(r" by [-+0-9.e]+")
LIMIT_TOLERANCE = 1e-3  # rad or rad/s beyond a limit before it counts as a violation
# A contact is loaded when its normal force exceeds this fraction of the robot's weight
# (G1: 3.3 N); friction and torsion usage are ratios to the normal force, undefined (NaN)
# on unloaded steps, and summarized over loaded steps only.
LOADED_FRACTION = 0.01
GRAVITY = 9.81
# Units of the task coordinates (and errors) by kind; a pose is [m; rad].
TASK_UNITS = {
    "com": "m",
    "position": "m",
    "orientation": "rad",
    "pose": "m, rad",
    "gaze": "rad",
    "posture": "rad",
    "angular_momentum": "kg·m²/s",
}

# Task kinds a controller leaves out by design: a stack holding one of them cannot give the
# same command in both (PlaCo has no obstacle or effort counterpart).
NOT_IMPLEMENTED = {"placo": {"effort", "obstacle"}}
# Controllers whose law differs from the strict hierarchy by design: never expected equal.
APPROXIMATE = {"placo": "placo weights the priorities (soft hierarchy, own ‖τ‖² cost)"}


@dataclass
class PairVerdict:
    """Step-by-step comparison of controllers ``a`` and ``b`` on the same states.
    ``binding``: the steps where an inequality binds in either one (an active QP row, an
    active constraint task of the analytic law)."""

    a: str
    b: str
    expected_equal: np.ndarray  # (T,) bool
    reasons: list[list[str]]  # per step, why not expected equal
    dtau: np.ndarray  # (T,) max |τa − τb| / max(1, |τa|∞)
    dqdd: np.ndarray  # (T,) max |q̈a − q̈b|
    tolerance: float
    binding: np.ndarray  # (T,) bool

    @property
    def within(self) -> np.ndarray:
        """Per step, expected equal or not: Δτ and Δq̈ within the tolerance."""
        return (self.dtau <= self.tolerance) & (self.dqdd <= self.tolerance)

    @property
    def agree(self) -> np.ndarray:
        """Per step: expected equal and within the tolerance."""
        return self.expected_equal & self.within

    @property
    def disagree(self) -> np.ndarray:
        """Per step: expected equal but beyond the tolerance."""
        return self.expected_equal & ~self.agree

    def summary(self) -> dict:
        """The pair's entry of ``summary.json`` (``pairs``; docs/outputs.md)."""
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


def same_problem(scenario: Scenario, a: str, b: str) -> bool:
    """Whether controllers ``a`` and ``b`` pose the same problem and differ at most in their
    QP backend (``hqp`` and ``hqp:quadprog``; ``hqp:strict:daqp`` and ``hqp:strict:osqp``):
    the same controller, in the same hierarchy (a spec naming none runs the scenario's)."""
    sa, sb = parse_controller(a), parse_controller(b)
    if sa.base != sb.base or not REGISTRY[sa.base].takes_solver:
        return False
    return (sa.hierarchy or scenario.hierarchy) == (sb.hierarchy or scenario.hierarchy)


def _reasons(track: ControllerTrack, k: int, *, same: bool = False) -> list[str]:
    """Why ``track``'s step ``k`` is not expected to match the other controller's. With
    ``same`` (:func:`same_problem`), active rows and blocked levels are no reason: both solve
    the same lexicographic problem, whose optimum is unique where the hierarchy is
    well-posed (Escande et al. 2014), so only a level near a rank change or a degraded step
    is."""
    out = [] if same else [f"{name} active ({track.name})" for name in track.active[k]]
    for level in track.levels[k]:
        if level.near_rank_change:
            out.append(f"level {level.priority} near a rank change ({track.name})")
        if same or not level.blocked:
            continue
        if level.status is LevelStatus.RELAXED:  # the robust hierarchy gave it way (hqp)
            out.append(f"level {level.priority} blocked and relaxed ({track.name})")
        else:  # the strict hierarchy left it a residual
            out.append(f"level {level.priority} blocked ({track.name})")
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
        if kind in NOT_IMPLEMENTED.get(base_name(c), ())
    ] + [APPROXIMATE[base_name(c)] for c in (a, b) if base_name(c) in APPROXIMATE]
    same = same_problem(run.scenario, a, b)
    reasons = [
        skipped + _reasons(ta, k, same=same) + _reasons(tb, k, same=same) for k in range(steps)
    ]
    expected = np.array([not r for r in reasons], dtype=bool)
    tau_a, tau_b = np.asarray(ta.tau), np.asarray(tb.tau)
    qdd_a, qdd_b = np.asarray(ta.qdd), np.asarray(tb.qdd)
    if steps == 0:
        empty = np.zeros(0)
        return PairVerdict(a, b, np.zeros(0, bool), [], empty, empty, tolerance, np.zeros(0, bool))
    scale = np.maximum(1.0, np.abs(tau_a).max(axis=1))
    dtau = np.abs(tau_a - tau_b).max(axis=1) / scale
    dqdd = np.abs(qdd_a - qdd_b).max(axis=1)
    binding = np.array([bool(ta.active[k] or tb.active[k]) for k in range(steps)], dtype=bool)
    return PairVerdict(a, b, expected, reasons, dtau, dqdd, tolerance, binding)


@dataclass
class ContactSeries:
    """Friction usage, torsion usage (surface contacts) and CoP margin of one contact along
    a run (predicted and measured). Usage is NaN on steps where the wrench does not load the
    contact (normal force at most :func:`loaded_force`)."""

    frame: str
    usage_predicted: np.ndarray
    usage_measured: np.ndarray
    cop_margin_predicted: np.ndarray
    cop_margin_measured: np.ndarray
    cop_measured: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    torsion_predicted: np.ndarray = field(default_factory=lambda: np.zeros(0))
    torsion_measured: np.ndarray = field(default_factory=lambda: np.zeros(0))


def loaded_force(run: Run) -> float:
    """The normal force (N) above which a contact counts as loaded: ``LOADED_FRACTION`` of
    the robot's weight."""
    return LOADED_FRACTION * run.robot.mass * GRAVITY


def _if_loaded(value: float, wrench: np.ndarray, normal: np.ndarray, threshold: float) -> float:
    return value if float(normal @ wrench[:3]) > threshold else float("nan")


def contact_series(run: Run, controller: str) -> list[ContactSeries]:
    """Per contact: |f_t|/(μ f_n), the yaw moment's place in its friction range
    (:func:`scenarios.contacts.torsion_usage`) — both on loaded steps only — and the CoP
    margin of the controller's predicted wrenches and of MuJoCo's measured ones, along
    ``run``."""
    declared = [c.bind(run.robot) for c in run.scenario.contacts]
    track = run.tracks[controller]
    fmin = loaded_force(run)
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
            s["up"].append(_if_loaded(friction_usage(c, wp, n), wp, n, fmin))
            s["um"].append(_if_loaded(friction_usage(c, wm, n), wm, n, fmin))
            if isinstance(c, SurfaceContact):
                s["cp"].append(cop_margin(c, wp, R))
                s["cm"].append(cop_margin(c, wm, R))
                s["tp"].append(_if_loaded(torsion_usage(c, wp, R), wp, n, fmin))
                s["tm"].append(_if_loaded(torsion_usage(c, wm, R), wm, n, fmin))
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


def contact_forces(run: Run, controller: str) -> dict[str, dict]:
    """Per declared contact (hands included), MuJoCo's measured force against the one
    ``controller`` commanded, over the steps the contact is in force: the means of the normal
    force ``n·f`` (N, along the contact's normal) of each and their share of the weight
    ``M g``, and the RMS and largest norm of the force difference ``f_measured −
    f_commanded`` (N, world frame). None where the contact is never in force."""
    track = run.tracks[controller]
    weight = run.robot.mass * GRAVITY
    out: dict[str, dict] = {}
    for contact in run.scenario.contacts:
        frame = contact.frame
        steps = [k for k in range(run.steps) if frame in run.in_contact[k]]
        if not steps:
            out[frame] = None  # type: ignore[assignment]
            continue
        n = np.array([run.contact_rotation[frame][k][:, 2] for k in steps])
        fm = np.array([run.wrench_measured[frame][k][:3] for k in steps])
        fc = np.array([track.wrenches[frame][k][:3] for k in steps])
        measured, commanded = np.einsum("ij,ij->i", n, fm), np.einsum("ij,ij->i", n, fc)
        gap = np.linalg.norm(fm - fc, axis=1)
        out[frame] = {
            "kind": contact.kind,
            "steps": len(steps),
            "normal_measured_mean": float(measured.mean()),
            "normal_commanded_mean": float(commanded.mean()),
            "share_measured_mean": float(measured.mean() / weight),
            "share_commanded_mean": float(commanded.mean() / weight),
            "difference_rms": float(np.sqrt(np.mean(gap**2))),
            "difference_max": float(gap.max()),
        }
    return out


def internal_forces(run: Run, controller: str) -> list[dict]:
    """Per pair of declared contacts ``(a, b)`` (declaration order), over the steps both are
    in force: the squeeze ``½ eᵀ(f_a − f_b)`` between them (N; ``e`` the unit vector from
    ``b``'s frame origin to ``a``'s; positive when the robot presses them toward each other,
    :class:`scenarios.InternalForceTask`), MuJoCo's against the one ``controller``
    commanded: their means and the RMS and largest absolute difference. A pair never in
    force together is left out."""
    track = run.tracks[controller]
    frames = [c.frame for c in run.scenario.contacts]
    in_force = [{c.frame for c in run.scenario.contacts_at(t)} for t in run.t]
    out = []
    for i, a in enumerate(frames):
        for b in frames[i + 1 :]:
            steps = [k for k, now in enumerate(in_force) if a in now and b in now]
            if not steps:
                continue
            d = np.array([run.contact_origin[a][k] - run.contact_origin[b][k] for k in steps])
            e = d / np.linalg.norm(d, axis=1, keepdims=True)

            def squeeze(wrenches: dict[str, list[np.ndarray]], a=a, b=b, e=e, steps=steps):
                diff = np.array([wrenches[a][k][:3] - wrenches[b][k][:3] for k in steps])
                return 0.5 * np.einsum("ij,ij->i", e, diff)

            measured, commanded = squeeze(run.wrench_measured), squeeze(track.wrenches)
            gap = np.abs(measured - commanded)
            out.append(
                {
                    "contacts": [a, b],
                    "steps": len(steps),
                    "squeeze_measured_mean": float(measured.mean()),
                    "squeeze_commanded_mean": float(commanded.mean()),
                    "difference_rms": float(np.sqrt(np.mean(gap**2))),
                    "difference_max": float(gap.max()),
                }
            )
    return out


def _finite_max(x: np.ndarray) -> float | None:
    """The largest finite value (None when there is none: no loaded step)."""
    x = np.asarray(x, float)
    finite = x[np.isfinite(x)]
    return float(finite.max()) if finite.size else None


def _beyond(x: np.ndarray) -> int:
    """(contact, step) pairs, loaded, beyond the bound (usage > 1; inf: no admissible range)."""
    x = np.asarray(x, float)
    return int(np.sum(~np.isnan(x) & (x > 1.0)))


def _task_errors(kind: str, errors: list[np.ndarray]) -> dict:
    """RMS and max of a task's error norm over the steps where it is active, in the task's
    unit (a pose: position part in m, orientation part in rad)."""
    e = np.asarray(errors, float)
    parts = {"": e} if kind != "pose" else {"": e[:, :3], "_angular": e[:, 3:]}
    out: dict = {"unit": "m" if kind == "pose" else TASK_UNITS.get(kind, "")}
    for suffix, part in parts.items():
        norm = np.linalg.norm(part, axis=1) if part.size else np.zeros(0)
        norm = norm[np.isfinite(norm)]  # NaN while a phase leaves the task out
        out[f"rms_error{suffix}"] = float(np.sqrt(np.mean(norm**2))) if norm.size else None
        out[f"max_error{suffix}"] = float(norm.max()) if norm.size else None
    if kind == "pose":
        out["unit_angular"] = "rad"
    return out


def blocked_levels(track: ControllerTrack) -> dict[str, dict]:
    """Per priority (as a string key), over the steps where that level was kept from its
    unconstrained optimum (:attr:`LevelRow.blocked`): ``tasks``, ``steps``, ``max_residual``
    and ``families`` — how many of those steps each row family (:func:`row_family`) blocked.
    Levels never blocked are left out."""
    out: dict[str, dict] = {}
    for step in track.levels:
        for level in step:
            if not level.blocked:
                continue
            entry = out.setdefault(
                str(level.priority),
                {"tasks": list(level.tasks), "steps": 0, "max_residual": 0.0, "families": {}},
            )
            entry["steps"] += 1
            if np.isfinite(level.residual):
                entry["max_residual"] = max(entry["max_residual"], level.residual)
            for family in sorted({row_family(r) for r in level.blocked_by}):
                entry["families"][family] = entry["families"].get(family, 0) + 1
    for entry in out.values():
        entry["families"] = dict(sorted(entry["families"].items(), key=lambda kv: -kv[1]))
    return dict(sorted(out.items(), key=lambda kv: int(kv[0])))


def level_summary(track: ControllerTrack) -> dict[str, dict]:
    """Per priority (as a string key), over the steps the level was reported: ``tasks`` (every
    task it held, whatever the phase),
    ``regularization`` (hqp's Gauss and torque levels), ``steps``, ``status`` (how many
    steps in each :class:`~scenarios.command.LevelStatus`), ``infeasible_steps`` (flagged
    ``feasible = False``), ``solvers`` (steps per solver) and the largest finite
    ``max_cond_Lambda_inv`` and ``max_cond_J`` (None when never finite)."""
    out: dict[str, dict] = {}
    for step in track.levels:
        for level in step:
            entry = out.setdefault(
                str(level.priority),
                {
                    "tasks": list(level.tasks),
                    "regularization": level.regularization,
                    "steps": 0,
                    "status": {},
                    "infeasible_steps": 0,
                    "solvers": {},
                    "max_cond_Lambda_inv": None,
                    "max_cond_J": None,
                },
            )
            entry["tasks"] += [t for t in level.tasks if t not in entry["tasks"]]  # phases
            entry["steps"] += 1
            entry["status"][str(level.status)] = entry["status"].get(str(level.status), 0) + 1
            entry["infeasible_steps"] += not level.feasible
            solver = level.solver or "none"
            entry["solvers"][solver] = entry["solvers"].get(solver, 0) + 1
            for key, value in (
                ("max_cond_Lambda_inv", level.cond_Lambda_inv),
                ("max_cond_J", level.cond_J),
            ):
                if np.isfinite(value) and (entry[key] is None or value > entry[key]):
                    entry[key] = float(value)
    return dict(sorted(out.items(), key=lambda kv: int(kv[0])))


def controller_summary(run: Run, controller: str) -> dict:
    """Per-controller numbers along a run it drove (task errors, limits, friction, timing)."""
    robot = run.robot
    track = run.tracks[controller]
    q = np.asarray(run.q)
    v = np.asarray(run.v)
    tau = np.asarray(track.tau)
    tasks = {
        name: _task_errors(run.task_kinds.get(name, ""), errors)
        for name, errors in run.task_error.items()
    }
    if run.steps:
        over_q = np.maximum(q[:, 7:] - robot.q_max, robot.q_min - q[:, 7:])
        over_v = np.abs(v[:, 6:]) - robot.v_max
        torque_usage = np.abs(tau) / robot.effort_limit
    else:
        over_q = over_v = torque_usage = np.zeros((0, robot.n))
    contacts = contact_series(run, controller)
    usage = {
        "friction_predicted": [c.usage_predicted for c in contacts],
        "friction_measured": [c.usage_measured for c in contacts],
        "torsion_predicted": [c.torsion_predicted for c in contacts],
        "torsion_measured": [c.torsion_measured for c in contacts],
    }
    usage = {k: np.concatenate(v) if v else np.zeros(0) for k, v in usage.items()}
    times = np.asarray(track.solve_time) * 1e6
    return {
        "driver": run.driver,
        "steps": run.steps,
        "end": run.end,
        "fall_time": run.end_time if run.end == "fell" else None,
        "end_message": run.end_message,
        "tasks": tasks,
        "max_friction_usage_predicted": _finite_max(usage["friction_predicted"]),
        "max_friction_usage_measured": _finite_max(usage["friction_measured"]),
        "max_torsion_usage_predicted": _finite_max(usage["torsion_predicted"]),
        "max_torsion_usage_measured": _finite_max(usage["torsion_measured"]),
        "loaded_force": loaded_force(run),
        "contact_forces": contact_forces(run, controller),
        "internal_forces": internal_forces(run, controller),
        "beyond_bound": {k: _beyond(v) for k, v in usage.items()},
        "max_torque_usage": float(torque_usage.max()) if torque_usage.size else None,
        "limit_tolerance": LIMIT_TOLERANCE,
        "joint_limit_violations": {
            "count": int((over_q > LIMIT_TOLERANCE).any(axis=1).sum()),
            "max": float(max(0.0, over_q.max())) if over_q.size else 0.0,
        },
        "velocity_limit_violations": {
            "count": int((over_v > LIMIT_TOLERANCE).any(axis=1).sum()),
            "max": float(max(0.0, over_v.max())) if over_v.size else 0.0,
        },
        "blocked_levels": blocked_levels(track),
        "levels": level_summary(track),
        "infeasible_steps": sum(any(not lv.feasible for lv in step) for step in track.levels),
        "angular_momentum": momentum_summary(run),
        "support_usage": support_summary(run, controller),
        "solve_time_us": {
            "median": float(np.median(times)) if times.size else None,
            "p90": float(np.percentile(times, 90)) if times.size else None,
            "max": float(times.max()) if times.size else None,
        },
    }


def contact_switches(run: Run) -> list[dict]:
    """The steps of ``run`` where its contacts in force changed: ``t`` (s), the frames
    ``lift`` (removed) and ``land`` (added), and per evaluated controller ``dtau``, the
    largest ``|τ_k − τ_{k−1}|`` (N·m) over the joints at that step; ``dtau_typical`` is that
    controller's median of it over the run's steps (the scale a switch's jump compares with)."""
    out = []
    typical = {}
    for name, track in run.tracks.items():
        if len(track.tau) < 2:  # a run that failed at its first steps has no jump
            typical[name] = (np.zeros(0), None)
            continue
        tau = np.asarray(track.tau, float).reshape(len(track.tau), -1)
        jumps = np.abs(np.diff(tau, axis=0)).max(axis=1)
        typical[name] = (jumps, float(np.median(jumps)) if jumps.size else None)
    for k in range(1, run.steps):
        before, after = run.in_contact[k - 1], run.in_contact[k]
        if before == after:
            continue
        out.append(
            {
                "t": run.t[k],
                "lift": [f for f in before if f not in after],
                "land": [f for f in after if f not in before],
                "dtau": {
                    n: float(jumps[k - 1]) if k - 1 < jumps.size else None
                    for n, (jumps, _) in typical.items()
                },
                "dtau_typical": {n: median for n, (_, median) in typical.items()},
            }
        )
    return out
