"""Machine-readable outputs of a comparison: the JSON summary, the NPZ dump and the exit code
of ``crosswbc compare``. Every key is described in ``docs/outputs.md``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .claims import evaluate_claims
from .harness import ControllerTrack, Run
from .metrics import contact_switches, controller_summary, pair_verdict
from .timeline import events

# Exit codes of ``crosswbc compare``; when several apply, the first of BAD_INPUT,
# INTERRUPTED, RUN_FAILED, CLAIM_FAILED, DISAGREE is returned.
EXIT_OK = 0
EXIT_DISAGREE = 1  # the controllers disagreed on expected-equal steps
EXIT_BAD_INPUT = 2  # a bad file, key or flag (one line on stderr)
EXIT_CLAIM_FAILED = 3  # a claim declared in the scenario's [expect] does not hold
EXIT_RUN_FAILED = 4  # a fall the scenario does not declare, or every run a controller error
EXIT_INTERRUPTED = 130  # Ctrl-C: what was computed is written


def summarize(runs: list[Run], controllers: list[str]) -> dict:
    """The ``--json`` summary: per controller (from the run it drove, or the reference run in
    lockstep) and per pair (over every run: like-for-like evaluations on shared states)."""
    scenario = runs[0].scenario
    per_controller = {}
    for name in controllers:
        driven = [r for r in runs if r.driver == name]
        run = driven[0] if driven else runs[0]
        per_controller[name] = controller_summary(run, name)
        setup = run.tracks[name].setup
        if setup is not None:
            per_controller[name].update(setup.as_dict())
        per_controller[name]["fall_meant"] = scenario.expect.falls(name)
        if not driven:
            why = "lockstep" if run.mode == "lockstep" else "its own run was not started"
            per_controller[name]["note"] = f"evaluated on {run.driver}'s states ({why})"
    pairs = []
    for i, a in enumerate(controllers):
        for b in controllers[i + 1 :]:
            verdicts = [pair_verdict(r, a, b, tolerance=scenario.tolerance) for r in runs]
            merged = _merge([v.summary() for v in verdicts])
            merged["per_run"] = {r.driver: v.summary() for r, v in zip(runs, verdicts, strict=True)}
            pairs.append(merged)
    return {
        "scenario": scenario.name,
        "description": scenario.description,
        "robot": runs[0].robot.name,
        "mode": runs[0].mode,
        "dt": scenario.dt,
        "duration": scenario.duration,
        "expect": {
            "fall": list(f) if isinstance(f := scenario.expect.fall, tuple) else f,
            "equivalence": scenario.expect.equivalence,
            "reason": scenario.expect.reason,
        },
        "runs": [
            {
                "driver": r.driver,
                "steps": r.steps,
                "end": r.end,
                "end_time": r.end_time,
                "end_message": r.end_message,
                "fall_meant": scenario.expect.falls(r.driver),
                "phases": [p.as_dict() for p in r.phases],
                "switches": contact_switches(r),
            }
            for r in runs
        ],
        "events": [
            {"kind": e.kind, "start": e.start, "end": e.end, "tag": e.tag, "detail": e.detail}
            for e in events(runs)
        ],
        "controllers": per_controller,
        "pairs": pairs,
        "claims": [r.as_dict() for r in evaluate_claims(runs, controllers)],
    }


def run_summary(run: Run) -> dict:
    """What ``crosswbc run --json`` writes of one run: how it ended (``end``, ``end_time``;
    ``fall_time`` when it fell, else None), its ``phases`` (the actions it went through:
    :meth:`compare.behavior.PhaseRecord.as_dict`) and its ``switches`` (:func:`contact_switches`)."""
    return {
        "scenario": run.scenario.name,
        "controller": run.driver,
        "steps": run.steps,
        "end": run.end,
        "end_time": run.end_time,
        "fall_time": run.end_time if run.end == "fell" else None,
        "end_message": run.end_message,
        "phases": [p.as_dict() for p in run.phases],
        "switches": contact_switches(run),
    }


def _merge(summaries: list[dict]) -> dict:
    out = dict(summaries[0])
    out.pop("per_run", None)
    for key in ("steps_compared", "expected_equal_steps", "agree", "disagree"):
        out[key] = sum(s[key] for s in summaries)
    for key in ("max_dtau_expected_equal", "max_dqdd_expected_equal", "max_dtau_all"):
        values = [s[key] for s in summaries if s[key] is not None]
        out[key] = max(values) if values else None
    reasons: dict[str, int] = {}
    for s in summaries:
        for r, n in s["reasons"].items():
            reasons[r] = reasons.get(r, 0) + n
    out["reasons"] = dict(sorted(reasons.items(), key=lambda kv: -kv[1]))
    return out


def equivalence_failed(summary: dict) -> bool:
    """True when some expected-equal step disagreed (exit code 1)."""
    return any(p["disagree"] > 0 for p in summary["pairs"])


def unmeant_falls(summary: dict) -> list[str]:
    """Drivers whose run fell though the scenario does not declare it."""
    return [r["driver"] for r in summary["runs"] if r["end"] == "fell" and not r["fall_meant"]]


def exit_code(summary: dict) -> int:
    """The exit code of ``crosswbc compare`` for a written summary (see the EXIT_ codes)."""
    runs = summary["runs"]
    if any(r["end"] == "interrupted" for r in runs):
        return EXIT_INTERRUPTED
    if unmeant_falls(summary) or all(r["end"] == "controller error" for r in runs):
        return EXIT_RUN_FAILED
    if any(c.get("holds") is False for c in summary.get("claims", ())):
        return EXIT_CLAIM_FAILED
    if equivalence_failed(summary):
        return EXIT_DISAGREE
    return EXIT_OK


def _json_safe(x):
    """NaN and ±inf become null (JSON has no such numbers; the value is undefined)."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    return x


