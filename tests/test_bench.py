"""The benchmark command runs and writes the documented rows (numbers are not asserted)."""

from __future__ import annotations

import json

from compare.bench import run_benchmark, write_json
from compare.cli import main

KEYS = {
    "robot",
    "stack",
    "support",
    "levels",
    "controller",
    "solver",
    "median_us",
    "p90_us",
    "max_us",
    "steps",
}


def test_bench_rows_and_json(tmp_path):
    lines: list[str] = []
    rows = run_benchmark(steps=5, sections=("support",), echo=lines.append)
    assert {r.support for r in rows} == {"double", "single", "free"}
    assert {r.controller for r in rows} == {"analytic", "hqp", "floor"}
    assert all(r.median_us > 0 and r.steps == 2 for r in rows)  # sweeps: steps // 2
    assert any("free flight" in line for line in lines)
    path = tmp_path / "bench.json"
    write_json(rows, path)
    data = json.loads(path.read_text())
    assert set(data[0]) >= KEYS


def test_bench_cli_bad_robot_exits_2(capsys):
    try:
        code = main(["bench", "--robot", "asimo"])
    except SystemExit as exit_:  # argparse rejects choices itself
        code = exit_.code
    assert code == 2


def test_bench_standard_section_runs_every_controller():
    """The section the README quotes, PlaCo (native goals, joint limits in the stack)
    included: what a wheel install is checked with (`crosswbc bench --sections standard`)."""
    rows = run_benchmark(steps=3, sections=("standard",), echo=lambda line: None)
    controllers = {r.controller for r in rows}
    assert {"analytic", "hqp", "placo", "floor"} <= controllers
