"""A scenario's claims (:mod:`scenarios.claims`) measured on the runs of a comparison.

Each claim kind has one measurement here, registered with :func:`measures`: it reads the
run a controller drove (or, for pair claims, every run of the comparison) over the claim's
window and returns the measured value. :func:`evaluate_claims` adds the claims every
scenario makes without saying so (:func:`implicit_claims`), decides which claims apply to a
run (:func:`window_steps`) and compares.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from scenarios import claims as spec
from scenarios.contacts import SurfaceContact, centre_of_pressure
from scenarios.feasibility import condition, unit_scaling
from scenarios.kinematics import Kinematics
from scenarios.scenario import Scenario
from scenarios.stack import Stack

from .centroidal import angular_momentum
from .harness import Run
from .metrics import GRAVITY, contact_series, pair_verdict

_EPS = 1e-9  # s, when comparing step times with window ends


@dataclass(frozen=True)
class Measurement:
    """A measured value (number, bool, tuple of names; None: nothing to measure) and a few
    words on where it comes from (the joint, the contact, the time)."""

    value: Any
    detail: str = ""


@dataclass(frozen=True)
class ClaimResult:
    """One claim for one controller (or pair): what it expects, what was measured, whether it
    holds. ``holds`` is None when the claim does not apply to these runs (``detail`` says
    why: a window the run did not cover, no run driven by the controller)."""

    claim: spec.Claim
    controller: str
    measured: Any
    holds: bool | None
    detail: str = ""
    implicit: bool = False

    def as_dict(self) -> dict:
        """The ``summary.json`` entry; non-finite numbers are ``None`` (JSON null)."""
        return {
            "claim": self.claim.describe(),
            "kind": self.claim.kind,
            "controller": self.controller,
            "expected": self.claim.expected(),
            "measured": _jsonable(self.measured),
            "holds": self.holds,
            "detail": self.detail,
            "implicit": self.implicit,
        }


def _jsonable(x: Any) -> Any:
    if isinstance(x, bool) or x is None:
        return x
    if isinstance(x, tuple | list):
        return [_jsonable(v) for v in x]
    if isinstance(x, int | float | np.integer | np.floating):
        return float(x) if math.isfinite(x) else None
    return x


class Evidence:
    """What a measurement reads: the run, the controller, the window's step indices, every
    run of the comparison (pair claims), and derived series computed once per run."""

    def __init__(
        self, run: Run, controller: str, steps: np.ndarray, runs: Sequence[Run], cache: dict
    ) -> None:
        self.run, self.controller, self.steps, self.runs = run, controller, steps, runs
        self._cache = cache  # shared by the claims of one evaluation: {(id(run), what): ...}

    @property
    def scenario(self) -> Scenario:
        """The run's scenario."""
        return self.run.scenario

    @property
    def times(self) -> np.ndarray:
        """Scenario times (s) of the window's steps."""
        return np.asarray(self.run.t)[self.steps]

    def at(self, i: int) -> str:
        """The words "at t s" for the i-th step of the window."""
        return f"at {self.times[i]:.3f} s"

    def _cached(self, what: str, make: Callable[[], Any]) -> Any:
        key = (id(self.run), what)
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    @property
    def stack(self) -> Stack:
        """A fresh stack of the scenario (bound tasks: potentials, joints, proximities)."""
        return self._cached("stack", lambda: self.scenario.build_stack(self.run.robot))

    @property
    def contacts(self) -> list:
        """:func:`compare.metrics.contact_series` of the controller along the run."""
        return self._cached(
            f"contacts:{self.controller}", lambda: contact_series(self.run, self.controller)
        )

    def kinematics(self, k: int) -> Kinematics:
        """Kinematics at step ``k`` of the run (one object per run, updated in place)."""
        kin = self._cached("kinematics", lambda: Kinematics(self.run.robot))
        kin.update(self.run.q[k], self.run.v[k])
        return kin


Measure = Callable[[Any, Evidence], Measurement]
MEASURES: dict[str, Measure] = {}


