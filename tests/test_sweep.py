"""``crosswbc sweep``: sweep files, their runs on Dask (a LocalCluster, and a scheduler and
workers started as separate processes), Parquet rows, resume, failures and the report.

One small sweep (8 runs of 0.1 s of simulated time) is run on a LocalCluster of 2 workers
shared by the module's tests; starting a cluster and its workers costs seconds.
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import time
import tomllib
from dataclasses import replace
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from compare.cli import main
from compare.sweep import ROWS, load_sweep, run_sweep
from compare.sweep import table as sweep_table
from compare.sweep.run import comparable, run_one
from compare.sweep.spec import draw_generator, library_sweeps
from scenarios.errors import ScenarioError
from scenarios.toml_writer import dumps

from . import sweep_runners

ROOT = Path(__file__).resolve().parents[1]
SMALL = """
name = "small"
description = "a small test sweep"
base = "balance_sine"
duration = 0.1
controllers = ["analytic", "hqp"]
seeds = 2
worst = 1
render = false
batch = 3

[axes]
"tasks.balance.kp" = [200.0, 400.0]

[random]
"noise.joints" = 0.005
"push.magnitude" = { uniform = [5.0, 20.0] }
"push.direction" = { uniform = [0.0, 360.0] }
"push.start" = { uniform = [0.02, 0.05] }
"push.duration" = 0.03
"push.body" = "torso_link"
"""


def _sweep(tmp_path: Path, text: str = SMALL, name: str = "small.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# -- sweep files (no cluster) ---------------------------------------------------------------
def test_small_sweep_expands_to_validated_runs(tmp_path):
    sweep = load_sweep(_sweep(tmp_path))
    runs = sweep.runs()
    assert len(runs) == 8
    assert len({r.run_id for r in runs}) == 8
    assert {(r.controller, r.combo["tasks.balance.kp"], r.seed) for r in runs} == {
        (c, kp, s) for c in ("analytic", "hqp") for kp in (200.0, 400.0) for s in (0, 1)
    }
    first = runs[0]
    table = tomllib.loads(first.scenario_toml)
    assert table["tasks"][0]["kp"] == first.combo["tasks.balance.kp"]
    (push,) = table["pushes"]
    magnitude = sum(f * f for f in push["force"]) ** 0.5
    assert magnitude == pytest.approx(first.drawn["push.magnitude"]) and push["duration"] == 0.03
    assert set(table["initial_pose"]["joints"]) and first.scenario_sha256
    # Common random numbers: the same seed draws the same values on every other axis.
    same_seed = [r for r in runs if r.seed == first.seed]
    assert all(r.drawn == first.drawn for r in same_seed)
    assert all(r.scenario_toml.count("initial_pose") == 1 for r in runs)
    assert runs[0].drawn != next(r for r in runs if r.seed != first.seed).drawn
    # The same file expands to the same runs.
    again = load_sweep(_sweep(tmp_path)).runs()
    assert [r.run_id for r in again] == [r.run_id for r in runs]
    assert [r.scenario_toml for r in again] == [r.scenario_toml for r in runs]


def test_samples_draw_distinct_combinations_reproducibly(tmp_path):
    text = SMALL.replace("seeds = 2", "seeds = 5\nsamples = 6\nseed = 3")
    runs = load_sweep(_sweep(tmp_path, text)).runs()
    assert len(runs) == 6 and len({r.run_id for r in runs}) == 6
    assert [r.run_id for r in load_sweep(_sweep(tmp_path, text)).runs()] == [r.run_id for r in runs]
    other = load_sweep(_sweep(tmp_path, text.replace("seed = 3", "seed = 4"))).runs()
    assert [r.run_id for r in other] != [r.run_id for r in runs]
    with pytest.raises(ScenarioError, match="samples"):
        load_sweep(_sweep(tmp_path, SMALL.replace("seeds = 2", "samples = 99")))


def test_draws_depend_on_seed_and_key_only():
    a = draw_generator(3, "push.start").uniform()
    assert a == draw_generator(3, "push.start").uniform()
    assert a != draw_generator(4, "push.start").uniform()
    assert a != draw_generator(3, "push.magnitude").uniform()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        # A value the scenario parser refuses: its error, under the run's name.
        (
            ('"tasks.balance.kp" = [200.0, 400.0]', '"tasks.balance.kp" = [200.0, -1.0]'),
            r"small\.toml: run \d+ \(.*\): key 'tasks\[0\]\.kp'",
        ),
        # A task that does not exist: the closest names.
        (
            ('"tasks.balance.kp"', '"tasks.balanse.kp"'),
            r"key 'tasks\.balanse'.*valid names: balance, posture",
        ),
        # A key the scenario does not know.
        (
            ('"tasks.balance.kp"', '"tasks.balance.kpp"'),
            r"key 'tasks\[0\]\.kpp'.*did you mean 'kp'",
        ),
        (("seeds = 2", "seeds = 0"), r"key 'seeds'"),
        (('base = "balance_sine"', 'base = "balance_sin"'), r"key 'base'.*balance_sine"),
        (('"push.body" = "torso_link"', '"push.body" = "torso"'), r"pushes\[0\]\.body.*torso_link"),
        (('"push.start"', '"push.stat"'), r"key 'push\.stat'.*did you mean 'push\.start'"),
        (('controllers = ["analytic", "hqp"]', 'controllers = ["hpq"]'), r"'controllers'.*hqp"),
        (("batch = 3", "batch = 3\nbogus = 1"), r"key 'bogus'"),
        (("[random]", '[random]\n"world.friction" = { uniform = [1.0, 0.5] }'), r"hi >= lo"),
    ],
)
def test_bad_sweeps_fail_before_running_with_one_line(tmp_path, capsys, edit, message):
    path = _sweep(tmp_path, SMALL.replace(*edit))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert re.search(message, err), err
    assert not (tmp_path / "out").exists()  # nothing ran


def test_generated_scenarios_round_trip_as_toml():
    table = {
        "name": "x",
        "duration": 1.5,
        "world": {"friction": 0.5},
        "big": 1e20,
        "limits": [float("inf"), -float("inf")],
        "text": 'a "quoted" \\ one\nline',
        "odd key": True,
        "tasks": [{"name": "a", "trajectory": {"kind": "sine", "amplitude": [0.0, 1e-3]}}],
        "nested": [[1, 2], [3]],
    }
    assert tomllib.loads(dumps(table)) == table


def test_library_sweeps_expand_and_validate():
    assert set(library_sweeps()) == {
        "backends",
        "equivalence",
        "friction",
        "push_recovery",
        "viability",
    }
    from hqp import available_solvers

    for name in library_sweeps():
        sweep = load_sweep(name)
        runs = sweep.runs()
        assert runs and sweep.description, name
        if name == "backends":
            # Every backend on the states the default backend drives, compared with it.
            assert {r.solver for r in runs} == set(available_solvers())
            assert all(
                r.driver == "hqp:hidaqp" and r.evaluate == ("hqp:hidaqp", "hqp") for r in runs
            )
        if name == "viability":
            table = tomllib.loads(runs[0].scenario_toml)
            assert table["phases"] == [{"start": 0.0, "tasks": ["balance", "momentum"]}]


def test_importing_crosswbc_loads_no_dask_nor_pyarrow():
    code = (
        "import sys, compare.cli, compare.sweep, compare.harness, scenarios, hqp, analytic\n"
        "bad = [m for m in ('dask', 'distributed', 'pyarrow') if m in sys.modules]\n"
        "print(', '.join(bad))\n"
        "sys.exit(1 if bad else 0)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr


# -- on a LocalCluster of 2 workers ---------------------------------------------------------
@pytest.fixture(scope="module")
def cluster():
    from compare.sweep.engine import connect

    with connect(workers=2) as c:
        assert c.workers == 2
        yield c


@pytest.fixture(scope="module")
def first_sweep(cluster, tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    sweep = load_sweep(_sweep(folder))
    result = run_sweep(sweep, out=folder / "out", cluster=cluster)
    return sweep, folder / "out", result


def test_small_sweep_writes_rows_report_and_worst_runs(first_sweep):
    _, out, result = first_sweep
    assert result.run == 8 and result.skipped == 0 and not result.failed
    rows = sweep_table.read_rows(out / ROWS)
    assert len(rows) == 8 and all(r["status"] == "ok" for r in rows)
    # A file per batch of at most 3 rows (a batch waiting a minute is written shorter).
    parts = [len(pq.read_table(p)) for p in sweep_table.part_files(out / ROWS)]
    assert sum(parts) == 8 and max(parts) <= 3 and len(parts) >= 3
    for row in rows:
        assert row["steps"] == 50 and row["end"] == "completed"
        assert row["scenario_sha256"] and row["crosswbc_version"]
        assert {t["task"] for t in row["tasks"]} == {"balance", "posture"}
        assert row["max_torque_usage"] > 0 and row["solve_time_median_us"] > 0
        (pair,) = row["agreement"]
        assert pair["other"] == ("hqp" if row["controller"] == "analytic" else "analytic")
        assert pair["steps"] == 50 and pair["disagree"] == 0
        assert row["claims"] and row["claims_failed"] + row["claims_held"] > 0
        assert json.loads(row["combo"])["seed"] == row["seed"]
    html = result.report.read_text()
    assert "Against tasks.balance.kp" in html and "Δτ against active inequality rows" in html
    assert len(result.kept) == 1 and all(k.reproduced for k in result.kept)
    for kept in result.kept:
        folder = out / kept.folder
        assert {"report.html", "summary.json", "dump.npz", "scenario.toml"} <= {
            p.name for p in folder.iterdir()
        }
        assert f'href="{kept.folder}/report.html"' in html


def test_resume_skips_finished_runs_and_redoes_missing_ones(first_sweep, cluster):
    sweep, out, _ = first_sweep
    before = {r["run_id"]: comparable(r) for r in sweep_table.read_rows(out / ROWS)}
    with pytest.raises(Exception, match="--resume"):
        run_sweep(sweep, out=out, cluster=cluster)
    again = run_sweep(sweep, out=out, cluster=cluster, resume=True)
    assert again.run == 0 and again.skipped == 8
    # Lose a batch: --resume runs exactly its runs again, to the same rows (timings apart).
    lost = sweep_table.part_files(out / ROWS)[0]
    lost_ids = {
        r["run_id"] for r in __import__("pyarrow.parquet").parquet.read_table(lost).to_pylist()
    }
    lost.unlink()
    redo = run_sweep(sweep, out=out, cluster=cluster, resume=True)
    assert redo.run == len(lost_ids) and redo.skipped == 8 - len(lost_ids)
    after = {r["run_id"]: comparable(r) for r in sweep_table.read_rows(out / ROWS)}
    assert after == before


def test_a_failing_run_is_recorded_and_the_sweep_goes_on(cluster, tmp_path):
    sweep = replace(load_sweep(_sweep(tmp_path)), worst=0)
    specs = [s for s in sweep.runs() if abs(s.index - sweep_runners.FAILING_INDEX) <= 1]
    result = run_sweep(
        sweep, out=tmp_path / "out", cluster=cluster, specs=specs, runner=sweep_runners.failing
    )
    rows = {r["index"]: r for r in result.rows}
    assert len(rows) == 3
    (failed,) = result.failed
    assert failed["index"] == sweep_runners.FAILING_INDEX and failed["status"] == "error"
    assert "InjectedFailure: injected failure in run 3 (at sweep_runners.py" in failed["error"]
    assert all(r["status"] == "ok" for i, r in rows.items() if i != sweep_runners.FAILING_INDEX)
    assert "Runs that did not finish" in result.report.read_text()


def test_a_run_whose_worker_dies_is_retried_once_then_recorded(cluster, tmp_path):
    sweep = replace(load_sweep(_sweep(tmp_path)), worst=0)
    specs = [s for s in sweep.runs() if s.index in (sweep_runners.DYING_INDEX, 0)]
    result = run_sweep(
        sweep, out=tmp_path / "out", cluster=cluster, specs=specs, runner=sweep_runners.dying
    )
    rows = {r["index"]: r for r in result.rows}
    assert rows[0]["status"] == "ok"
    lost = rows[sweep_runners.DYING_INDEX]
    assert lost["status"] == "lost" and "KilledWorker" in lost["error"]
    cluster.client.wait_for_workers(2, timeout=120)  # the nanny restarts the dead workers


def test_cli_sweep_on_an_existing_scheduler(cluster, tmp_path, capsys):
    text = SMALL.replace("seeds = 2", "seeds = 1").replace("worst = 1", "worst = 0")
    path = _sweep(tmp_path, text.replace("[200.0, 400.0]", "[400.0]"))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--scheduler", cluster.address, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "small: 2 runs on 2 workers" in text and (out / "report.html").is_file()
    assert main(["sweep", str(path), "--scheduler", cluster.address, "--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert (
        main(["sweep", str(path), "--scheduler", cluster.address, "--out", str(out), "--resume"])
        == 0
    )
    assert "0 runs on 2 workers" in capsys.readouterr().out


# -- on a scheduler and workers started as separate processes -------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def external_scheduler(tmp_path_factory):
    """``dask scheduler`` and ``dask worker`` (2 processes of 1 thread) on localhost, as the
    README starts them; stopped at the end."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    bin_dir = Path(sys.executable).parent
    logs = tmp_path_factory.mktemp("dask")
    procs = [
        subprocess.Popen(
            [
                bin_dir / "dask",
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--no-dashboard",
            ],
            stdout=subprocess.DEVNULL,
            stderr=(logs / "scheduler.log").open("w"),
            env=env,
        )
    ]
    procs.append(
        subprocess.Popen(
            [
                bin_dir / "dask",
                "worker",
                address,
                "--nworkers",
                "2",
                "--nthreads",
                "1",
                "--no-dashboard",
            ],
            stdout=subprocess.DEVNULL,
            stderr=(logs / "worker.log").open("w"),
            env=env,
        )
    )
    try:
        from distributed import Client

        deadline = time.monotonic() + 120
        while True:
            try:
                with Client(address, timeout="2s") as client:
                    client.wait_for_workers(2, timeout=120)
                break
            except OSError:
                if time.monotonic() > deadline or any(p.poll() is not None for p in procs):
                    raise
                time.sleep(0.5)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def test_an_external_scheduler_gives_the_same_rows(first_sweep, external_scheduler, tmp_path):
    _, out, _ = first_sweep
    sweep = replace(load_sweep(_sweep(tmp_path)), worst=0)
    result = run_sweep(sweep, out=tmp_path / "out", scheduler=external_scheduler)
    assert result.workers == 2 and result.run == 8 and not result.failed
    local = sorted(
        (comparable(r) for r in sweep_table.read_rows(out / ROWS)), key=lambda r: r["run_id"]
    )
    remote = sorted((comparable(r) for r in result.rows), key=lambda r: r["run_id"])
    assert remote == local
    assert all(r["worker"].startswith("tcp://127.0.0.1:") for r in result.rows)


