"""Machine-readable outputs of a comparison: the JSON summary and the NPZ dump."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .claims import evaluate_claims
from .harness import Run
from .metrics import controller_summary, pair_verdict


def summarize(runs: list[Run], controllers: list[str]) -> dict:
    """The ``--json`` summary: per controller (from the run it drove, or the reference run in
    lockstep) and per pair (over every run: like-for-like evaluations on shared states)."""
    scenario = runs[0].scenario
    per_controller = {}
    for name in controllers:
        driven = [r for r in runs if r.driver == name]
        run = driven[0] if driven else runs[0]
        per_controller[name] = controller_summary(run, name)
        per_controller[name]["fall_meant"] = scenario.expect.falls(name)
        if not driven:
            per_controller[name]["note"] = f"evaluated on {run.driver}'s states (lockstep)"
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
        "controllers": per_controller,
        "pairs": pairs,
        "claims": [r.as_dict() for r in evaluate_claims(runs, controllers)],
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


def claims_failed(summary: dict) -> bool:
    """True when a claim of the scenario does not hold (exit code 3)."""
    return any(c["holds"] is False for c in summary.get("claims", ()))


def write_json(summary: dict, path: str | Path) -> None:
    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return str(x)
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list):
            return [clean(v) for v in x]
        return x

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(clean(summary), indent=2, allow_nan=False))


def dump_arrays(runs: list[Run], controllers: list[str]) -> dict[str, np.ndarray]:
    """The ``--dump`` arrays (pinocchio convention). Top-level ``t``, ``q``, ``v``,
    ``a_ref__K``, ``expected_equal`` come from the first run (the reference in lockstep);
    closed mode adds ``q__D``/``v__D``/``t__D`` for each driver D's run."""
    first = runs[0]
    out: dict[str, np.ndarray] = {
        "t": np.asarray(first.t),
        "q": np.asarray(first.q).reshape(first.steps, -1),
        "v": np.asarray(first.v).reshape(first.steps, -1),
        "qdd_measured": np.asarray(first.qdd_measured).reshape(first.steps, -1),
        "joint_names": np.asarray(first.robot.joint_names),
    }
    for name, values in first.a_ref.items():
        out[f"a_ref__{name}"] = np.asarray(values)
    for name in controllers:
        track = first.tracks[name]
        out[f"tau__{name}"] = np.asarray(track.tau).reshape(first.steps, -1)
        out[f"qdd__{name}"] = np.asarray(track.qdd).reshape(first.steps, -1)
        for frame, values in track.wrenches.items():
            out[f"wrench__{name}__{frame}"] = np.asarray(values)
        out[f"active__{name}"] = np.asarray([",".join(a) for a in track.active], dtype=str)
    for frame, values in first.wrench_measured.items():
        out[f"wrench__mujoco__{frame}"] = np.asarray(values)
    if len(controllers) >= 2:
        verdict = pair_verdict(
            first, controllers[0], controllers[1], tolerance=first.scenario.tolerance
        )
        out["expected_equal"] = verdict.expected_equal
    else:
        out["expected_equal"] = np.zeros(first.steps, dtype=bool)
    if first.mode == "closed":
        for run in runs:
            out[f"t__{run.driver}"] = np.asarray(run.t)
            out[f"q__{run.driver}"] = np.asarray(run.q).reshape(run.steps, -1)
            out[f"v__{run.driver}"] = np.asarray(run.v).reshape(run.steps, -1)
    return out


def write_dump(runs: list[Run], controllers: list[str], path: str | Path) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **dump_arrays(runs, controllers))
