"""The benchmark command runs and writes the documented rows (numbers are not asserted)."""

from __future__ import annotations

import json
import re

from compare.bench import (
    BINDING_CONTROLLERS,
    format_binding_ratios,
    format_table,
    measure,
    measure_binding,
    run_benchmark,
    write_json,
)
from compare.cli import main
from compare.timing import FAMILIES, Row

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
    "table",
    "first_call_ms",
    "hierarchy",
    "families",
    "missing",
}


def test_bench_rows_and_json(tmp_path):
    lines: list[str] = []
    rows = run_benchmark(steps=5, sections=("support",), echo=lines.append)
    assert {r.support for r in rows} == {"double", "single", "free"}
    assert {r.controller for r in rows} == {"analytic", "hqp", "floor"}
    assert all(r.median_us > 0 and r.steps == 2 for r in rows)  # sweeps: steps // 2
    assert all(r.table == "support" and r.first_call_ms > 0 for r in rows)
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


def test_main_table_rows_say_what_they_solve(g1):
    """Every main-table row solves the standard stack; the families it leaves out are listed
    (the analytic law has no inequalities; PlaCo bounds no yaw moment; hqp has them all)."""
    rows = measure(g1, controllers=("analytic", "hqp/proxqp", "placo", "floor"), steps=2)
    by = {r.controller: r for r in rows}
    assert {r.table for r in rows} == {"main"}
    assert by["hqp"].missing == [] and by["hqp"].hierarchy == "strict"
    assert by["analytic"].families == ["contacts", "joint_pos"]
    assert set(by["analytic"].missing) == set(FAMILIES) - {"contacts", "joint_pos"}
    if "placo" in by:
        assert by["placo"].missing == ["yaw"] and by["placo"].hierarchy == "weighted"
    text = format_table(rows, "main")
    header = text.splitlines()[2]  # a blank line, the title, then the header
    assert "missing" in header and "1st ms" in header


def test_binding_table_times_every_controller_on_the_drivers_states():
    """The CoP-limited motion, replayed in lockstep: one row per controller, each timed on
    the same steps; the note counts the QP and blocked steps of the driver."""
    rows, note = measure_binding(duration=0.4, warmup=2)
    assert [r.controller for r in rows] == [*BINDING_CONTROLLERS, "placo"]
    assert {r.table for r in rows} == {"binding"} and {r.steps for r in rows} == {198}
    by = {r.controller: r for r in rows}
    assert by["hqp"].hierarchy == "robust" and by["hqp:strict"].hierarchy == "strict"
    assert "cop" in by["hqp"].families and "cop" in by["analytic"].missing
    qp, blocked = (int(n) for n in re.findall(r"on (\d+) \(", note))
    assert 0 < blocked <= qp < 198, note


def test_binding_ratios_are_against_analytic_and_the_interleaved_placo_step():
    def row(controller, median):
        return Row("g1", "s", "double", 2, controller, "-", median, 0, 0, 0, 10, table="binding")

    binding = [row("hqp", 300.0), row("analytic", 200.0)]
    text = format_binding_ratios([*binding, row("placo", 100.0)])
    assert "hqp: 1.50× analytic (same states), 3.00× placo's standard step" in text
    assert "analytic: 2.00× placo's standard step" in text
    assert "placo:" not in text and "≤ 2.73×" in text
    assert "placo" not in format_binding_ratios(binding)


def _rows(residuals, words=()):
    from compare.harness import LevelRow

    words = dict(words)
    return [
        LevelRow(
            p, (f"task{p}",), 1, 1.0, 1.0, True, False, "solved", r, exactness=words.get(p, "")
        )
        for p, r in enumerate(residuals)
    ]


def test_a_differing_step_is_explained_only_at_or_above_where_the_commands_part():
    """The backends table's contract check (issue 29 §2): two commands part at the first
    level whose objective differs by more than 1e-6 relative (else the last); a word of the
    default's certificate explains them only on a level at or above that one."""
    from compare.backend_bench import explanation, parting_level

    ref = [0.0, 2.0, 5.0, 10.0]
    same = [0.0, 2.0, 5.0, 10.0 + 1e-9]
    assert parting_level(_rows(same), _rows(ref)) == 3  # no objective differs: the last
    assert parting_level(_rows([0.0, 2.0, 5.01, 9.0]), _rows(ref)) == 2
    other = _rows([0.0, 2.0, 5.01, 9.0])
    assert explanation(_rows(ref, {1: "weakly active rows"}), other) == (
        "level 1 (task1): weakly active rows"
    )
    assert explanation(_rows(ref, {3: "weakly active rows"}), other) == ""  # below: no
    assert explanation(_rows(ref), other) == ""