TALOS_BASE = """
name = "talos_balance"
robot = "talos"
duration = 1.0
[[contacts]]
frame = "left_sole_link"
[[contacts]]
frame = "right_sole_link"
[[tasks]]
name = "balance"
kind = "com"
axes = "xy"
kp = 200.0
[[tasks]]
name = "posture"
kind = "posture"
priority = 2
kp = 30.0
"""


def test_a_sweep_of_a_scenario_file_on_another_robot(tmp_path):
    """A base given by a path relative to the sweep file, on Talos: contacts by frame, a push
    on one of its bodies, joint noise over its own joints; one run through the harness."""
    (tmp_path / "bases").mkdir()
    (tmp_path / "bases" / "talos_balance.toml").write_text(TALOS_BASE)
    text = """
base = "bases/talos_balance.toml"
duration = 0.02
controllers = ["hqp"]
evaluate = ["analytic"]
[axes]
"contacts.left_sole_link.friction" = [0.3, 0.6]
"push.body" = "base_link"
"push.magnitude" = 30.0
"push.start" = 0.0
"push.duration" = 0.01
[random]
"noise.joints" = 0.01
"""
    runs = load_sweep(_sweep(tmp_path, text, "talos.toml")).runs()
    assert [r.combo["contacts.left_sole_link.friction"] for r in runs] == [0.3, 0.6]
    table = tomllib.loads(runs[0].scenario_toml)
    assert table["contacts"][0]["friction"] == 0.3 and table["robot"] == "talos"
    assert set(table["initial_pose"]["joints"]) >= {"leg_left_1_joint", "arm_right_7_joint"}
    row = run_one(runs[1])
    assert row["status"] == "ok" and row["steps"] == 10 and row["end"] == "completed"
    assert row["agreement"][0]["other"] == "analytic"
    bad = text.replace("left_sole_link.friction", "left_sole.friction")
    with pytest.raises(ScenarioError, match=r"contacts\.left_sole'.*left_sole_link"):
        load_sweep(_sweep(tmp_path, bad, "talos.toml")).runs()


