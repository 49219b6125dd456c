"""Claims: parsing ([[expect.claims]] errors name file, key and type), the registry, how claims
are measured and when they apply, and the outputs (summary.json, report, exit code 3)."""

from __future__ import annotations

import dataclasses
import json
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from compare import claims as measure
from compare.cli import main
from compare.harness import compare_runs
from compare.outputs import dump_arrays
from scenarios import claims as spec
from scenarios.errors import ScenarioError
from scenarios.kinematics import Kinematics
from scenarios.toml_reader import load_scenario

from .test_scenarios import MINIMAL

CONTROLLERS = ["analytic", "hqp"]
# The minimal scenario standing on both soles, with a posture: a run where nothing binds.
STANDING = (
    MINIMAL
    + """
[[contacts]]
frame = "right_ankle_roll_link"

[[tasks]]
name = "posture"
kind = "posture"
priority = 2
kp = 30.0
"""
)
DOCS = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"


def _with_claims(tmp_path, claims: str, extra: str = "") -> Path:
    path = tmp_path / "claims.toml"
    path.write_text(textwrap.dedent(STANDING) + extra + textwrap.dedent(claims))
    return path


def test_every_kind_has_a_measurement_and_is_documented():
    docs = DOCS.read_text()
    assert set(spec.CLAIM_KINDS) == set(measure.MEASURES)
    for kind in spec.CLAIM_KINDS:
        assert f"`{kind}`" in docs, kind


