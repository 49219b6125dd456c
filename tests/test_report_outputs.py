"""What the reports say about a comparison (issue 29 §4): which solver ran with which
settings, two backends in one compare, events on every time plot, readable plots, and
targets in the keyframes."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from compare import plots
from compare.cli import main
from compare.controllers import (
    ControllerSpec,
    check_solver,
    controller_names,
    parse_controller,
    parse_controllers,
)
from compare.harness import compare_runs
from compare.keyframes import keyframes, markers, targets
from compare.outputs import summarize
from compare.report import write_report
from compare.timeline import events
from scenarios.errors import CrossWBCError, UnknownNameError
from scenarios.tasks import Task
from scenarios.toml_reader import load_scenario

# A short G1 scenario with every kind of event: a push (4–12 ms), a phase that drops the hand
# task (16 ms), a COM task on x, y and z.
PROBE = """
name = "events_probe"
description = "a push, then a phase that drops the hand task"
duration = 0.03

[[contacts]]
frame = "left_ankle_roll_link"

[[contacts]]
frame = "right_ankle_roll_link"

[[tasks]]
name = "cog"
kind = "com"
axes = "xyz"
kp = 400.0

[[tasks]]
name = "hand"
kind = "position"
frame = "right_rubber_hand"
priority = 2
target = { relative = [0.1, -0.05, 0.0] }

[[tasks]]
name = "posture"
kind = "posture"
priority = 3
pose = "stand"

[[phases]]
start = 0.0

[[phases]]
start = 0.016
tasks = ["cog", "posture"]