@pytest.fixture
def backend_run():
    """The first steps of one run of the library's ``backends`` sweep (quadprog against the
    default backend, on its states): the soles' CoP rows bind from the third step on."""
    (spec,) = [r for r in load_sweep("backends").runs() if r.solver == "quadprog" and r.seed == 0]
    return replace(spec, duration=0.03)


def _pair(row):
    (pair,) = row["agreement"]
    assert pair["other"] == "hqp:hidaqp"
    return pair


def test_the_backends_sweep_compares_binding_steps(backend_run):
    row = run_one(backend_run)
    pair = _pair(row)
    assert row["status"] == "ok" and row["steps"] == pair["steps"] == 15
    assert 0 < pair["binding"] < pair["steps"]
    # Binding steps are expected equal (both controllers solve the same hierarchy); a
    # degraded step is not (level 0 relaxed: the noisy pose settling on the floor).
    assert pair["expected_equal"] >= pair["steps"] - 1 > pair["steps"] - pair["binding"]
    assert pair["within"] == pair["within_binding"] + pair["steps"] - pair["binding"]
    assert pair["disagree"] == 0 and pair["within_binding"] == pair["binding"]
    assert row["solve_time_binding_median_us"] > 0
    assert sum(d["steps"] for d in row["dtau_by_active"] if d["active_rows"] > 0) == pair["binding"]