@pytest.mark.parametrize(
    ("claim", "key", "expected"),
    [
        ('kind = "task_eror"\ntask = "balance"', "expect.claims[0].kind", "closest: task_error"),
        (
            'kind = "task_error"\ntask = "balance"\nmax = "small"',
            "expect.claims[0].max",
            "a number",
        ),
        ('kind = "task_error"\ntask = "balance"\nmaximum = 1.0', "expect.claims[0].maximum", "max"),
        ('kind = "task_error"\ntask = "hand"\nmax = 1.0', "expect.claims[0].task", "balance"),
        (
            'kind = "task_error"\ntask = "balance"\nstat = "rsm"\nmax = 1.0',
            "expect.claims[0].stat",
            "closest: rms",
        ),
        ('kind = "task_error"\ntask = "balance"', "expect.claims[0].max", "a bound"),
        (
            'kind = "task_error"\ntask = "balance"\nmax = 1.0\nwindow = [2.0, 1.0]',
            "expect.claims[0].window",
            "0 <= t0 < t1",
        ),
        ('kind = "fall"\ncontrollers = []', "expect.claims[0].controllers", "non-empty"),
        ('kind = "agreement"\ncontrollers = ["hqp"]', "expect.claims[0].controllers", "two"),
        (
            'kind = "joint_lock"\njoint = "right_elbow"',
            "expect.claims[0].joint",
            "right_elbow_joint",
        ),
        (
            'kind = "friction_usage"\ncontacts = ["left_foot"]\nmax = 1.0',
            "expect.claims[0].contacts",
            "left_ankle_roll_link",
        ),
        ('kind = "repulsion"\ntask = "balance"', "expect.claims[0].task", "of kind obstacle"),
        (
            'kind = "joint_acceleration"\nsource = "predicted"\nmax = 5.0',
            "expect.claims[0].source",
            "one of 'commanded', 'measured'",
        ),
        ('kind = "condition_ratio"\ntask = "cog"\nmin = 40.0', "expect.claims[0].task", "balance"),
        (
            'kind = "task_error"\ntask = "balance"\nmax = 1.0\nsmooth = -0.1',
            "expect.claims[0].smooth",
            "a duration in [0, 1] s",
        ),
    ],
)
def test_bad_claims_name_file_key_and_type(tmp_path, claim, key, expected):
    controllers = "" if "controllers" in claim else '\ncontrollers = ["analytic"]'
    path = _with_claims(tmp_path, f"\n[[expect.claims]]\n{claim}{controllers}\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert err.value.file == str(path)
    assert err.value.key == key
    assert expected in str(err.value)


def test_a_claim_without_controllers_is_refused(tmp_path):
    path = _with_claims(tmp_path, '\n[[expect.claims]]\nkind = "fall"\n')
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert err.value.key == "expect.claims[0].controllers" and "required" in str(err.value)


def test_prefix_safety_and_expectations():
    upper = spec.TaskError(controllers=("a",), task="t", stat="max", max=1.0)
    assert upper.prefix_safe and upper.expected() == "≤ 1"
    assert not spec.TaskError(controllers=("a",), task="t", stat="final", max=1.0).prefix_safe
    assert not spec.Condition(controllers=("a",), task="t", min=20.0).prefix_safe
    assert spec.FullCondition(controllers=("a",), task="t", max=3.0).prefix_safe
    assert not spec.ConditionRatio(controllers=("a",), task="t", min=40.0).prefix_safe
    assert spec.JointVelocity(controllers=("a",), max=1.0).expected() == "≤ 1 rad/s"
    assert spec.JointAcceleration(controllers=("a",), max=5.0).prefix_safe
    assert spec.ObstacleDistance(controllers=("a",), task="o", min=0.0).prefix_safe
    assert (
        spec.Fall(controllers=("a",)).prefix_safe
        and not spec.Fall(controllers=("a",), falls=True).prefix_safe
    )
    # +inf passes a lower bound only (a singular level crosses any cutoff); NaN never holds.
    crossing = spec.Condition(controllers=("a",), task="t", min=20.0)
    assert crossing.holds(math.inf) and not crossing.holds(math.nan) and not crossing.holds(None)
    assert not upper.holds(math.inf)
    assert spec.JointLimits(controllers=("a",)).expected() == "≤ 0.001 rad"


def test_non_finite_measurements_are_json_null():
    claim = spec.EffortDecrease(controllers=("a",), task="effort", min=2.0)
    result = measure.ClaimResult(claim, "a", math.inf, True, "")
    entry = result.as_dict()
    assert entry["measured"] is None and entry["holds"] is True
    json.dumps(entry, allow_nan=False)
    assert set(entry) >= {"claim", "controller", "expected", "measured", "holds"}


CLAIMS = """
[[expect.claims]]
kind = "task_error"
task = "balance"
stat = "max"
max = 0.001
controllers = ["analytic", "hqp"]

[[expect.claims]]
kind = "solve_time"
stat = "median"
max = 10000.0
window = [0.0, 0.1]
controllers = ["hqp"]

[[expect.claims]]
kind = "agreement"
controllers = ["analytic", "hqp"]

[[expect.claims]]
kind = "friction_usage"
max = 1.000001
controllers = ["hqp"]

[[expect.claims]]
kind = "task_error"
task = "balance"
stat = "final"
max = 0.001
window = [0.0, 5.0]
controllers = ["analytic"]
"""


def test_claims_are_measured_per_controller_and_apply_to_the_runs_they_fit(tmp_path):
    """Declared claims first, then the implicit ones (fall as declared, joint limits); a
    claim that is not prefix-safe and whose window the run does not cover is not applicable."""
    scenario = load_scenario(_with_claims(tmp_path, CLAIMS), duration=0.1)
    runs = compare_runs(scenario, controllers=CONTROLLERS)
    results = measure.evaluate_claims(runs, CONTROLLERS)
    rows = [(r.claim.kind, r.controller, r.holds) for r in results]
    assert rows == [
        ("task_error", "analytic", True),
        ("task_error", "hqp", True),
        ("solve_time", "hqp", True),
        ("agreement", "analytic vs hqp", True),
        ("friction_usage", "hqp", True),
        ("task_error", "analytic", None),  # window to 5 s, the run is 0.1 s
        ("fall", "analytic", True),
        ("joint_limits", "analytic", True),
        ("fall", "hqp", True),
        ("joint_limits", "hqp", True),
    ]
    assert all(r.implicit == (r.claim.kind in ("fall", "joint_limits")) for r in results)
    assert "not applicable" in results[5].detail
    # The horizon is the file's duration (1 s): the 0.1 s run checks prefix-safe claims on
    # what was run and says so.
    assert "over [0, 0.1] s" in results[0].detail
    assert results[3].measured == 0 and "100 steps expected equal" in results[3].detail  # both runs


def test_a_claim_made_to_fail_fails():
    """The same measurement against a bound it misses: holds is False, and the failure lists it."""
    scenario = load_scenario("reach_gaze", duration=0.3)
    tight = spec.TaskError(
        controllers=("analytic",), task="right_hand", stat="final", max=1e-6, window=(0.0, 0.3)
    )
    scenario = dataclasses.replace(
        scenario, expect=dataclasses.replace(scenario.expect, claims=(tight,))
    )
    runs = compare_runs(scenario, controllers=["analytic"])
    results = measure.evaluate_claims(runs, ["analytic"])
    assert measure.failed(results) == [results[0]]
    assert results[0].measured > 0.05  # the hand is still on its way at 0.3 s


def test_a_tilt_is_the_frames_angle_from_the_vertical_and_can_fail(tmp_path):
    """tilt: max over the window of arccos(R_zz) of the frame, at the run's states; a bound
    the run misses fails; a frame the robot does not have is named with its key."""
    claims = """
    [[expect.claims]]
    kind = "tilt"
    frame = "torso_link"
    max = 1.0
    controllers = ["analytic"]

    [[expect.claims]]
    kind = "tilt"
    frame = "torso_link"
    min = 1.0              # the torso over by 57 degrees: not while standing
    window = [0.0, 0.1]
    controllers = ["analytic"]
    """
    path = _with_claims(tmp_path, claims)
    runs = compare_runs(load_scenario(path, duration=0.1), controllers=["analytic"])
    upright, over = measure.evaluate_claims(runs, ["analytic"])[:2]
    assert upright.holds is True and over.holds is False
    assert measure.failed([upright, over]) == [over]
    run = runs[0]
    fid = run.robot.frame_id("torso_link")
    kin = Kinematics(run.robot)
    tilts = []
    for q, v in zip(run.q, run.v, strict=True):
        kin.update(np.asarray(q), np.asarray(v))
        tilts.append(math.acos(min(1.0, kin.placement(fid).rotation[2, 2])))
    assert upright.measured == pytest.approx(max(tilts), abs=1e-12) == over.measured
    assert 0.0 < upright.measured < 0.5
    path.write_text(path.read_text().replace("torso_link", "torso_lnk"))
    with pytest.raises(ScenarioError, match=r"expect\.claims\[0\]\.frame.*torso_link"):
        load_scenario(path)


RATIO = """
[[expect.claims]]
kind = "solve_time_ratio"
stat = "median"
max = {}
window = [0.0, 0.1]
controllers = ["hqp"]
"""
RATIOS = RATIO.format(100.0) + RATIO.format(0.001)


def test_a_solve_time_ratio_is_against_the_yardstick_timed_at_every_step(tmp_path):
    """A scenario with a ratio claim has PlaCo's standard step timed after the controllers
    at every step; the claim divides the medians over its window, and holds or fails on
    its bound. A run the claims do not measure (driven by another controller, or without such
    a claim) times no yardstick."""
    scenario = load_scenario(_with_claims(tmp_path, RATIOS), duration=0.1)
    other, run = compare_runs(scenario, controllers=["analytic", "hqp"])
    assert other.driver == "analytic" and other.yardstick == []
    stick = np.asarray(run.yardstick)
    assert stick.size == run.steps == 50 and np.all(stick > 0)
    loose, tight = measure.evaluate_claims([other, run], ["analytic", "hqp"])[:2]
    expected = np.median(run.tracks["hqp"].solve_time) / np.median(stick)
    assert loose.measured == pytest.approx(expected, rel=1e-12)
    assert (loose.holds, tight.holds) == (True, False)
    assert "against the yardstick's" in loose.detail
    np.testing.assert_array_equal(dump_arrays([run], ["hqp"])["hqp__yardstick"], stick)
    (plain,) = compare_runs(
        load_scenario(_with_claims(tmp_path, ""), duration=0.02), controllers=["hqp"]
    )
    assert plain.yardstick == [] and plain.steps == 10


def test_lockstep_claims_of_a_shadow_controller_do_not_apply(tmp_path):
    scenario = load_scenario(_with_claims(tmp_path, CLAIMS), duration=0.05)
    runs = compare_runs(scenario, controllers=CONTROLLERS, mode="lockstep", reference="analytic")
    by = {(r.claim.kind, r.controller): r for r in measure.evaluate_claims(runs, CONTROLLERS)}
    assert by[("solve_time", "hqp")].holds is None
    assert "no run driven by hqp" in by[("solve_time", "hqp")].detail
    assert by[("agreement", "analytic vs hqp")].holds is True


def test_compare_exits_3_on_a_failed_claim_and_reports_the_claims_first(tmp_path, capsys):
    failing = """
[[expect.claims]]
kind = "fall"
falls = true
window = [0.0, 0.05]
controllers = ["analytic"]
"""
    out = tmp_path / "rep"
    path = _with_claims(tmp_path, failing)
    code = main(["compare", str(path), "--duration", "0.06", "--no-render", "--out", str(out)])
    assert code == 3
    summary = json.loads((out / "summary.json").read_text())
    entry = summary["claims"][0]
    assert entry == {
        "claim": "fall in [0, 0.05] s",
        "kind": "fall",
        "controller": "analytic",
        "expected": "falls",
        "measured": False,
        "holds": False,
        "detail": "",
        "implicit": False,
    }
    md = (out / "summary.md").read_text()
    assert md.index("## Claims") < md.index("## Verdict")
    assert "FAILS" in md and "1 FAIL" in md
    html = (out / "report.html").read_text()
    assert html.index("<h2>Claims</h2>") < html.index("<h2>Verdict</h2>")
    capsys.readouterr()
    # Without the failing claim the same run exits 0.
    path.write_text(textwrap.dedent(STANDING))
    assert main(["compare", str(path), "--duration", "0.06", "--no-render", "--out", str(out)]) == 0


def test_a_smoothed_task_error_is_the_trailing_mean_of_the_errors():
    """A force that alternates about its goal (MuJoCo's on a sliding contact) fails a raw max
    and holds averaged over a trailing window; NaN rows (the task left out) stay out."""
    e = np.tile([[7.6], [1.8], [-0.1], [-10.0]], (5, 1))  # mean -0.175 N over each cycle
    smoothed = measure._trailing_mean(e, 4)
    assert np.abs(e).max() == pytest.approx(10.0)
    assert np.allclose(smoothed[3:], np.mean(e[:4]), atol=1e-12)
    assert smoothed[0, 0] == pytest.approx(7.6) and smoothed[1, 0] == pytest.approx(4.7)
    e[5] = np.nan
    smoothed = measure._trailing_mean(e, 4)
    assert np.isnan(smoothed[5, 0])
    assert smoothed[6, 0] == pytest.approx(np.mean(e[[3, 4, 6], 0]))
