"""One run of a sweep, on a worker: the harness of ``crosswbc compare``, reduced to one row.

:func:`run_one` simulates a :class:`~compare.sweep.spec.RunSpec` with
:func:`compare.harness.simulate` and summarizes it with :func:`compare.outputs.summarize`
(the per-controller numbers, the pair verdicts and the claims of ``summary.json``); the row
holds the run's controller's part of that summary. With ``keep=True`` it also returns the
files of the run's own comparison (``report.html``, ``summary.md``, ``summary.json``, the
``--dump`` arrays and the run's scenario file), for the worst runs of a sweep.

A row depends on nothing but the spec: sweeping the same file twice gives the same rows,
the timing columns (:data:`TIMING_COLUMNS`, and the measured values of timing claims) apart.
"""

from __future__ import annotations

import importlib.metadata
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from .spec import RunSpec

# Columns that time the machine, not the controller: they differ between two sweeps of the
# same file.
TIMING_COLUMNS = (
    "solve_time_median_us",
    "solve_time_p99_us",
    "yardstick_median_us",
    "yardstick_p99_us",
    "wall_time_s",
    "worker",
)
TIMING_CLAIMS = ("solve_time", "solve_time_ratio")  # their measured value is a time
STATUSES = ("ok", "error", "lost")  # lost: the worker died running it (after a retry)


def crosswbc_version() -> str:
    try:
        return importlib.metadata.version("crosswbc")
    except importlib.metadata.PackageNotFoundError:
        return "0+unknown"


def identity(spec: RunSpec) -> dict[str, Any]:
    """The columns that say which run a row is (every row has them, failed ones too)."""
    return {
        "run_id": spec.run_id,
        "index": spec.index,
        "sweep": spec.sweep,
        "scenario": spec.scenario,
        "controller": spec.controller,
        "solver": spec.solver,
        "mode": spec.mode,
        "driver": spec.driver,
        "evaluate": list(spec.evaluate),
        "seed": spec.seed,
        "combo": json.dumps(spec.combo, sort_keys=True),
        "drawn": json.dumps(spec.drawn, sort_keys=True),
        "scenario_sha256": spec.scenario_sha256,
        "scenario_toml": spec.scenario_toml,
        "crosswbc_version": crosswbc_version(),
    }


def failed_row(spec: RunSpec, status: str, error: str) -> dict[str, Any]:
    """The row of a run that did not finish: ``status`` ``"error"`` (it raised) or
    ``"lost"`` (its worker died)."""
    return {**identity(spec), "status": status, "error": error}


def run_one(spec: RunSpec, *, keep: bool = False) -> dict[str, Any]:
    """Simulate ``spec`` and return its row; with ``keep``, the row's ``files`` entry maps
    file names to the bytes of the run's own comparison report."""
    from ..harness import simulate
    from ..outputs import summarize

    started = time.perf_counter()
    scenario = spec.load()
    controllers = list(spec.evaluate)
    run = simulate(
        scenario, driver=spec.driver, evaluate=controllers, mode=spec.mode, solver=spec.solver
    )
    summary = summarize([run], controllers)
    row = {
        **identity(spec),
        "status": "ok",
        "error": None,
        **_outcome(spec, run, summary),
        "wall_time_s": time.perf_counter() - started,
    }
    if keep:
        row["files"] = _report_files(spec, run, summary, controllers)
    return row


def _outcome(spec: RunSpec, run, summary: dict) -> dict[str, Any]:
    c = spec.controller
    mine = summary["controllers"][c]
    track = run.tracks[c]
    times = np.asarray(track.solve_time, float) * 1e6
    stick = np.asarray(run.yardstick, float) * 1e6
    claims = [x for x in summary["claims"] if c in x["controller"].split(" vs ")]
    holds = [x["holds"] for x in claims]
    return {
        "end": run.end,
        "end_time": run.end_time,
        "end_message": run.end_message,
        "fell": run.end == "fell",
        "fall_meant": bool(mine["fall_meant"]),
        "fall_time": mine["fall_time"],
        "steps": run.steps,
        "duration": run.scenario.duration,
        "tasks": [
            {
                "task": name,
                "unit": t["unit"],
                "rms_error": t["rms_error"],
                "max_error": t["max_error"],
                "rms_error_angular": t.get("rms_error_angular"),
            }
            for name, t in mine["tasks"].items()
        ],
        "max_friction_usage": mine["max_friction_usage_predicted"],
        "max_friction_usage_measured": mine["max_friction_usage_measured"],
        "max_torsion_usage": mine["max_torsion_usage_predicted"],
        "max_torsion_usage_measured": mine["max_torsion_usage_measured"],
        "max_torque_usage": mine["max_torque_usage"],
        "max_joint_limit_excess": mine["joint_limit_violations"]["max"],
        "joint_limit_steps": mine["joint_limit_violations"]["count"],
        "agreement": _agreement(c, summary),
        "dtau_by_active": _dtau_by_active(c, run),
        "claims": [
            {
                "claim": x["claim"],
                "kind": x["kind"],
                "controller": x["controller"],
                "expected": x["expected"],
                "measured": json.dumps(x["measured"]),
                "holds": x["holds"],
                "detail": x["detail"],
            }
            for x in claims
        ],
        "claims_held": holds.count(True),
        "claims_failed": holds.count(False),
        "claims_not_applicable": holds.count(None),
        "solve_time_median_us": float(np.median(times)) if times.size else None,
        "solve_time_p99_us": float(np.percentile(times, 99)) if times.size else None,
        "yardstick_median_us": float(np.median(stick)) if stick.size else None,
        "yardstick_p99_us": float(np.percentile(stick, 99)) if stick.size else None,
    }