def measures(kind: type[spec.Claim]) -> Callable[[Measure], Measure]:
    """Register the measurement of a claim kind."""

    def add(fn: Measure) -> Measure:
        MEASURES[kind.kind] = fn
        return fn

    return add


def _stat(values: np.ndarray, stat: str) -> float | None:
    if values.size == 0:
        return None
    if stat == "final":
        return float(values[-1])
    if stat == "rms":
        return float(np.sqrt(np.mean(values**2)))
    if stat in ("median", "mean", "max", "min"):
        return float(getattr(np, stat)(values))
    if stat == "p90":
        return float(np.percentile(values, 90))
    raise ValueError(stat)


def _extreme(ev: Evidence, values: np.ndarray, labels: Sequence[str], what: str) -> Measurement:
    """The max of ``values`` (steps × columns, NaN skipped) and where it is."""
    if values.size == 0 or not np.isfinite(values).any():
        return Measurement(None, f"no {what} in the window")
    flat = int(np.nanargmax(np.where(np.isfinite(values), values, -np.inf)))
    i, j = np.unravel_index(flat, values.shape)
    return Measurement(float(values[i, j]), f"{labels[j]} {ev.at(i)}")


def _trailing_mean(series: np.ndarray, steps: float) -> np.ndarray:
    """Each row the mean of the ``round(steps)`` rows up to it (fewer at the start; NaN rows,
    a phase leaving the task out, stay NaN and do not enter the others' means)."""
    n = max(1, round(steps))
    ok = np.isfinite(series).all(axis=1)
    values = np.where(ok[:, None], series, 0.0)
    sums = np.cumsum(values, axis=0)
    counts = np.cumsum(ok)
    sums[n:] = sums[n:] - sums[:-n]
    counts[n:] = counts[n:] - counts[:-n]
    out = sums / np.maximum(counts, 1)[:, None]
    out[~ok] = np.nan
    return out


@measures(spec.TaskError)
def _task_error(claim: spec.TaskError, ev: Evidence) -> Measurement:
    errors = np.asarray(ev.run.task_error[claim.task])
    if claim.smooth > 0.0:
        errors = _trailing_mean(errors, claim.smooth / ev.run.scenario.dt)  # a row per sim step
    e = np.linalg.norm(errors[ev.steps], axis=1)
    e = e[np.isfinite(e)]  # NaN while a phase leaves the task out
    value = _stat(e, claim.stat)
    return Measurement(value, "" if value is not None else "the task is inactive in the window")


@measures(spec.Condition)
def _condition(claim: spec.Condition, ev: Evidence) -> Measurement:
    track = ev.run.tracks[ev.controller]
    values = []
    for k in ev.steps:
        for level in track.levels[k]:
            if claim.task in level.tasks:
                values.append(level.cond_Lambda_inv if claim.of == "lambda" else level.cond_J)
    x = np.asarray(values, float)
    x = x[~np.isnan(x)]
    value = _stat(x, claim.stat)
    return Measurement(value, f"over {x.size} steps" if value is not None else "no κ reported")


def _full_condition_series(claim, ev: Evidence) -> np.ndarray:
    """κ(D J) of the claim's task at each window step (NaN where it has no rows)."""
    task = ev.stack.task(claim.task)
    out = np.full(len(ev.steps), np.nan)
    for i, k in enumerate(ev.steps):
        kin = ev.kinematics(k)
        J = task.evaluate(kin, ev.run.t[k]).J
        if J.shape[0] == 0:
            continue
        d = unit_scaling(J @ np.linalg.solve(kin.M, J.T), task.unit_blocks)
        out[i] = condition(J @ J.T, d, J.shape[0], root=True)
    return out


@measures(spec.FullCondition)
def _full_condition(claim: spec.FullCondition, ev: Evidence) -> Measurement:
    x = _full_condition_series(claim, ev)
    value = _stat(x[~np.isnan(x)], claim.stat)
    return Measurement(value, f"over {int((~np.isnan(x)).sum())} steps")