def write_json(summary: dict, path: str | Path) -> None:
    """Write the summary as JSON (non-finite numbers as null), creating the folder."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(_json_safe(summary), indent=2, allow_nan=False))


def _steps(values: list, steps: int) -> np.ndarray:
    """A (steps, m) array of per-step vectors ((0, 0) for a run without steps)."""
    return np.asarray(values, float).reshape(steps, -1) if steps else np.zeros((0, 0))


def _blocked_cell(levels) -> str:
    """``"2=row,row;3=row"``: each blocked level's priority and the rows that block it."""
    return ";".join(f"{lv.priority}=" + ",".join(lv.blocked_by) for lv in levels if lv.blocked)


def _status_cell(levels) -> str:
    """``"0=solved;1=solved;2=rank_deficient"``: each level's priority and status."""
    return ";".join(f"{lv.priority}={lv.status}" for lv in levels)


def _infeasible_cell(levels) -> str:
    """``"1,3"``: the priorities of the levels flagged infeasible."""
    return ",".join(str(lv.priority) for lv in levels if not lv.feasible)


def _track_arrays(prefix: str, track: ControllerTrack, steps: int) -> dict[str, np.ndarray]:
    out = {
        f"{prefix}__tau": _steps(track.tau, steps),
        f"{prefix}__qdd": _steps(track.qdd, steps),
        f"{prefix}__solve_time": np.asarray(track.solve_time, float),
        f"{prefix}__active": np.asarray([",".join(a) for a in track.active], dtype=str),
        f"{prefix}__blocked": np.asarray([_blocked_cell(step) for step in track.levels], dtype=str),
        f"{prefix}__status": np.asarray([_status_cell(step) for step in track.levels], dtype=str),
        f"{prefix}__infeasible": np.asarray(
            [_infeasible_cell(step) for step in track.levels], dtype=str
        ),
    }
    for frame, values in track.wrenches.items():
        out[f"{prefix}__wrench__{frame}"] = _steps(values, steps)
    return out


def dump_arrays(runs: list[Run], controllers: list[str]) -> dict[str, np.ndarray]:
    """The ``--dump`` arrays (pinocchio convention), one group of keys per run, prefixed by
    the run's driver ``D`` (closed mode: every controller; lockstep: the reference):

    - the run itself: ``D__t``, ``D__q``, ``D__v``, ``D__qdd_measured`` (MuJoCo),
      ``D__wrench_mujoco__F``, ``D__a_ref__K``, ``D__task_error__K``; what ``D`` commanded
      and applied in its own run: ``D__tau``, ``D__qdd``, ``D__wrench__F``, ``D__active``,
      ``D__blocked``, ``D__status``, ``D__infeasible``, ``D__solve_time``;
      ``D__angular_momentum``; ``D__yardstick`` when the run timed it;
    - the other controllers ``C`` evaluated on ``D``'s states without acting:
      ``D__shadow__C__tau`` (and ``__qdd``, ``__wrench__F``, ``__active``, ``__blocked``,
      ``__status``, ``__infeasible``, ``__solve_time``);
    - per pair: ``D__expected_equal__A__B`` (bool per step);

    and ``joint_names``, ``controllers``, ``drivers``, ``mode``."""
    first = runs[0]
    out: dict[str, np.ndarray] = {
        "joint_names": np.asarray(first.robot.joint_names),
        "controllers": np.asarray(controllers),
        "drivers": np.asarray([r.driver for r in runs]),
        "mode": np.asarray(first.mode),
    }
    for run in runs:
        d, steps = run.driver, run.steps
        out[f"{d}__t"] = np.asarray(run.t, float)
        out[f"{d}__q"] = _steps(run.q, steps)
        out[f"{d}__v"] = _steps(run.v, steps)
        out[f"{d}__qdd_measured"] = _steps(run.qdd_measured, steps)
        for frame, values in run.wrench_measured.items():
            out[f"{d}__wrench_mujoco__{frame}"] = _steps(values, steps)
        for name, values in run.a_ref.items():
            out[f"{d}__a_ref__{name}"] = _steps(values, steps)
        for name, values in run.task_error.items():
            out[f"{d}__task_error__{name}"] = _steps(values, steps)
        out[f"{d}__angular_momentum"] = _steps(run.angular_momentum, steps)
        if run.yardstick:
            out[f"{d}__yardstick"] = np.asarray(run.yardstick, float)
        for name in controllers:
            prefix = d if name == d else f"{d}__shadow__{name}"
            out.update(_track_arrays(prefix, run.tracks[name], steps))
        for i, a in enumerate(controllers):
            for b in controllers[i + 1 :]:
                verdict = pair_verdict(run, a, b, tolerance=run.scenario.tolerance)
                out[f"{d}__expected_equal__{a}__{b}"] = verdict.expected_equal
    return out


def write_dump(runs: list[Run], controllers: list[str], path: str | Path) -> None:
    """Write :func:`dump_arrays` as a compressed ``.npz``, creating the folder."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **dump_arrays(runs, controllers))