def _agreement(controller: str, summary: dict) -> list[dict[str, Any]]:
    """The pair verdicts of ``summary`` that involve ``controller``, one per other one."""
    out = []
    for pair in summary["pairs"]:
        a, b = pair["controllers"]
        if controller not in (a, b):
            continue
        out.append(
            {
                "other": b if a == controller else a,
                "steps": pair["steps_compared"],
                "expected_equal": pair["expected_equal_steps"],
                "agree": pair["agree"],
                "disagree": pair["disagree"],
                "max_dtau_expected_equal": pair["max_dtau_expected_equal"],
                "max_dqdd_expected_equal": pair["max_dqdd_expected_equal"],
                "max_dtau": pair["max_dtau_all"],
            }
        )
    return out


def _dtau_by_active(controller: str, run) -> list[dict[str, Any]]:
    """Δτ / max(1, |τ|∞) (:func:`compare.metrics.pair_verdict`) against the number of active
    inequality rows at each step (the larger of the two controllers' counts): per other
    controller and count, the steps, the largest and the median Δτ."""
    from ..metrics import pair_verdict

    out = []
    for other in run.tracks:
        if other == controller:
            continue
        verdict = pair_verdict(run, controller, other, tolerance=run.scenario.tolerance)
        counts = np.array(
            [
                max(len(a), len(b))
                for a, b in zip(
                    run.tracks[controller].active, run.tracks[other].active, strict=True
                )
            ],
            dtype=int,
        )
        for n in np.unique(counts):
            dtau = verdict.dtau[counts == n]
            out.append(
                {
                    "other": other,
                    "active_rows": int(n),
                    "steps": int(dtau.size),
                    "max_dtau": float(dtau.max()),
                    "median_dtau": float(np.median(dtau)),
                }
            )
    return out


def _report_files(spec: RunSpec, run, summary: dict, controllers: list[str]) -> dict[str, bytes]:
    from ..outputs import write_dump, write_json
    from ..report import write_report

    with tempfile.TemporaryDirectory(prefix="crosswbc-sweep-") as tmp:
        folder = Path(tmp)
        write_json(summary, folder / "summary.json")
        write_dump([run], controllers, folder / "dump.npz")
        write_report([run], summary, folder, render=spec.render)
        (folder / "scenario.toml").write_text(spec.scenario_toml)
        return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def compare_command(spec: RunSpec) -> str:
    """The ``crosswbc compare`` command that repeats a run from its ``scenario.toml``."""
    parts = ["crosswbc compare scenario.toml", f"--controllers {','.join(spec.evaluate)}"]
    parts.append(f"--mode lockstep --reference {spec.driver}")
    if spec.solver is not None:
        parts.append(f"--solver {spec.solver}")
    if spec.duration is not None:
        parts.append(f"--duration {spec.duration!r}")
    return " ".join(parts)


def comparable(row: dict[str, Any]) -> dict[str, Any]:
    """``row`` without what times the machine: the timing columns, and the measured value,
    verdict and detail of timing claims (with the claim counts they enter). Two sweeps of the
    same file give equal ``comparable`` rows; NaN compares equal to NaN here."""
    out = {
        k: _nan_safe(v)
        for k, v in row.items()
        if k not in (*TIMING_COLUMNS, "files", "claims_held", "claims_failed")
        and k != "claims_not_applicable"
    }
    out["claims"] = [
        {**c, "measured": None, "holds": None, "detail": None} if c["kind"] in TIMING_CLAIMS else c
        for c in row.get("claims") or ()
    ]
    return out


def _nan_safe(value: Any) -> Any:
    if isinstance(value, float) and value != value:
        return "nan"
    if isinstance(value, list):
        return [_nan_safe(v) for v in value]
    if isinstance(value, dict):
        return {k: _nan_safe(v) for k, v in value.items()}
    return value
