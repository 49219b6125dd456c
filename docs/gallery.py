"""Regenerate the site's gallery and the experiments page's measured values.

For each built-in scenario (or those named), run the default comparison (analytic and hqp,
each driving its own MuJoCo run, full duration) and write

* ``docs/_gallery/<name>/``: the report (``report.html``, ``summary.md``, ``summary.json``),
  the report's plots as PNG files and the keyframes of each run (not committed; the
  gallery page shows what is there);
* the scenario's entry of ``docs/measured.json`` (committed): its claims as measured, the
  pair's agreement on the expected-equal steps, the commit and the date. The experiments
  page shows them; the suite checks that they still match the scenarios' claims.

Usage (from the repository root; about a minute per scenario on two cores)::

    .venv/bin/python docs/gallery.py                    # every scenario
    .venv/bin/python docs/gallery.py push obstacle      # some of them
    .venv/bin/python docs/gallery.py --measure-only     # docs/measured.json only
"""

from __future__ import annotations

import argparse
import datetime
import json
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
MEASURED = DOCS / "measured.json"
CONTROLLERS = ("analytic", "hqp")


def _git(*args: str) -> str:
    out = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)
    return out.stdout.strip()


# What the measured values depend on: a change elsewhere (docs/measured.json itself, the
# tests) does not make a measurement -dirty.
MEASURED_CODE = ("analytic", "hqp", "scenarios", "compare", "pyproject.toml", "constraints.txt")


def _commit() -> str:
    """The commit measured, ``-dirty`` when the code it ran (:data:`MEASURED_CODE`) differs
    from it."""
    head = _git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = _git("status", "--porcelain", "--untracked-files=no", "--", *MEASURED_CODE)
    return f"{head}-dirty" if dirty else head


def measured_entry(summary: dict) -> dict:
    """What docs/measured.json keeps of a comparison's summary."""
    claims = [
        {k: c[k] for k in ("claim", "kind", "controller", "expected", "measured", "holds")}
        for c in summary["claims"]
        if not c["implicit"]
    ]
    pairs = [
        {
            "pair": " vs ".join(p["controllers"]) if "controllers" in p else "",
            **{
                k: p.get(k)
                for k in (
                    "steps_compared",
                    "expected_equal_steps",
                    "agree",
                    "disagree",
                    "max_dtau_expected_equal",
                    "max_dqdd_expected_equal",
                    "max_dtau_all",
                )
            },
            "reasons": dict(list(p["reasons"].items())[:4]),
        }
        for p in summary["pairs"]
    ]
    runs = [{k: r[k] for k in ("driver", "steps", "end", "end_time")} for r in summary["runs"]]
    return {
        "measured_at": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "commit": _commit(),
        "duration": summary["duration"],
        "runs": runs,
        "claims": claims,
        "pairs": pairs,
    }


def _plots(runs, summary: dict) -> dict[str, bytes]:
    from compare import plots
    from compare.metrics import pair_verdict

    scenario = runs[0].scenario
    out: dict[str, bytes | None] = {
        "tracking": plots.task_tracking(runs),
        "conditioning": plots.conditioning(runs, scenario.cond_cutoff),
        "residuals": plots.level_residuals(runs),
        "contacts": plots.contacts(runs),
        "limits": plots.limits(runs),
        "solve_times": plots.solve_times(runs),
    }
    names = list(summary["controllers"])
    if len(names) >= 2:
        verdicts = [
            (r.driver, pair_verdict(r, names[0], names[1], tolerance=scenario.tolerance))
            for r in runs
        ]
        out["differences"] = plots.differences(verdicts, runs)
    return {k: v for k, v in out.items() if v is not None}


def run_one(name: str, out: Path, *, measure_only: bool) -> dict:
    """Compare ``name``; write its gallery folder unless ``measure_only``; its entry."""
    from compare.harness import compare_runs
    from compare.outputs import summarize, write_json
    from scenarios import load_scenario

    scenario = load_scenario(name)
    runs = compare_runs(scenario, controllers=CONTROLLERS)
    summary = summarize(runs, list(CONTROLLERS))
    if not measure_only:
        from compare.keyframes import keyframes
        from compare.report import write_report

        folder = out / name
        folder.mkdir(parents=True, exist_ok=True)
        write_json(summary, folder / "summary.json")
        write_report(runs, summary, folder, render=True)
        for key, png in _plots(runs, summary).items():
            (folder / f"{key}.png").write_bytes(png)
        frames, _targets = keyframes(runs)
        for driver, images in frames.items():
            for i, png in enumerate(images):
                (folder / f"keyframe_{driver}_{i}.png").write_bytes(png)
    return measured_entry(summary)


def main(argv: list[str] | None = None) -> int:
    """The command (see the module's docstring)."""
    parser = argparse.ArgumentParser(prog="docs/gallery.py", description=__doc__.split("\n")[0])
    parser.add_argument("scenarios", nargs="*", help="library scenarios (default: all)")
    parser.add_argument("--out", type=Path, default=DOCS / "_gallery", help="gallery folder")
    parser.add_argument(
        "--measure-only", action="store_true", help="update docs/measured.json only"
    )
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from scenarios import environment, library_names

    environment.configure_environment()
    names = args.scenarios or list(library_names())
    unknown = sorted(set(names) - set(library_names()))
    if unknown:
        parser.error(f"not a library scenario: {', '.join(unknown)}")
    data = json.loads(MEASURED.read_text()) if MEASURED.exists() else {"scenarios": {}}
    for name in names:
        print(f"{name} ...", flush=True)
        data["scenarios"][name] = run_one(name, args.out, measure_only=args.measure_only)
        data["scenarios"] = dict(sorted(data["scenarios"].items()))
        MEASURED.write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
