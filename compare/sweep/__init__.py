"""Sweeps: a scenario × controller × backend × parameter grid, run on Dask.

- :mod:`.spec`: sweep files (TOML) and the runs they expand to, each validated;
- :mod:`.run`: one run through the harness of ``crosswbc compare``, reduced to a row;
- :mod:`.engine`: the runs as Dask futures on a LocalCluster or an existing scheduler;
- :mod:`.table`: the rows as Parquet, a file per finished batch;
- :mod:`.aggregate`, :mod:`.plots`, :mod:`.report`: the sweep's HTML report;
- :func:`run_sweep`: all of it, as ``crosswbc sweep`` does (``docs/sweeps.md``).

Importing this package loads neither Dask nor pyarrow: :func:`run_sweep` does.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scenarios.errors import CrossWBCError

from .run import comparable, compare_command, run_one
from .spec import RunSpec, Sweep, library_sweeps, load_sweep, parse_sweep

ROWS = "rows"  # the folder of the Parquet files, inside the sweep's folder

__all__ = [
    "RunSpec",
    "Sweep",
    "SweepResult",
    "library_sweeps",
    "load_sweep",
    "parse_sweep",
    "run_sweep",
]


@dataclass
class SweepResult:
    """What :func:`run_sweep` did: ``rows`` (every run of the sweep, on disk), how many were
    ``run`` now and ``skipped`` (already on disk, ``resume``), the cluster's ``workers``, the
    wall time of the runs (s), the report's paths and the worst runs kept."""

    rows: list[dict[str, Any]]
    run: int
    skipped: int
    workers: int
    wall_time: float
    report: Path
    summary: Path
    kept: list = field(default_factory=list)
    interrupted: bool = False

    @property
    def failed(self) -> list[dict[str, Any]]:
        """Rows of runs that raised or were lost with their worker."""
        return [r for r in self.rows if r["status"] != "ok"]


def run_sweep(
    sweep: Sweep,
    *,
    out: str | Path,
    specs: list[RunSpec] | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    cluster=None,
    runner: Callable[..., dict[str, Any]] = run_one,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run ``sweep`` (its ``specs``, :meth:`Sweep.runs` when None) into the folder ``out``:
    rows as Parquet (``out/rows/``), then the worst runs' own reports (``runs/RUN_ID/``) and the sweep's
    report. The runs go to ``cluster`` (a :class:`compare.sweep.engine.Cluster`, left open),
    or to one :func:`compare.sweep.engine.connect` opens with ``workers`` or ``scheduler``
    and closes at the end. ``runner(spec, keep=...)`` computes a row
    (:func:`compare.sweep.run.run_one`).
    Raises :class:`CrossWBCError` when ``out`` holds rows already and ``resume`` is False."""
    from . import engine, table
    from .report import write_sweep_report

    specs = sweep.runs() if specs is None else specs
    out = Path(out)
    rows_dir = out / ROWS
    on_disk = table.read_rows(rows_dir) if rows_dir.is_dir() else []
    if on_disk and not resume:
        raise CrossWBCError(
            f"--out {out}: holds the rows of a sweep already; pass --resume to go on with "
            "it, or choose another folder"
        )
    done = table.finished(on_disk)
    todo = [s for s in specs if s.run_id not in done]
    with (
        engine.connect(workers=workers, scheduler=scheduler)
        if cluster is None
        else contextlib.nullcontext(cluster)
    ) as cluster:
        n_workers = cluster.workers
        outcome = engine.run_all(
            cluster, todo, out=rows_dir, batch=sweep.batch, runner=runner, progress=progress
        )
        ids = {s.run_id for s in specs}
        rows = [r for r in table.read_rows(rows_dir) if r["run_id"] in ids]
        kept = [] if outcome.interrupted else _keep_worst(cluster, sweep, specs, rows, out, runner)
    facts = [
        f"Base scenario {sweep.base}; {len(specs)} runs ({len(todo)} run now on {n_workers} "
        f"workers in {outcome.wall_time:.1f} s, {len(specs) - len(todo)} found on disk); "
        f"sweep file {sweep.file}.",
        "Fall rates count the runs that finished; task errors are RMS over each run, in the "
        "task's unit; usage maxima over each run (friction and torsion on loaded steps); the "
        "agreement rate is agreeing over expected-equal steps, pooled over runs.",
    ]
    report, summary = write_sweep_report(
        rows,
        out,
        title=f"sweep {sweep.name}",
        description=sweep.description,
        facts=facts,
        kept=kept,
    )
    return SweepResult(
        rows=rows,
        run=len(todo),
        skipped=len(specs) - len(todo),
        workers=n_workers,
        wall_time=outcome.wall_time,
        report=report,
        summary=summary,
        kept=kept,
        interrupted=outcome.interrupted,
    )


def _keep_worst(cluster, sweep: Sweep, specs, rows, out: Path, runner) -> list:
    """The worst runs' own compare reports in ``out/runs/RUN_ID/`` (run again, with their
    dumps), reusing the folders a previous sweep of the same folder wrote."""
    from . import aggregate, engine
    from .report import Kept

    by_id = {s.run_id: s for s in specs}
    worst = aggregate.worst(rows, sweep.worst)
    missing = [
        by_id[r["run_id"]]
        for r in worst
        if not (out / "runs" / r["run_id"] / "report.html").is_file()
    ]
    again = {r["run_id"]: r for r in engine.rerun_kept(cluster, missing, runner=runner)}
    kept = []
    for row in worst:
        folder = out / "runs" / row["run_id"]
        rerun = again.get(row["run_id"])
        reproduced = True
        if rerun is not None:
            folder.mkdir(parents=True, exist_ok=True)
            for name, data in (rerun.get("files") or {}).items():
                (folder / name).write_bytes(data)
            reproduced = comparable(rerun) == comparable(row)
        kept.append(
            Kept(row, f"runs/{row['run_id']}", compare_command(by_id[row["run_id"]]), reproduced)
        )
    return kept
