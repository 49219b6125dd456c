"""The harness: equivalence of the two controllers on shared states, and its outputs."""

from __future__ import annotations

import importlib.resources
import json
import re
from pathlib import Path

import numpy as np
import pytest

from compare.cli import main
from compare.harness import compare_runs
from compare.metrics import contact_series, pair_verdict
from compare.outputs import dump_arrays, summarize
from compare.report import write_report
from scenarios.command import row_family
from scenarios.toml_reader import load_scenario

from .test_scenarios import MINIMAL

CONTROLLERS = ["analytic", "hqp"]


def _lockstep(name: str, duration: float, reference: str = "analytic"):
    scenario = load_scenario(name, duration=duration)
    runs = compare_runs(scenario, controllers=CONTROLLERS, mode="lockstep", reference=reference)
    return runs, summarize(runs, CONTROLLERS)


@pytest.mark.parametrize(
    ("name", "duration"),
    [("balance_sine", 0.3), ("com_height", 0.3), ("reach_gaze", 0.3), ("single_support", 0.3)],
)
def test_expected_equal_steps_agree(name, duration):
    runs, summary = _lockstep(name, duration)
    pair = summary["pairs"][0]
    assert runs[0].end == "completed", runs[0].end_message
    assert pair["steps_compared"] == runs[0].steps
    # Not vacuous: most steps of these scenarios have no active inequality.
    assert pair["expected_equal_steps"] >= 0.5 * pair["steps_compared"], pair["reasons"]
    assert pair["disagree"] == 0, (pair["max_dtau_expected_equal"], pair["max_dqdd_expected_equal"])
    assert pair["max_dtau_expected_equal"] <= 1e-6
    assert pair["max_dqdd_expected_equal"] <= 1e-6
    _assert_same_statuses(runs[0])


def _assert_same_statuses(run) -> None:
    """On the steps expected equal both controllers run one law: every task level has the
    same status, the same flag and the same κ (to rounding: κ²·ε relative)."""
    verdict = pair_verdict(run, *CONTROLLERS, tolerance=run.scenario.tolerance)
    analytic, hqp = (run.tracks[name].levels for name in CONTROLLERS)
    compared = 0
    for k in np.flatnonzero(verdict.expected_equal):
        a = {lv.priority: lv for lv in analytic[k] if lv.priority}
        b = {lv.priority: lv for lv in hqp[k] if lv.priority and not lv.regularization}
        assert set(a) == set(b), k
        for p, la in a.items():
            lb = b[p]
            assert (la.status, la.feasible, la.rank) == (lb.status, lb.feasible, lb.rank), (k, p)
            if np.isfinite(la.cond_Lambda_inv):
                kappa = max(la.cond_Lambda_inv, 1.0)
                assert abs(la.cond_Lambda_inv - lb.cond_Lambda_inv) <= (
                    1e4 * np.finfo(float).eps * kappa**3
                ), (k, p, la.cond_Lambda_inv, lb.cond_Lambda_inv)
            compared += 1
    assert compared >= len(analytic)  # at least one level per step on most steps


def test_low_friction_differs_because_of_the_cone():
    """mu = 0.2 and a fast torso twist: the analytic soles are asked for more yaw moment than
    friction gives; the QP's wrenches stay inside the cones, and the steps are not expected
    equal because of the cone's rows."""
    runs, summary = _lockstep("low_friction", 0.8, reference="hqp")
    pair = summary["pairs"][0]
    assert pair["expected_equal_steps"] < pair["steps_compared"]
    assert any("friction" in r for r in pair["reasons"]), pair["reasons"]
    assert pair["disagree"] == 0
    run = runs[0]
    assert all(f is None for f in run.tracks["hqp"].failure)
    analytic = contact_series(run, "analytic")
    hqp = contact_series(run, "hqp")
    assert max(c.torsion_predicted.max() for c in analytic) > 1.0  # outside the yaw range
    assert max(c.torsion_predicted.max() for c in hqp) <= 1.0
    assert max(c.usage_predicted.max() for c in hqp) <= 1.0 + 1e-6


def test_low_friction_motion_is_expected_equal_at_mu_one(tmp_path):
    """The same twist on a mu = 1 floor: no row binds, and both controllers agree on every
    step (the difference above is the cone's alone)."""
    text = (importlib.resources.files("scenarios.library") / "low_friction.toml").read_text()
    path = tmp_path / "twist.toml"
    path.write_text(text.replace("friction = 0.2", "friction = 1.0"))
    scenario = load_scenario(path, duration=0.8)
    runs = compare_runs(scenario, controllers=CONTROLLERS, mode="lockstep", reference="hqp")
    pair = summarize(runs, CONTROLLERS)["pairs"][0]
    assert pair["expected_equal_steps"] == pair["steps_compared"], pair["reasons"]
    assert pair["disagree"] == 0