@measures(spec.ConditionRatio)
def _condition_ratio(claim: spec.ConditionRatio, ev: Evidence) -> Measurement:
    full = _full_condition_series(claim, ev)
    track = ev.run.tracks[ev.controller]
    star = np.full(len(ev.steps), np.nan)
    for i, k in enumerate(ev.steps):
        for level in track.levels[k]:
            if claim.task in level.tasks:
                star[i] = level.cond_J
    ratio = star / full
    kept = ~np.isnan(ratio)
    value = _stat(ratio[kept], claim.stat)
    if value is None:
        return Measurement(None, "no κ reported")
    pick = {"max": np.argmax, "min": np.argmin, "final": lambda x: x.size - 1}[claim.stat]
    i = int(np.flatnonzero(kept)[pick(ratio[kept])])
    return Measurement(value, f"κ(J*) {star[i]:.3g}, κ(J) {full[i]:.3g} {ev.at(i)}")


@measures(spec.ObstacleDistance)
def _obstacle_distance(claim: spec.ObstacleDistance, ev: Evidence) -> Measurement:
    if claim.of == "geometry":
        d = np.asarray(ev.run.obstacle_gap[claim.task])[ev.steps]
    else:
        task = ev.stack.constraint(claim.task)
        d = np.array(
            [
                min(p.distance for p in task.proximities(ev.kinematics(k), ev.run.t[k]))
                for k in ev.steps
            ]
        )
    if d.size == 0:
        return Measurement(None, "no step in the window")
    i = int(np.argmin(d))
    return Measurement(float(d[i]), ev.at(i))


@measures(spec.LinkDistance)
def _link_distance(claim: spec.LinkDistance, ev: Evidence) -> Measurement:
    item = ev.stack.constraint(claim.task)
    d = np.array(
        [[p.distance for p in item.proximities(ev.kinematics(k), ev.run.t[k])] for k in ev.steps]
    ).reshape(len(ev.steps), len(item.labels))
    least = _extreme(ev, -d, list(item.labels), "step")  # the min as the max of -d
    return Measurement(None if least.value is None else -least.value, least.detail)


def _active_steps(
    ev: Evidence, matches: Callable[[str], bool], *, blocking: bool = False
) -> Measurement:
    """The steps a matching row is active on (``blocking``: or blocks a level)."""
    track = ev.run.tracks[ev.controller]

    def engaged(k: int) -> bool:
        if any(matches(name) for name in track.active[k]):
            return True
        return blocking and any(matches(r) for lv in track.levels[k] for r in lv.blocked_by)

    hits = [k for k in ev.steps if engaged(k)]
    if not hits:
        return Measurement(0, "")
    t = ev.run.t
    return Measurement(len(hits), f"from {t[hits[0]]:.3f} s to {t[hits[-1]]:.3f} s")


@measures(spec.Repulsion)
def _repulsion(claim: spec.Repulsion, ev: Evidence) -> Measurement:
    return _active_steps(ev, lambda name: name.startswith(f"{claim.task}:"), blocking=True)


def _names_joint(name: str, joint: str) -> bool:
    """An active row of a joint's limit handling: analytic ``task:joint`` locks, QP
    ``joint:family_side`` bounds (not its torque rows)."""
    parts = name.split(":")
    return joint in parts and not any(p.startswith("tau_") for p in parts)


@measures(spec.JointLock)
def _joint_lock(claim: spec.JointLock, ev: Evidence) -> Measurement:
    return _active_steps(ev, lambda name: _names_joint(name, claim.joint))


@measures(spec.EffortDecrease)
def _effort_decrease(claim: spec.EffortDecrease, ev: Evidence) -> Measurement:
    if ev.steps.size < 2:
        return Measurement(None, "fewer than two steps in the window")
    task = ev.stack.task(claim.task)
    first, last = (task.potential(ev.kinematics(k)) for k in (ev.steps[0], ev.steps[-1]))
    ratio = first / last if last > 0 else math.inf
    return Measurement(ratio, f"V {first:.4g} → {last:.4g}")


