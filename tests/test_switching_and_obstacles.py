"""The shared switching posture (a declarative rule scenario files state) and obstacle spheres
that collide with the robot in MuJoCo."""

from __future__ import annotations

import dataclasses
import textwrap
from pathlib import Path

import numpy as np
import pytest

import analytic
from compare.claims import evaluate_claims
from compare.harness import compare_runs
from scenarios import Kinematics, PoseSwitch, Simulator, SwitchingPostureTask
from scenarios.errors import InvalidInput, ScenarioError, UnknownFrame
from scenarios.mjcf import OBSTACLE_MARGIN, Obstacle
from scenarios.toml_reader import load_scenario

from .helpers import robot_named
from .test_scenarios import MINIMAL

HAND = "right_rubber_hand"


def _kin_with_hand_at(robot, pose="stand"):
    kin = Kinematics(robot)
    kin.update(robot.standing_configuration(pose), np.zeros(robot.nv))
    return kin, float(kin.placement(robot.frame_id(HAND)).translation[2])


def test_pose_switch_chooses_by_the_frame_height_with_hysteresis():
    g1 = robot_named("g1")
    kin, z = _kin_with_hand_at(g1)
    rule = PoseSwitch(HAND, z + 0.01, below="crouch", above="stand", hysteresis=0.02)
    assert rule.choose(kin, None) == "crouch"  # below the threshold
    assert rule.choose(kin, "crouch") == "crouch"
    assert rule.choose(kin, "stand") == "stand"  # within the hysteresis band: keep
    assert (
        PoseSwitch(HAND, z - 0.03, below="crouch", above="stand").choose(kin, "crouch") == "stand"
    )
    with pytest.raises(InvalidInput):
        PoseSwitch(HAND, 0.5, below="crouch", above="stand", axis="w")


def test_switching_posture_follows_its_rule_and_is_the_analytic_one():
    g1 = robot_named("g1")
    assert analytic.SwitchingPostureTask is SwitchingPostureTask
    kin, z = _kin_with_hand_at(g1)
    task = SwitchingPostureTask(
        "posture", rule=PoseSwitch(HAND, z + 0.01, below="crouch", above="stand")
    )
    task.bind(g1)
    assert task.poses == ("stand", "crouch")
    term = task.evaluate(kin, 0.0)
    assert task.active_pose == "crouch"
    np.testing.assert_allclose(term.x_des, g1.pose("crouch"))
    bad = SwitchingPostureTask("p", rule=PoseSwitch("no_such_frame", 0.5, "crouch", "stand"))
    with pytest.raises(UnknownFrame):
        bad.bind(g1)
    with pytest.raises(InvalidInput, match="candidate poses"):
        SwitchingPostureTask("p", rule=lambda kin: "stand")


SWITCHING = (
    MINIMAL
    + """
[[tasks]]
name = "posture"
kind = "switching_posture"
priority = 2
"""
)


@pytest.mark.parametrize(
    ("switch", "key"),
    [
        ("", "tasks[1].switch"),
        (
            'switch = { frame = "right_rubber_hand", threshold = 0.5, below = "crouch" }',
            "tasks[1].switch.above",
        ),
        (
            'switch = { frame = "right_rubber_hand", threshold = 0.5, below = "crouch", '
            'above = "stand", axis = "w" }',
            "tasks[1].switch.axis",
        ),
        (
            'switch = { frame = "right_rubber_hand", threshold = 0.5, below = "squat", '
            'above = "stand" }',
            "tasks[1]",
        ),
    ],
)
def test_bad_switch_rules_name_the_key(tmp_path, switch, key):
    path = tmp_path / "switch.toml"
    path.write_text(textwrap.dedent(SWITCHING) + switch + "\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert err.value.key == key


def test_an_obstacle_sphere_collides_with_the_robot():
    """Far away it reads the detection margin; overlapping the hand, MuJoCo reports a negative
    distance and pushes the robot (a contact force on it)."""
    g1 = robot_named("g1")
    kin, _ = _kin_with_hand_at(g1)
    hand = kin.placement(g1.frame_id(HAND)).translation
    far = Simulator(g1, obstacles=[Obstacle("ball", 0.08, (2.0, 0.0, 1.0))])
    q = g1.standing_configuration("stand")
    far.reset(q)
    far.step(np.zeros(g1.n))
    assert far.obstacle_distance("ball") == OBSTACLE_MARGIN
    near = Simulator(g1, obstacles=[Obstacle("ball", 0.08, tuple(hand + [0.09, 0.0, 0.0]))])
    near.reset(q)
    near.step(np.zeros(g1.n))
    assert near.obstacle_distance("ball") < 0.0
    assert np.abs(near.data.qacc[:6] - far.data.qacc[:6]).max() > 1e-3


def test_obstacle_claims_fail_without_repulsion(tmp_path):
    """The library obstacle with a safety distance too small to matter: the sphere touches the
    robot, and the geometric-distance and repulsion claims turn red."""
    library = load_scenario("obstacle")
    path = tmp_path / "obstacle.toml"
    path.write_text(Path(library.file).read_text().replace("safety = 0.05", "safety = 0.001"))
    scenario = load_scenario(path, duration=1.6)
    runs = compare_runs(scenario, controllers=["analytic"])
    results = {r.claim.describe(): r for r in evaluate_claims(runs, ["analytic"])}
    touch = results["obstacle_distance (min) obstacle (geometry)"]
    assert touch.holds is False and touch.measured < 0.0
    assert results["repulsion obstacle in [0, 1.3] s"].holds is False


def test_switching_scenario_stack_is_fresh_per_run():
    scenario = load_scenario("posture_switching")
    robot = scenario.load_robot()
    a, b = (scenario.build_stack(robot).task("posture") for _ in range(2))
    assert a is not b and isinstance(a.rule, PoseSwitch) and a.rule == b.rule
    assert dataclasses.is_dataclass(a.rule)