def test_a_backend_wrong_where_rows_bind_is_caught(backend_run, monkeypatch):
    """quadprog's τ, 1e-3 off (N·m) on the steps where an inequality row is active alone:
    every binding step disagrees, no other one."""
    from dataclasses import replace as changed

    from hqp import HQPController

    compute = HQPController.compute

    def wrong(self, state, stack):
        cmd = compute(self, state, stack)
        if self.solver == "quadprog" and cmd.active:
            return changed(cmd, tau=cmd.tau + 1e-3)
        return cmd

    monkeypatch.setattr(HQPController, "compute", wrong)
    pair = _pair(run_one(backend_run))
    assert pair["binding"] > 0 and pair["within_binding"] == 0
    assert pair["disagree"] >= pair["binding"] - (pair["steps"] - pair["expected_equal"])
    assert pair["within"] == pair["steps"] - pair["binding"]
    assert pair["max_dtau_binding"] > 10 * backend_run.load().tolerance


def test_backends_of_one_controller_pose_the_same_problem():
    from compare.metrics import same_problem
    from scenarios.toml_reader import load_scenario

    robust = load_scenario("balance_sine")
    assert robust.hierarchy == "robust"
    assert same_problem(robust, "hqp", "hqp:quadprog")
    assert same_problem(robust, "hqp:robust:osqp", "hqp:hidaqp")
    assert same_problem(robust, "hqp:strict:daqp", "hqp:strict")
    assert not same_problem(robust, "hqp", "hqp:strict:quadprog")
    assert not same_problem(robust, "analytic", "analytic")  # no backend to differ in
    assert not same_problem(robust, "analytic", "hqp")