def _usage(ev: Evidence, claim, field: str) -> Measurement:
    series = [c for c in ev.contacts if claim.contacts is None or c.frame in claim.contacts]
    name = f"{field}_{claim.source}"
    columns = [np.asarray(getattr(c, name), float) for c in series if len(getattr(c, name))]
    if not columns:
        return Measurement(None, "no contact in the claim")
    values = np.column_stack([c[ev.steps] for c in columns])
    values = np.where(np.isfinite(values), values, np.nan)  # unloaded steps: undefined
    labels = [c.frame for c in series if len(getattr(c, name))]
    return _extreme(ev, values, labels, "loaded step")


@measures(spec.FrictionUsage)
def _friction(claim: spec.FrictionUsage, ev: Evidence) -> Measurement:
    return _usage(ev, claim, "usage")


@measures(spec.TorsionUsage)
def _torsion(claim: spec.TorsionUsage, ev: Evidence) -> Measurement:
    return _usage(ev, claim, "torsion")


def cop_usage(contact: SurfaceContact, wrench: np.ndarray, rotation: np.ndarray) -> float:
    """The CoP's offset from the sole centre over the half-extent, the larger of x and y
    (0 at the centre, 1 on the edge); NaN without normal force."""
    cop = centre_of_pressure(contact, wrench, rotation)
    if cop is None or contact.sole is None:
        return math.nan
    (x0, x1), (y0, y1) = contact.sole.x, contact.sole.y
    ux = abs(cop[0] - 0.5 * (x0 + x1)) / (0.5 * (x1 - x0))
    uy = abs(cop[1] - 0.5 * (y0 + y1)) / (0.5 * (y1 - y0))
    return float(max(ux, uy))


@measures(spec.CopUsage)
def _cop(claim: spec.CopUsage, ev: Evidence) -> Measurement:
    run = ev.run
    soles = [
        c
        for c in (c.bind(run.robot) for c in run.scenario.contacts)
        if isinstance(c, SurfaceContact) and (claim.contacts is None or c.frame in claim.contacts)
    ]
    if not soles:
        return Measurement(None, "no surface contact in the claim")
    wrenches = (
        run.tracks[ev.controller].wrenches if claim.source == "predicted" else run.wrench_measured
    )
    values = np.array(
        [
            [cop_usage(c, wrenches[c.frame][k], run.contact_rotation[c.frame][k]) for c in soles]
            for k in ev.steps
        ]
    ).reshape(len(ev.steps), len(soles))
    return _extreme(ev, values, [c.frame for c in soles], "loaded step")


@measures(spec.ContactLoad)
def _contact_load(claim: spec.ContactLoad, ev: Evidence) -> Measurement:
    run = ev.run
    frames = claim.contacts or tuple(c.frame for c in run.scenario.contacts)
    wrenches = (
        run.tracks[ev.controller].wrenches if claim.source == "predicted" else run.wrench_measured
    )
    weight = run.robot.mass * GRAVITY
    shares = {}
    for frame in frames:
        series = np.array(
            [
                float(run.contact_rotation[frame][k][:, 2] @ wrenches[frame][k][:3]) / weight
                for k in ev.steps
            ]
        )
        value = _stat(series, claim.stat)
        if value is not None:
            shares[frame] = value
    if not shares:
        return Measurement(None, "no step in the window")
    pick = min if claim.min is not None else max
    frame = pick(shares, key=shares.__getitem__)
    return Measurement(shares[frame], frame)


@measures(spec.ObjectDisplacement)
def _object_displacement(claim: spec.ObjectDisplacement, ev: Evidence) -> Measurement:
    series = np.asarray(ev.run.object_position[claim.object])
    moved = np.linalg.norm(series[ev.steps] - series[0], axis=1)
    return _extreme(ev, moved[:, None], [claim.object], "step")


@measures(spec.AngularMomentum)
def _angular_momentum(claim: spec.AngularMomentum, ev: Evidence) -> Measurement:
    L = angular_momentum(ev.run)[ev.steps][:, ["xyz".index(a) for a in claim.axes]]
    return _extreme(ev, np.linalg.norm(L, axis=1)[:, None], [claim.subject], "step")