def test_outputs_hold_the_documented_keys(tmp_path):
    out = tmp_path / "rep"
    code = main(
        [
            "compare",
            "reach_gaze",
            "--mode",
            "lockstep",
            "--duration",
            "0.06",
            "--json",
            str(tmp_path / "s.json"),
            "--dump",
            str(tmp_path / "d.npz"),
            "--out",
            str(out),
        ]
    )
    assert code == 0
    summary = json.loads((tmp_path / "s.json").read_text())
    for name in CONTROLLERS:
        c = summary["controllers"][name]
        for key in (
            "tasks",
            "max_friction_usage_predicted",
            "max_torsion_usage_predicted",
            "max_torsion_usage_measured",
            "max_torque_usage",
            "joint_limit_violations",
            "fall_time",
            "fall_meant",
            "blocked_levels",
            "solve_time_us",
        ):
            assert key in c
        assert c["blocked_levels"] == {}  # nothing binds while reaching
        assert set(c["solve_time_us"]) == {"median", "p90", "max"}
        assert {"rms_error", "max_error"} <= set(c["tasks"]["right_hand"])
    pair = summary["pairs"][0]
    for key in (
        "steps_compared",
        "expected_equal_steps",
        "agree",
        "disagree",
        "max_dtau_expected_equal",
        "max_dqdd_expected_equal",
        "reasons",
    ):
        assert key in pair
    data = np.load(tmp_path / "d.npz")
    d = "analytic"  # the lockstep reference (the first controller)
    T = len(data[f"{d}__t"])
    assert T == 30
    assert data[f"{d}__q"].shape == (T, 36) and data[f"{d}__v"].shape == (T, 35)
    for prefix in (d, f"{d}__shadow__hqp"):
        assert data[f"{prefix}__tau"].shape == (T, 29)
        assert data[f"{prefix}__qdd"].shape == (T, 35)
        assert data[f"{prefix}__wrench__left_ankle_roll_link"].shape == (T, 6)
        assert data[f"{prefix}__active"].shape == (T,)
        assert data[f"{prefix}__blocked"].shape == (T,)
    assert data[f"{d}__a_ref__right_hand"].shape == (T, 6)
    assert data[f"{d}__a_ref__balance"].shape == (T, 2)
    assert data[f"{d}__a_ref__posture"].shape == (T, 29)
    assert data[f"{d}__expected_equal__analytic__hqp"].dtype == bool
    _assert_documented(data.files, summary)
    html = (out / "report.html").read_text()
    assert "data:image/png;base64" in html and "Verdict" in html
    assert (out / "summary.md").read_text().startswith("# reach_gaze")


def test_closed_mode_runs_each_controller_with_shadows():
    scenario = load_scenario("balance_sine", duration=0.04)
    runs = compare_runs(scenario, controllers=CONTROLLERS, mode="closed")
    assert [r.driver for r in runs] == CONTROLLERS
    for run in runs:
        assert set(run.tracks) == set(CONTROLLERS)
        assert run.steps == 20
    arrays = dump_arrays(runs, CONTROLLERS)
    assert arrays["hqp__q"].shape == (20, 36)
    # Each controller's own run under its own name: hqp's torque is the one it applied,
    # the torque of hqp evaluated on analytic's states is the shadow's.
    for run in runs:
        np.testing.assert_array_equal(arrays[f"{run.driver}__tau"], run.tracks[run.driver].tau)
    np.testing.assert_array_equal(arrays["analytic__shadow__hqp__tau"], runs[0].tracks["hqp"].tau)
    assert not np.array_equal(arrays["hqp__tau"], arrays["analytic__shadow__hqp__tau"])
    _assert_documented(arrays, None)


def _documented() -> set[str]:
    """The key patterns listed in docs/outputs.md (backticked, with D, C, A, B, F, K)."""
    text = (Path(__file__).resolve().parents[1] / "docs" / "outputs.md").read_text()
    return set(re.findall(r"`([A-Za-z_]+(?:__[A-Za-z_]+)*)`", text))