def _row(index: int, **fields):
    base = {
        "run_id": f"r{index}",
        "index": index,
        "controller": "hqp",
        "solver": None,
        "combo": json.dumps({"controller": "hqp", "world.friction": 0.5, "seed": index}),
        "status": "ok",
        "fell": False,
        "fall_meant": False,
        "fall_time": None,
        "claims_failed": 0,
        "agreement": [],
        "tasks": [{"task": "balance", "rms_error": 1.0}],
    }
    return {**base, **fields}


def test_worst_runs_rank_undeclared_falls_then_claims_disagreement_and_errors():
    from compare.sweep import aggregate

    rows = [
        _row(0),
        _row(1, tasks=[{"task": "balance", "rms_error": 5.0}]),
        _row(2, fell=True, fall_meant=True, fall_time=0.5),
        _row(3, fell=True, fall_time=0.9),
        _row(4, fell=True, fall_time=0.4),
        _row(5, claims_failed=2),
        _row(6, agreement=[{"expected_equal": 9, "agree": 6, "disagree": 3}]),
        _row(7, status="error"),
    ]
    assert [r["index"] for r in aggregate.worst(rows, 6)] == [4, 3, 5, 6, 1, 0]
    assert aggregate.axes(rows) == {}  # one friction, seeds are repetitions
    rows[0]["combo"] = json.dumps({"controller": "hqp", "world.friction": 0.2, "seed": 0})
    assert aggregate.axes(rows) == {"world.friction": [0.2, 0.5]}
    assert aggregate.fall_rate(rows) == pytest.approx(3 / 7)
    from compare.sweep.report import pair_tables

    for i, row in enumerate(rows):
        row["combo"] = json.dumps({"a": i % 2, "b": i // 4, "controller": "hqp", "seed": 0})
    (table,) = pair_tables(rows, aggregate.axes(rows))
    assert table["header"][1:] == ["0", "1"]
    # (a, b) = (1, 1) holds runs 5 and 7, and 7 raised: one finished run, which stood.
    assert table["rows"] == [["0", "1/2 (50%)", "1/2 (50%)"], ["1", "1/2 (50%)", "0/1 (0%)"]]


def test_rows_on_disk_keep_the_latest_row_of_a_run(tmp_path):
    first, second = sweep_table.BatchWriter(tmp_path), sweep_table.BatchWriter(tmp_path)
    first.write([_row(0, status="lost", error="KilledWorker"), _row(1)])
    assert sweep_table.finished(sweep_table.read_rows(tmp_path)) == {"r1"}  # lost: redone
    second.write([_row(0)])
    rows = sweep_table.read_rows(tmp_path)
    assert [(r["run_id"], r["status"]) for r in rows] == [("r0", "ok"), ("r1", "ok")]
    assert not list(tmp_path.glob("*.tmp"))