@measures(spec.Tilt)
def _tilt(claim: spec.Tilt, ev: Evidence) -> Measurement:
    fid = ev.run.robot.frame_id(claim.frame)
    cos = np.array([ev.kinematics(int(k)).placement(fid).rotation[2, 2] for k in ev.steps])
    return _extreme(ev, np.arccos(np.clip(cos, -1.0, 1.0))[:, None], [claim.frame], "step")


def _joint_columns(robot, joints: Sequence[str] | None) -> tuple[np.ndarray, list[str]]:
    names = list(joints) if joints is not None else list(robot.joint_names)
    return np.array([robot.joint_index(j) for j in names], dtype=int), names


@measures(spec.TorqueUsage)
def _torque(claim: spec.TorqueUsage, ev: Evidence) -> Measurement:
    robot = ev.run.robot
    cols, names = _joint_columns(robot, claim.joints)
    tau = np.asarray(ev.run.tracks[ev.controller].tau).reshape(-1, robot.n)[ev.steps]
    return _extreme(ev, np.abs(tau[:, cols]) / robot.effort_limit[cols], names, "step")


@measures(spec.JointLimits)
def _joint_limits(claim: spec.JointLimits, ev: Evidence) -> Measurement:
    robot = ev.run.robot
    cols, names = _joint_columns(robot, claim.joints)
    q = np.asarray(ev.run.q).reshape(-1, robot.nq)[ev.steps][:, 7 + cols]
    over = np.maximum(q - robot.q_max[cols], robot.q_min[cols] - q)
    found = _extreme(ev, np.maximum(over, 0.0), names, "step")
    if found.value is None or found.value == 0.0:
        return Measurement(0.0 if found.value is not None else None, "inside the limits")
    crossing = int((over > spec.LIMIT_TOLERANCE).any(axis=1).sum())
    return Measurement(found.value, f"{found.detail}; {crossing} steps past 1e-3 rad")


@measures(spec.JointVelocity)
def _joint_velocity(claim: spec.JointVelocity, ev: Evidence) -> Measurement:
    robot = ev.run.robot
    cols, names = _joint_columns(robot, claim.joints)
    v = np.asarray(ev.run.v).reshape(-1, robot.nv)[ev.steps][:, robot.nv - robot.n + cols]
    return _extreme(ev, np.abs(v), names, "step")


@measures(spec.JointAcceleration)
def _joint_acceleration(claim: spec.JointAcceleration, ev: Evidence) -> Measurement:
    robot = ev.run.robot
    cols, names = _joint_columns(robot, claim.joints)
    rows = ev.run.tracks[ev.controller].qdd if claim.source == "commanded" else ev.run.qdd_measured
    a = np.asarray(rows).reshape(-1, robot.nv)[ev.steps][:, robot.nv - robot.n + cols]
    return _extreme(ev, np.abs(a), names, "step")


@measures(spec.Fall)
def _fall(claim: spec.Fall, ev: Evidence) -> Measurement:
    run = ev.run
    t0, t1 = claim.window or (0.0, math.inf)
    fell = run.end == "fell" and run.end_time is not None and t0 - _EPS <= run.end_time
    fell = fell and run.end_time <= t1 + run.scenario.dt + _EPS
    if run.end == "fell":
        return Measurement(fell, f"at {run.end_time:.3f} s ({run.end_message})")
    return Measurement(False, run.end if run.end != "completed" else "")


def _pair_steps(claim, ev: Evidence):
    """(verdict, window steps) of each run holding both controllers."""
    a, b = claim.controllers
    out = []
    for run in ev.runs:
        if a in run.tracks and b in run.tracks:
            steps = _steps_in(run, *_bounds(claim, run.scenario))
            out.append((pair_verdict(run, a, b, tolerance=run.scenario.tolerance), steps))
    return out