def _pattern(key: str) -> str:
    """A dump key with its names replaced by the placeholders of docs/outputs.md: the driver
    D, a controller C, a pair A__B, a contact frame F, a task K."""
    parts = key.split("__")
    if parts[0] not in CONTROLLERS:
        return key
    out = ["D"]
    rest = parts[1:]
    while rest:
        part = rest.pop(0)
        if part in ("wrench", "wrench_mujoco", "a_ref", "task_error"):
            out += [part, "F" if part.startswith("wrench") else "K"]
            rest = rest[1:]
        elif part == "expected_equal":
            out += [part, "A", "B"]
            rest = rest[2:]
        else:
            out.append("C" if part in CONTROLLERS else part)
    return "__".join(out)


def _assert_documented(keys, summary) -> None:
    """Every dump key and every summary key is in docs/outputs.md."""
    documented = _documented()
    for key in keys:
        assert _pattern(key) in documented, f"{key} ({_pattern(key)}) not in docs/outputs.md"
    if summary is None:
        return
    for key in summary:
        assert key in documented, f"summary key {key} is not in docs/outputs.md"
    for c in summary["controllers"].values():
        for key in c:
            assert key in documented, f"summary controllers.C.{key} is not in docs/outputs.md"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["compare", "nope"], "unknown scenario 'nope'"),
        (["compare", "reach_gaze", "--controllers", "analytic,mpc"], "unknown controller 'mpc'"),
        (["compare", "reach_gaze", "--solver", "gurobi", "--duration", "0.01"], "gurobi"),
        (["run", "reach_gaze", "--controller", "nope"], "valid controllers"),
        (["compare", "reach_gaze", "--solver", "", "--duration", "0.01"], "valid QP solvers"),
        (["compare", "--controllers", "placo:fast", "--duration", "0.01"], "takes no variant"),
        (["compare", "--controllers", "hqp:lexico", "--duration", "0.01"], "variants of hqp"),
    ],
)
def test_cli_bad_input_exits_2(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err


def test_cli_bad_file_names_key(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\nduration = "long"\n')
    assert main(["compare", str(path)]) == 2
    err = capsys.readouterr().err
    assert str(path) in err and "'duration'" in err


def test_placo_as_a_third_controller_is_never_expected_equal():
    scenario = load_scenario("reach_gaze", duration=0.04)
    names = ["analytic", "hqp", "placo"]
    runs = compare_runs(scenario, controllers=names, mode="lockstep", reference="analytic")
    summary = summarize(runs, names)
    assert set(summary["controllers"]) == set(names)
    pairs = {tuple(p["controllers"]): p for p in summary["pairs"]}
    assert pairs[("analytic", "hqp")]["disagree"] == 0
    for pair in (("analytic", "placo"), ("hqp", "placo")):
        assert pairs[pair]["expected_equal_steps"] == 0
        assert any("soft hierarchy" in r for r in pairs[pair]["reasons"])


# The minimal scenario (balance on the left sole) with the right sole, a hand task active in
# the middle phase only, and a posture.
PHASED = (
    MINIMAL
    + """
[[contacts]]
frame = "right_ankle_roll_link"

[[tasks]]
name = "hand"
kind = "position"
frame = "right_rubber_hand"
priority = 2
kp = 100.0
target = { relative = [0.0, 0.0, 0.05] }

[[tasks]]
name = "posture"
kind = "posture"
priority = 3
kp = 30.0

[[phases]]
start = 0.0
tasks = ["balance", "posture"]

[[phases]]
start = 0.3
tasks = ["balance", "hand", "posture"]

[[phases]]
start = 0.6
tasks = ["balance", "posture"]
"""
)


def test_phases_change_the_stack(tmp_path):
    """A task active in one phase only: absent from the commands outside it (NaN in the
    records), anchored when its phase starts, tracked while active; the controllers agree."""
    path = tmp_path / "phased.toml"
    path.write_text(PHASED)
    scenario = load_scenario(path)
    runs = compare_runs(scenario, controllers=CONTROLLERS, mode="lockstep", reference="hqp")
    run = runs[0]
    assert run.end == "completed", run.end_message
    t = np.asarray(run.t)
    inside = (t >= 0.3 - 1e-9) & (t < 0.6 - 1e-9)
    for name in CONTROLLERS:
        has_hand = np.array(
            [any("hand" in lv.tasks for lv in rows) for rows in run.tracks[name].levels]
        )
        np.testing.assert_array_equal(has_hand, inside)
    a_ref = np.asarray(run.a_ref["hand"])
    assert np.isnan(a_ref[~inside]).all() and np.isfinite(a_ref[inside]).all()
    error = np.linalg.norm(np.asarray(run.task_error["hand"])[inside], axis=1)
    assert error[0] == pytest.approx(0.05, abs=1e-3)  # anchored at the phase's start
    assert error[-1] < 0.5 * error[0]
    pair = summarize(runs, CONTROLLERS)["pairs"][0]
    assert pair["disagree"] == 0 and pair["expected_equal_steps"] > 0.9 * pair["steps_compared"]


def test_a_step_hook_sees_every_step_and_can_stop_the_run():
    """What the interactive viewer relies on: called after each simulation step."""
    from compare.harness import simulate

    seen = []
    run = simulate(
        load_scenario("reach_gaze", duration=0.1),
        driver="analytic",
        evaluate=["analytic"],
        mode="closed",
        step_hook=lambda sim: seen.append(sim.time) or len(seen) < 5,
    )
    assert run.end == "stopped" and run.steps == 5
    assert seen == pytest.approx([0.002 * (k + 1) for k in range(5)])


def test_degraded_steps_count_under_one_reason_whatever_the_amounts():
    from compare.harness import ControllerTrack
    from compare.metrics import _reasons

    track = ControllerTrack("hqp")
    for amount in ("12.3", "4.5e+02"):
        track.active.append(())
        track.levels.append([])
        track.failure.append(f"level 0 infeasible: relaxed knee:viability_upper by {amount}")
    assert (
        _reasons(track, 0)
        == _reasons(track, 1)
        == ["hqp degraded: level 0 infeasible: relaxed knee:viability_upper"]
    )


def test_a_run_is_a_function_of_its_scenario():
    """Twice the same closed runs (QPs active, warm starts, MuJoCo contacts): bit for bit the
    same states and torques."""
    scenario = load_scenario("torque_limited", duration=0.1)
    first, second = (compare_runs(scenario, controllers=CONTROLLERS) for _ in range(2))
    for a, b in zip(first, second, strict=True):
        assert a.steps == b.steps > 0
        np.testing.assert_array_equal(np.asarray(a.q), np.asarray(b.q))
        for name in CONTROLLERS:
            np.testing.assert_array_equal(
                np.asarray(a.tracks[name].tau), np.asarray(b.tracks[name].tau)
            )


def test_usage_is_over_loaded_steps_and_the_json_has_no_inf(tmp_path):
    """A contact lifted by a phase carries no wrench: its friction and torsion usage are
    undefined there (NaN), not infinite, and summary.json holds numbers or null only."""
    text = MINIMAL + (
        '\n[[contacts]]\nframe = "right_ankle_roll_link"\n'
        '\n[[phases]]\nstart = 0.02\ncontacts = ["left_ankle_roll_link"]\n'
    )
    path = tmp_path / "lift.toml"
    path.write_text(text)
    scenario = load_scenario(path, duration=0.05)
    runs = compare_runs(scenario, controllers=CONTROLLERS, mode="lockstep")
    series = {c.frame: c for c in contact_series(runs[0], "analytic")}
    lifted = series["right_ankle_roll_link"]
    t = np.asarray(runs[0].t)
    assert np.isnan(lifted.usage_predicted[t >= 0.021]).all()
    assert np.isnan(lifted.torsion_predicted[t >= 0.021]).all()
    assert np.isfinite(lifted.usage_predicted[t < 0.02]).all()
    summary = summarize(runs, CONTROLLERS)
    c = summary["controllers"]["analytic"]
    assert c["max_friction_usage_predicted"] is not None
    assert np.isfinite(c["max_friction_usage_predicted"])
    from compare.outputs import write_json

    write_json(summary, tmp_path / "s.json")
    raw = (tmp_path / "s.json").read_text()
    assert "Infinity" not in raw and "NaN" not in raw and '"inf"' not in raw
    json.loads(raw)


@pytest.mark.parametrize(
    ("row", "family"),
    [
        ("left_ankle_roll_link:cop_x_min", "cop_x"),
        ("right_wrist_yaw_joint:tau_max", "tau"),
        ("left_ankle_roll_link:friction[3]", "friction"),
        ("left_ankle_roll_link:friction_yaw_max[2]", "friction_yaw"),
        ("left_ankle_roll_link:normal", "normal"),
        ("left_knee_joint:viability_upper", "viability"),
    ],
)
def test_row_family_drops_owner_index_and_side(row, family):
    assert row_family(row) == family


def test_blocked_levels_are_counted_per_level_and_row_family(tmp_path):
    """The CoP-limited sine blocks the balance level on the soles' cop_x rows, in both
    hierarchies; the report's table, the JSON and the dump say so."""
    scenario = load_scenario("cop_limited_cog", duration=0.4)
    controllers = ["hqp", "hqp:strict"]
    runs = compare_runs(scenario, controllers=controllers, mode="lockstep", reference="hqp")
    summary = summarize(runs, controllers)
    for name in controllers:
        blocked = summary["controllers"][name]["blocked_levels"]
        assert list(blocked) == ["1"], blocked
        level = blocked["1"]
        assert level["tasks"] == ["balance", "momentum"]
        assert 0 < level["steps"] < runs[0].steps
        assert level["families"]["cop_x"] == level["steps"]
        assert level["max_residual"] > 1e-3
    cells = dump_arrays(runs, controllers)["hqp__blocked"]
    assert (
        sum(bool(c) for c in cells) == summary["controllers"]["hqp"]["blocked_levels"]["1"]["steps"]
    )
    assert all(c.startswith("1=") and "cop_x" in c for c in cells if c)
    reasons = summary["pairs"][0]["reasons"]
    assert "level 1 blocked and relaxed (hqp)" in reasons
    assert "level 1 blocked (hqp:strict)" in reasons
    _, md = write_report(runs, summary, tmp_path, render=False)
    text = md.read_text()
    assert "## Blocked levels" in text and "cop_x ×" in text


def test_report_panels_have_goals_units_and_legends(monkeypatch, tmp_path):
    """The audit's report items: every tracking panel plots the goal beside the achieved value
    with a unit on its axis and a legend; the tables keep m and rad apart, state the joint-limit
    tolerance, count steps per run and explain κ."""
    from compare import plots

    scenario = load_scenario("cop_limited_cog", duration=0.1)
    runs = compare_runs(scenario, controllers=CONTROLLERS, mode="closed")
    figures = []
    monkeypatch.setattr(plots, "_png", lambda fig: figures.append(fig) or b"")
    plots.task_tracking(runs)
    (fig,) = figures
    # Per task: its value panel (one axis, or one per coordinate for a COM, position, pose
    # or momentum) and its error-norm panel, each axis labelled "<task>:value" or ":norm".
    panels: dict[str, dict[str, list]] = {}
    for ax in fig.axes:
        task, role = ax.get_label().rsplit(":", 1)
        panels.setdefault(task, {}).setdefault(role, []).append(ax)
    assert set(panels) == set(runs[0].task_error)
    for task, roles in panels.items():
        value, (norm,) = roles["value"], roles["norm"]
        for ax in (*value, norm):
            assert re.search(r"\[.+\]", ax.get_ylabel()), task
        for panel in (value, [norm]):
            legends = [ax.get_legend() for ax in panel if ax.get_legend() is not None]
            assert legends and legends[0].get_texts(), task
        labels = [t.get_text() for ax in value if ax.get_legend() for t in ax.get_legend().texts]
        assert any("goal" in label for label in labels), task
    (momentum,) = (
        r["value"] for r in panels.values() if "angular_momentum" in r["value"][0].get_title()
    )
    assert "momentum" in momentum[0].get_title()
    assert all(ax.get_ylabel().endswith(" [kg·m²/s]") for ax in momentum)
    summary = summarize(runs, CONTROLLERS)
    _, md = write_report(runs, summary, tmp_path, render=False)
    text = md.read_text()
    assert "worst task RMS error [m]" in text and "worst task RMS error [rad]" in text
    assert "by > 0.001 rad" in text
    steps = [r.steps for r in runs]
    assert f"{steps[0]} + {steps[1]}" in text  # the verdict counts per run
    html = (tmp_path / "report.html").read_text()
    assert "κ" in html and "cutoff" in html


def test_contact_panels_without_a_measured_cop_draw_without_warnings():
    """A sole MuJoCo never loads (a run that falls at once) has no measured CoP: its panel is
    still drawn with the sole's outline, and matplotlib has no empty legend to warn about."""
    import warnings

    from compare import plots

    (run,) = compare_runs(load_scenario("reach_gaze", duration=0.01), controllers=["analytic"])
    for frame, wrenches in run.wrench_measured.items():
        run.wrench_measured[frame] = [np.zeros(6) for _ in wrenches]
    assert all(c.cop_measured.size == 0 for c in contact_series(run, "analytic"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert plots.contacts([run])