[[pushes]]
body = "torso_link"
start = 0.004
duration = 0.008
force = [20.0, 0.0, 0.0]
"""
SPECS = ["analytic", "hqp:quadprog", "hqp"]


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    path = tmp_path_factory.mktemp("probe") / "events_probe.toml"
    path.write_text(PROBE)
    scenario = load_scenario(path)
    runs = compare_runs(scenario, controllers=SPECS, mode="closed", solver="osqp")
    return scenario, runs, summarize(runs, SPECS)


# -- the controller spec grammar -----------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "spec"),
    [
        ("hqp", ControllerSpec("hqp")),
        ("hqp:strict", ControllerSpec("hqp", "strict")),
        ("hqp:quadprog", ControllerSpec("hqp", None, "quadprog")),
        ("hqp:strict:quadprog", ControllerSpec("hqp", "strict", "quadprog")),
        ("hqp:qpsolvers:proxqp", ControllerSpec("hqp", None, "qpsolvers:proxqp")),
        ("hqp:robust:qpsolvers:proxqp", ControllerSpec("hqp", "robust", "qpsolvers:proxqp")),
        (" analytic ", ControllerSpec("analytic")),
    ],
)
def test_a_spec_names_hierarchy_and_backend(text, spec):
    assert parse_controller(text) == spec
    assert str(spec) == text.strip()  # the canonical form is what runs and reports are keyed by


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("hqp:quadprg", ["unknown variant of hqp 'quadprg'", "Did you mean 'quadprog'?"]),
        ("hqp:stric", ["Did you mean 'strict'?", "hqp[:HIERARCHY][:SOLVER]"]),
        ("hqp:strict:osqq", ["unknown QP solver 'osqq'", "Did you mean 'osqp'?"]),
        ("hqp:quadprog:strict", ["The hierarchy comes first: hqp:strict:quadprog"]),
        ("hqp:strict:", ["unknown QP solver ''"]),
        ("analytic:quadprog", ["controller 'analytic' takes no variant"]),
        ("mpc", ["unknown controller 'mpc'", "analytic, hqp, placo"]),
    ],
)
def test_a_bad_spec_says_what_it_meant(text, words):
    with pytest.raises(CrossWBCError) as err:
        parse_controller(text)
    assert "\n" not in str(err.value)
    for word in words:
        assert word in str(err.value), (word, str(err.value))


def test_two_backends_of_one_controller_are_two_specs():
    assert parse_controllers("hqp:quadprog,hqp") == ["hqp:quadprog", "hqp"]
    with pytest.raises(CrossWBCError, match="listed twice"):
        parse_controllers("hqp:strict:osqp,hqp:strict:osqp")
    # --solver is the backend of the specs that name none; with none left it would be ignored.
    check_solver("osqp", ["hqp:quadprog", "hqp"])
    with pytest.raises(CrossWBCError, match="names its own solver"):
        check_solver("osqp", ["hqp:quadprog", "analytic"])
    with pytest.raises(UnknownNameError, match="Did you mean 'osqp'"):
        check_solver("osqq", ["hqp"])
    assert {"hqp:strict", "hqp:robust"} <= set(controller_names())


def test_a_misspelt_solver_flag_is_one_line_with_did_you_mean(capsys):
    for argv in (
        ["compare", "--solver", "quadprg"],
        ["run", "reach_gaze", "--controller", "hqp", "--solver", "osqq"],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "Did you mean" in err, err


def test_list_shows_the_spec_grammar(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "hqp[:HIERARCHY][:SOLVER]" in out and "hqp:strict:quadprog" in out
    assert "HIERARCHY: robust, strict" in out


# -- the solver in every output --------------------------------------------------------------------
def test_each_spec_records_its_solver_and_settings(probe, tmp_path):
    scenario, runs, summary = probe
    c = summary["controllers"]
    assert c["analytic"]["solver"] is None and "closed form" in c["analytic"]["method"]
    assert c["analytic"]["settings"]["cond_cutoff"] == scenario.cond_cutoff
    assert c["hqp:quadprog"]["solver"] == "quadprog"  # the spec's own backend
    assert c["hqp"]["solver"] == "osqp"  # --solver, for the spec that names none
    assert c["hqp"]["solver_settings"]["eps_abs"] == pytest.approx(1e-9)
    assert c["hqp"]["settings"]["hierarchy"] == "robust"
    assert "cascade" in c["hqp"]["method"]
    # Each spec keeps its own track: the two hqp runs are different runs.
    assert [r.driver for r in runs] == SPECS
    assert set(runs[1].tracks) == set(SPECS)
    html, md = write_report(runs, summary, tmp_path, render=False)
    text = md.read_text()
    assert "Solvers and settings" in text
    for name, solver in (("hqp:quadprog", "quadprog"), ("hqp", "osqp")):
        assert f"| {name} | {solver} |" in text
    assert "none (closed form)" in text and "eps_abs=1e-09" in text
    assert "osqp" in html.read_text() and "quadprog" in html.read_text()


def test_summary_changes_with_the_solver(probe, tmp_path):
    """The issue: summary.json was identical for --solver osqp and hidaqp."""
    scenario, _, _ = probe
    default = compare_runs(scenario.with_duration(0.004), controllers=["hqp"])
    osqp = compare_runs(scenario.with_duration(0.004), controllers=["hqp"], solver="osqp")
    a, b = summarize(default, ["hqp"]), summarize(osqp, ["hqp"])
    assert a["controllers"]["hqp"]["solver"] == "hidaqp"
    assert b["controllers"]["hqp"]["solver"] == "osqp"
    assert a["controllers"]["hqp"]["solver_settings"] != b["controllers"]["hqp"]["solver_settings"]


def test_a_completed_run_ends_at_its_duration(probe, tmp_path):
    scenario, _, summary = probe
    for entry in summary["runs"]:
        assert entry["end"] == "completed"
        assert entry["end_time"] == pytest.approx(scenario.duration)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(summary))
    assert all(r["end_time"] is not None for r in json.loads(path.read_text())["runs"])


# -- events and time axes ------------------------------------------------------------------------
def test_events_are_the_pushes_phases_and_early_ends(probe):
    _, runs, summary = probe
    found = events(runs)
    assert [(e.kind, e.tag) for e in found] == [("push", "push"), ("phase", "phase 2")]
    push, phase = found
    assert (push.start, push.end) == (0.004, pytest.approx(0.012))
    assert "20 N on torso_link" in push.detail
    assert phase.start == 0.016 and phase.detail == "−hand"
    assert [e["tag"] for e in summary["events"]] == ["push", "phase 2"]
    fell = dataclasses.replace(runs[1], end="fell", end_time=0.02, end_message="tilt 50 deg")
    (end,) = [e for e in events([runs[0], fell]) if e.kind == "end"]
    assert (end.tag, end.start, end.detail) == ("hqp:quadprog fell", 0.02, "tilt 50 deg")


def _figures(monkeypatch, make) -> list:
    figures = []
    monkeypatch.setattr(plots, "_png", lambda fig: figures.append(fig) or b"")
    make()
    return figures


def _time_axes(figures) -> list:
    return [ax for fig in figures for ax in fig.axes if ax.get_xlabel() == "t [s]"]


def test_every_time_plot_marks_the_events_on_the_whole_axis(probe, monkeypatch):
    scenario, runs, _ = probe
    from compare.metrics import pair_verdict

    verdicts = [(r.driver, pair_verdict(r, "analytic", "hqp", tolerance=1e-6)) for r in runs]
    figures = _figures(
        monkeypatch,
        lambda: (
            plots.task_tracking(runs),
            plots.differences(verdicts, runs),
            plots.conditioning(runs, scenario.cond_cutoff),
            plots.level_residuals(runs),
            plots.contacts(runs),
            plots.limits(runs),
            plots.solve_times(runs),
        ),
    )
    assert len(figures) == 7
    for fig in figures:
        for ax in fig.axes:
            if "CoP" in ax.get_title():
                continue  # a sole, not a time axis
            assert ax.get_xlim() == pytest.approx((0.0, scenario.duration)), ax.get_title()
            lines = [ln for ln in ax.get_lines() if list(ln.get_xdata()) == [0.016, 0.016]]
            assert lines, f"no phase line on {ax.get_title() or ax.get_label()}"
            bands = [p for p in ax.patches if p.get_x() == pytest.approx(0.004)]
            assert bands, f"no push band on {ax.get_title() or ax.get_label()}"
    assert len(_time_axes(figures)) >= 10


def test_a_dropped_task_keeps_the_run_axis_and_shows_where_it_is_inactive(probe, monkeypatch):
    scenario, runs, _ = probe
    (fig,) = _figures(monkeypatch, lambda: plots.task_tracking(runs))
    hand = [ax for ax in fig.axes if ax.get_label().startswith("hand:")]
    assert len(hand) == 4  # x, y, z and the error norm
    for ax in hand:
        assert ax.get_xlim() == pytest.approx((0.0, scenario.duration))
        texts = [t.get_text() for t in ax.texts]
        assert "inactive" in texts, ax.get_label()
        assert [p for p in ax.patches if p.get_x() == pytest.approx(0.016)], ax.get_label()


def test_com_coordinates_get_an_axis_each(probe, monkeypatch):
    _, runs, _ = probe
    (fig,) = _figures(monkeypatch, lambda: plots.task_tracking(runs))
    cog = [ax for ax in fig.axes if ax.get_label() == "cog:value"]
    assert [ax.get_ylabel() for ax in cog] == ["x [m]", "y [m]", "z [m]"]
    # Each axis spans its own coordinate: x's range is millimetres, not z's 0.67 m.
    x, z = np.asarray(runs[0].task_x["cog"])[:, 0], np.asarray(runs[0].task_x["cog"])[:, 2]
    low, high = cog[0].get_ylim()
    assert high - low < 0.1 * abs(z).max() and low <= x.min() and x.max() <= high


def test_clipped_usage_says_so_on_the_plot(probe, monkeypatch):
    _, runs, _ = probe
    run = runs[0]
    frame = "left_ankle_roll_link"
    # MuJoCo's measured wrench far outside the cone: |f_t| = 50 |f_n| (usage 50).
    run.wrench_measured[frame] = [np.array([500.0, 0, 10.0, 0, 0, 0]) for _ in run.t]
    try:
        (fig,) = _figures(monkeypatch, lambda: plots.contacts([run]))
    finally:
        del run.wrench_measured[frame]
    usage = next(ax for ax in fig.axes if ax.get_title().startswith(frame + ": friction"))
    assert "clipped at 3" in usage.get_ylabel()
    assert any("beyond 3" in t.get_text() for t in usage.get_legend().texts)
    assert usage.get_ylim()[1] == pytest.approx(3.15)


def test_level_labels_name_whole_tasks():
    names = ["elbow_limit", "joint_limits", "contact:left_ankle_roll_link", "contact:right"]
    label = plots.level_label(0, names)
    assert label == "p0: elbow_limit, joint_limits +2 more"
    assert plots.level_label(1, ["balance", "torso"]) == "p1: balance, torso"
    long = plots.level_label(2, ["a_very_long_task_name_beyond_the_legend_width_of_the_plot"])
    assert long.endswith("plot")  # a single name is never cut


def test_conditioning_legend_is_whole_and_inside_the_image(probe, monkeypatch):
    scenario, runs, _ = probe
    (fig,) = _figures(monkeypatch, lambda: plots.conditioning(runs, scenario.cond_cutoff))
    track = runs[0].tracks["hqp"]
    expected = {plots.level_label(lv.priority, lv.tasks) for lv in track.levels[0]}
    ax = next(ax for ax in fig.axes if "hqp" in ax.get_title() and ":" not in ax.get_title())
    shown = {t.get_text().split(" (rank 0")[0] for t in ax.get_legend().texts}
    assert expected <= shown
    # The saved image (the canvas) holds the legend beside the axes.
    fig.canvas.draw()
    legend = ax.get_legend().get_window_extent()
    assert fig.bbox.x0 <= legend.x0 and legend.x1 <= fig.bbox.x1


# -- keyframes ---------------------------------------------------------------------------------
def test_keyframes_draw_the_goals(probe):
    scenario, runs, _ = probe
    run = runs[0]
    robot = run.robot
    pool = {t.name: t for t in scenario.build_stack(robot).pool if isinstance(t, Task)}
    marked = targets(run, pool)
    assert [t.task for t in marked] == ["cog", "hand"]  # postures have no point to draw
    from scenarios.kinematics import Kinematics

    kin = Kinematics(robot)
    first = markers(run, 0, marked, pool, kin)
    np.testing.assert_allclose(first[-1].position, run.task_x_des["hand"][0][:3])
    np.testing.assert_allclose(first[-1].source, run.task_x["hand"][0][:3], atol=1e-12)
    last = markers(run, run.steps - 1, marked, pool, kin)
    assert len(last) == len(first) - 1  # the hand task is dropped by then: no goal
    from compare.render import FrameRenderer

    sim = scenario.make_simulator(robot)
    renderer = FrameRenderer(sim.model, width=160, height=120)
    try:
        bare = renderer.render(run.qpos[0], mocap_pos=list(run.mocap[0]))
        drawn = renderer.render(run.qpos[0], mocap_pos=list(run.mocap[0]), markers=first)
    finally:
        renderer.close()
    assert (np.abs(bare.astype(int) - drawn.astype(int)).sum(axis=2) > 30).sum() > 20
    frames, shown = keyframes(runs[:1], width=80, height=60)
    assert len(frames["analytic"]) == 3 and [t.task for t in shown] == ["cog", "hand"]


# -- names as given ------------------------------------------------------------------------------
def test_run_prints_the_scenario_name_as_written(tmp_path, capsys):
    path = tmp_path / "my_reach.toml"
    path.write_text(PROBE.replace('name = "events_probe"', 'name = "my_reach"'))
    assert main(["run", str(path), "--duration", "0.004"]) == 0
    assert capsys.readouterr().out.startswith("my_reach with analytic: completed")


@pytest.mark.parametrize("robot", ["g1", "talos"])
def test_the_camera_frames_robots_of_any_height(tmp_path, robot):
    """Keyframes, `crosswbc show` and videos frame the robot by its standing base height:
    Talos (base at 1.02 m) was cut at the head by the camera set for G1 (0.76 m)."""
    from compare.render import FrameRenderer

    feet = {"g1": "left_ankle_roll_link", "talos": "left_sole_link"}[robot]
    path = tmp_path / f"{robot}.toml"
    path.write_text(
        f'name = "stand"\nrobot = "{robot}"\nduration = 0.01\n[[contacts]]\nframe = "{feet}"\n'
        '[[tasks]]\nname = "cog"\nkind = "com"\n'
    )
    scenario = load_scenario(path)
    sim = scenario.make_simulator(scenario.load_robot())
    renderer = FrameRenderer(sim.model, width=160, height=120, base_height=sim.data.qpos[2])
    try:
        image = renderer.render(sim.data.qpos)
    finally:
        renderer.close()
    assert image[:3].max() < 30, "the robot reaches the top of the frame"
    assert image[20:100].max() > 150  # and it is in the picture