@measures(spec.Agreement)
def _agreement(claim: spec.Agreement, ev: Evidence) -> Measurement:
    pairs = _pair_steps(claim, ev)
    disagree = sum(int(v.disagree[s].sum()) for v, s in pairs)
    equal = sum(int(v.expected_equal[s].sum()) for v, s in pairs)
    worst = max(
        (
            float(v.dtau[s][v.expected_equal[s]].max())
            for v, s in pairs
            if v.expected_equal[s].any()
        ),
        default=None,
    )
    detail = f"{equal} steps expected equal" + (
        f", max Δτ {worst:.1e}" if worst is not None else ""
    )
    return Measurement(disagree, detail)


@measures(spec.ExpectedEqual)
def _expected_equal(claim: spec.ExpectedEqual, ev: Evidence) -> Measurement:
    pairs = _pair_steps(claim, ev)
    total = sum(len(s) for _, s in pairs)
    equal = sum(int(v.expected_equal[s].sum()) for v, s in pairs)
    return Measurement(equal / total if total else None, f"{equal} of {total} steps")


@measures(spec.SolveTime)
def _solve_time(claim: spec.SolveTime, ev: Evidence) -> Measurement:
    times = np.asarray(ev.run.tracks[ev.controller].solve_time)[ev.steps] * 1e3
    value = _stat(times, claim.stat)
    return Measurement(value, f"over {times.size} steps")


@measures(spec.SolveTimeRatio)
def _solve_time_ratio(claim: spec.SolveTimeRatio, ev: Evidence) -> Measurement:
    yardstick = np.asarray(ev.run.yardstick) * 1e3
    if yardstick.size != len(ev.run.t):
        return Measurement(None, "no yardstick was timed in this run (compare.yardstick)")
    times = np.asarray(ev.run.tracks[ev.controller].solve_time)[ev.steps] * 1e3
    own, stick = _stat(times, claim.stat), _stat(yardstick[ev.steps], claim.stat)
    if own is None or not stick:
        return Measurement(None, "no step in the window")
    return Measurement(
        own / stick,
        f"{claim.stat} {own:.3f} ms against the yardstick's {stick:.3f} ms, interleaved, "
        f"over {times.size} steps",
    )


@measures(spec.PoseSequence)
def _pose_sequence(claim: spec.PoseSequence, ev: Evidence) -> Measurement:
    robot = ev.run.robot
    idx = ev.stack.task(claim.task).joint_indices
    poses = {name: robot.pose(name)[idx] for name in robot.poses}
    seen: list[str] = []
    switches = []
    for k in ev.steps:
        x_des = np.asarray(ev.run.task_x_des[claim.task][k])
        if not np.isfinite(x_des).all():
            continue
        name = next((n for n, p in poses.items() if np.abs(p - x_des).max() < 1e-9), "(other)")
        if not seen or seen[-1] != name:
            seen.append(name)
            switches.append(f"{name} at {ev.run.t[k]:.2f} s")
    return Measurement(tuple(seen), ", ".join(switches))


@measures(spec.ContactPosition)
def _contact_position(claim: spec.ContactPosition, ev: Evidence) -> Measurement:
    if not len(ev.steps):
        return Measurement(None, "no step in the window")
    k = int(ev.steps[-1])
    kin = ev.kinematics(k)
    origin = kin.placement(ev.run.robot.frame_id(claim.contact)).translation
    n = len(claim.point)
    gap = origin[:n] - np.asarray(claim.point)
    where = ", ".join(f"{x:.4f}" for x in origin[:n])
    return Measurement(float(np.linalg.norm(gap)), f"at ({where}) m, {ev.run.t[k]:.2f} s")


@measures(spec.ActionSequence)
def _action_sequence(claim: spec.ActionSequence, ev: Evidence) -> Measurement:
    phases = ev.run.phases
    return Measurement(
        tuple(p.action for p in phases), ", ".join(f"{p.action} at {p.start:.2f} s" for p in phases)
    )


