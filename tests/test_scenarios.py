"""Scenario files: the library loads, and malformed files fail with file, key and choices."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from scenarios.errors import ScenarioError, UnknownNameError, UnknownScenario
from scenarios.scenario import library_names, load_scenario

EXPECTED = {
    "balance_sine",
    "com_height",
    "reach_gaze",
    "reach_unreachable",
    "upright_from_crouch",
    "effort_min",
    "effort_stand_up",
    "posture_switching",
    "obstacle",
    "single_support",
    "low_friction",
    "torque_limited",
    "push",
}

MINIMAL = """
name = "mini"
robot = "g1"
duration = 1.0
dt = 0.002

[[contacts]]
frame = "left_ankle_roll_link"

[[tasks]]
name = "balance"
kind = "com"
axes = "xy"
priority = 1
kp = 400.0
"""


def _write(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(text))
    return path


def test_library_is_complete_and_loads():
    assert set(library_names()) >= EXPECTED
    for name in library_names():
        scenario = load_scenario(name)
        robot = scenario.load_robot()
        stack = scenario.build_stack(robot)
        assert stack.levels, name
        state = scenario.initial_state(robot)
        assert state.q.shape == (robot.nq,)
        assert scenario.description


def test_stacks_are_fresh_per_run():
    scenario = load_scenario("reach_gaze")
    robot = scenario.load_robot()
    a, b = scenario.build_stack(robot), scenario.build_stack(robot)
    assert a.tasks[0] is not b.tasks[0]


def test_user_file_and_overrides(tmp_path):
    path = _write(tmp_path, MINIMAL + "\n[world]\nfriction = 0.4\n")
    scenario = load_scenario(path, duration=0.5)
    assert scenario.duration == 0.5 and scenario.friction == 0.4
    assert scenario.contacts[0].friction == 0.4
    assert scenario.steps == 250


def test_initial_pose_table(tmp_path):
    text = MINIMAL.replace(
        "dt = 0.002", "dt = 0.002\ninitial_pose = { joints = { left_knee_joint = 0.9 } }"
    )
    scenario = load_scenario(_write(tmp_path, text))
    robot = scenario.load_robot()
    q = scenario.initial_state(robot).q
    assert q[7 + robot.joint_index("left_knee_joint")] == pytest.approx(0.9)


@pytest.mark.parametrize(
    ("edit", "key", "expected"),
    [
        (("duration = 1.0", 'duration = "long"'), "duration", "a number > 0"),
        (("duration = 1.0", "duration = -1.0"), "duration", "> 0"),
        (('axes = "xy"', 'axes = "xw"'), "tasks[0].axes", "subset"),
        (('kind = "com"', 'kind = "teleport"'), "tasks[0].kind", "com, position"),
        (("kp = 400.0", "kp = 400.0\nspeed = 3"), "tasks[0].speed", "one of the keys"),
        (('robot = "g1"', 'robot = "asimo"'), "robot", "g1, talos"),
        (
            ('frame = "left_ankle_roll_link"', 'frame = "left_foot"'),
            "contacts[0]",
            "left_ankle_roll_link",
        ),
        (
            ("kp = 400.0", "kp = 400.0\ntarget = { relative = [0.0] }"),
            "tasks[0]",
            "target has 1 values",
        ),
        (("[[contacts]]", "colour = 3\n[[contacts]]"), "colour", "one of the keys"),
        (
            ("[[contacts]]", "[expect]\nfall = [1]\n\n[[contacts]]"),
            "expect.fall",
            "list of controller names",
        ),
    ],
)
def test_bad_files_name_file_key_and_choices(tmp_path, edit, key, expected):
    path = _write(tmp_path, MINIMAL.replace(*edit))
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert err.value.file == str(path)
    assert err.value.key == key
    assert expected in str(err.value)


@pytest.mark.parametrize(("value", "analytic", "hqp"), [("true", 1, 1), ('["analytic"]', 1, 0)])
def test_expected_falls_per_controller(tmp_path, value, analytic, hqp):
    path = _write(
        tmp_path, MINIMAL.replace("[[contacts]]", f"[expect]\nfall = {value}\n\n[[contacts]]", 1)
    )
    expect = load_scenario(path).expect
    assert (expect.falls("analytic"), expect.falls("hqp")) == (bool(analytic), bool(hqp))


def test_syntax_error_and_unknown_name(tmp_path):
    with pytest.raises(ScenarioError, match="valid TOML"):
        load_scenario(_write(tmp_path, "name = [unclosed"))
    with pytest.raises(UnknownScenario, match="reach_gaze"):
        load_scenario("no_such_scenario")


def test_pushes_and_obstacles_parse():
    push = load_scenario("push").pushes[0]
    assert push.active(1.5) and not push.active(2.5)
    obstacles = load_scenario("obstacle").obstacles
    assert len(obstacles) == 1 and obstacles[0].radius == pytest.approx(0.08)
    assert np.isfinite(obstacles[0].position).all()


def test_phase_tasks_are_checked_and_select_from_the_pool(tmp_path, g1):
    bad = MINIMAL + '\n[[phases]]\nstart = 0.5\ntasks = ["balance", "wave"]\n'
    with pytest.raises(ScenarioError) as err:
        load_scenario(_write(tmp_path, bad))
    assert err.value.key == "phases[0].tasks" and "balance" in str(err.value)
    good = MINIMAL + "\n[[phases]]\nstart = 0.5\ntasks = []\n"
    scenario = load_scenario(_write(tmp_path, good))
    stack = scenario.build_stack(g1)
    assert [t.name for t in stack.tasks] == ["balance"]
    later = scenario.stack_at(stack, 0.6)
    assert later.tasks == () and [t.name for t in later.pool] == ["balance"]
    back = scenario.stack_at(later, 0.1)
    assert back.tasks[0] is stack.tasks[0]  # the same task object: its goal is kept
    with pytest.raises(UnknownNameError, match="balance"):
        stack.with_tasks(["wave"])
