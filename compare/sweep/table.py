"""The sweep's rows on disk: Parquet (pyarrow), one file per finished batch.

Only the process that drives the sweep writes, and each batch goes to a new file (written
under a temporary name, then renamed), so that no two writers share a file and an
interrupted sweep leaves whole files only. Every file has :data:`SCHEMA`; ``docs/sweeps.md``
describes the columns. A folder's rows are the union of its files, the latest row of a run
winning (a run lost with its worker and redone on ``--resume``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

PART_GLOB = "part-*.parquet"
_f64, _i64, _str, _bool = pa.float64(), pa.int64(), pa.string(), pa.bool_()
SCHEMA = pa.schema(
    [
        ("run_id", _str),
        ("index", _i64),
        ("sweep", _str),
        ("scenario", _str),
        ("controller", _str),
        ("solver", _str),
        ("mode", _str),
        ("driver", _str),
        ("evaluate", pa.list_(_str)),
        ("seed", _i64),
        ("combo", _str),
        ("drawn", _str),
        ("scenario_sha256", _str),
        ("scenario_toml", _str),
        ("crosswbc_version", _str),
        ("status", _str),
        ("error", _str),
        ("end", _str),
        ("end_time", _f64),
        ("end_message", _str),
        ("fell", _bool),
        ("fall_meant", _bool),
        ("fall_time", _f64),
        ("steps", _i64),
        ("duration", _f64),
        (
            "tasks",
            pa.list_(
                pa.struct(
                    [
                        ("task", _str),
                        ("unit", _str),
                        ("rms_error", _f64),
                        ("max_error", _f64),
                        ("rms_error_angular", _f64),
                    ]
                )
            ),
        ),
        ("max_friction_usage", _f64),
        ("max_friction_usage_measured", _f64),
        ("max_torsion_usage", _f64),
        ("max_torsion_usage_measured", _f64),
        ("max_torque_usage", _f64),
        ("max_joint_limit_excess", _f64),
        ("joint_limit_steps", _i64),
        (
            "agreement",
            pa.list_(
                pa.struct(
                    [
                        ("other", _str),
                        ("steps", _i64),
                        ("expected_equal", _i64),
                        ("agree", _i64),
                        ("disagree", _i64),
                        ("max_dtau_expected_equal", _f64),
                        ("max_dqdd_expected_equal", _f64),
                        ("max_dtau", _f64),
                    ]
                )
            ),
        ),
        (
            "dtau_by_active",
            pa.list_(
                pa.struct(
                    [
                        ("other", _str),
                        ("active_rows", _i64),
                        ("steps", _i64),
                        ("max_dtau", _f64),
                        ("median_dtau", _f64),
                    ]
                )
            ),
        ),
        (
            "claims",
            pa.list_(
                pa.struct(
                    [
                        ("claim", _str),
                        ("kind", _str),
                        ("controller", _str),
                        ("expected", _str),
                        ("measured", _str),
                        ("holds", _bool),
                        ("detail", _str),
                    ]
                )
            ),
        ),
        ("claims_held", _i64),
        ("claims_failed", _i64),
        ("claims_not_applicable", _i64),
        ("solve_time_median_us", _f64),
        ("solve_time_p99_us", _f64),
        ("yardstick_median_us", _f64),
        ("yardstick_p99_us", _f64),
        ("wall_time_s", _f64),
        ("worker", _str),
    ]
)
COLUMNS = tuple(SCHEMA.names)


class BatchWriter:
    """Writes rows to ``folder``, one Parquet file per :meth:`write` call; file names sort in
    the order they were written (across sweeps of the same folder too)."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._stem = f"part-{time.time_ns():020d}-{os.getpid()}"
        self._count = 0
        self.written: list[Path] = []

    def write(self, rows: Iterable[Mapping[str, Any]]) -> Path | None:
        rows = [{k: row.get(k) for k in COLUMNS} for row in rows]
        if not rows:
            return None
        path = self.folder / f"{self._stem}-{self._count:05d}.parquet"
        tmp = path.with_suffix(".parquet.tmp")
        pq.write_table(pa.Table.from_pylist(rows, schema=SCHEMA), tmp)
        os.replace(tmp, path)
        self._count += 1
        self.written.append(path)
        return path


def part_files(folder: str | Path) -> list[Path]:
    return sorted(Path(folder).glob(PART_GLOB))


def read_rows(folder: str | Path) -> list[dict[str, Any]]:
    """Every run's latest row in ``folder`` (in the order of the runs' ``index``)."""
    latest: dict[str, dict[str, Any]] = {}
    for path in part_files(folder):
        for row in pq.read_table(path, schema=SCHEMA).to_pylist():
            latest[row["run_id"]] = row
    return sorted(latest.values(), key=lambda r: (r["index"], r["run_id"]))


def finished(rows: Iterable[Mapping[str, Any]]) -> set[str]:
    """The runs ``--resume`` skips: every recorded run except those lost with a worker."""
    return {r["run_id"] for r in rows if r["status"] != "lost"}