# -- which claims, on which steps ----------------------------------------------------------------
def implicit_claims(scenario: Scenario, controllers: Sequence[str]) -> list[spec.Claim]:
    """What every scenario claims for every compared controller without saying so, unless a
    declared claim of the same kind names that controller: it falls as ``[expect] fall``
    says, and, when not meant to fall, no joint goes past its position limits (every joint,
    ``LIMIT_TOLERANCE``)."""
    declared = scenario.expect.claims
    out: list[spec.Claim] = []
    for name in controllers:

        def says(kind: type[spec.Claim], name=name) -> bool:
            return any(isinstance(c, kind) and name in c.controllers for c in declared)

        if not says(spec.Fall):
            out.append(spec.Fall(controllers=(name,), falls=scenario.expect.falls(name)))
        if not says(spec.JointLimits) and not scenario.expect.falls(name):
            out.append(spec.JointLimits(controllers=(name,)))
    return out


def _bounds(claim: spec.Claim, scenario: Scenario) -> tuple[float, float]:
    return claim.window or (0.0, scenario.expect.horizon)


def _steps_in(run: Run, t0: float, t1: float) -> np.ndarray:
    t = np.asarray(run.t)
    return np.flatnonzero((t >= t0 - _EPS) & (t <= t1 + _EPS))


def window_steps(claim: spec.Claim, run: Run) -> tuple[np.ndarray | None, str]:
    """The steps of ``run`` a claim is measured on, or None and why it does not apply: a
    claim that is not prefix-safe needs its whole window inside the duration the run was
    asked for; a prefix-safe one is measured over the part that was."""
    scenario = run.scenario
    t0, t1 = _bounds(claim, scenario)
    planned = scenario.duration
    note = ""
    if t1 > planned + _EPS:
        if not claim.prefix_safe or t0 >= planned:
            return None, f"not applicable: its window ends at {t1:g} s, the run was {planned:g} s"
        t1, note = planned, f"over [{t0:g}, {planned:g}] s of the window"
    if run.end != "completed" and run.end_time is not None and run.end_time < t1:
        note = (note + "; " if note else "") + f"the run ended at {run.end_time:.2f} s ({run.end})"
    return _steps_in(run, t0, t1), note


def evaluate_claims(runs: Sequence[Run], controllers: Sequence[str]) -> list[ClaimResult]:
    """Every claim of the runs' scenario that names a compared controller, plus the implicit
    ones, measured and compared (declared claims first, in file order)."""
    scenario = runs[0].scenario
    chosen = [
        (c, False) for c in scenario.expect.claims if set(c.controllers) & set(controllers)
    ] + [(c, True) for c in implicit_claims(scenario, controllers)]
    results = []
    cache: dict = {}
    for claim, implicit in chosen:
        if isinstance(claim, spec.Agreement | spec.ExpectedEqual):
            if set(claim.controllers) <= set(controllers):
                pair = " vs ".join(claim.controllers)
                results.append(_evaluate(claim, pair, runs[0], runs, implicit, cache))
            continue
        for name in claim.controllers:
            if name not in controllers:
                continue
            driven = [r for r in runs if r.driver == name]
            if not driven:
                why = f"not applicable: no run driven by {name}"
                results.append(ClaimResult(claim, name, None, None, why, implicit))
                continue
            results.append(_evaluate(claim, name, driven[0], runs, implicit, cache))
    return results


def _evaluate(
    claim: spec.Claim,
    controller: str,
    run: Run,
    runs: Sequence[Run],
    implicit: bool,
    cache: dict,
) -> ClaimResult:
    if not run.steps:  # e.g. a controller error at the first step: nothing to measure
        why = f"not applicable: the run ended at once ({run.end})"
        return ClaimResult(claim, controller, None, None, why, implicit)
    steps, note = window_steps(claim, run)
    if steps is None:
        return ClaimResult(claim, controller, None, None, note, implicit)
    found = MEASURES[claim.kind](claim, Evidence(run, controller, steps, runs, cache))
    detail = "; ".join(x for x in (found.detail, note) if x)
    return ClaimResult(claim, controller, found.value, claim.holds(found.value), detail, implicit)


def failed(results: Sequence[ClaimResult]) -> list[ClaimResult]:
    """The results whose claim does not hold (not-applicable ones excluded)."""
    return [r for r in results if r.holds is False]
