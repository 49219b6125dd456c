"""Scenario files: the library loads, and malformed files fail with file, key and choices."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from scenarios.errors import ScenarioError, UnknownNameError, UnknownScenario
from scenarios.toml_reader import library_names, load_scenario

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


HAND = """
[[tasks]]
name = "hand"
kind = "position"
frame = "right_rubber_hand"
priority = 2
"""
SINE = 'trajectory = { kind = "sine", amplitude = [0.0, 0.01], frequency = 0.5 }'


def _task(extra: str) -> tuple[str, str]:
    return ("kp = 400.0", "kp = 400.0\n" + extra)


def _posture(extra: str) -> str:
    return f'\n[[tasks]]\nname = "p"\nkind = "posture"\npriority = 2\n{extra}\n'


def _limits(extra: str) -> str:
    return f'\n[[tasks]]\nname = "limits"\nkind = "joint_limits"\n{extra}\n'


def _effort(extra: str) -> str:
    return f'\n[[tasks]]\nname = "e"\nkind = "effort"\npriority = 2\n{extra}\n'


# (edit of MINIMAL, or a text appended to it), the dotted key, a part of the message.
BAD_FILES = [
    (("kp = 400.0", "kp = 1e300"), "tasks[0].kp", "a number in [0, 1e+08]"),
    (("kp = 400.0", "kp = 400.0\nkv = 1e9"), "tasks[0].kv", "a number in [0, 100000]"),
    (
        '\n[[pushes]]\nbody = "torso_link"\nstart = 0.1\nduration = 0.1\nforce = [1e300, 0, 0]\n',
        "pushes[0].force",
        "at most 100000 N",
    ),
    (("duration = 1.0", 'duration = "long"'), "duration", "a duration in seconds"),
    (("duration = 1.0", "duration = -1.0"), "duration", "> 0"),
    (("duration = 1.0", "duration = 1.7e308"), "duration", "at most 250000 simulation steps"),
    (("duration = 1.0", "duration = 1e12"), "duration", "at most 250000 simulation steps"),
    (("duration = 1.0", "duration = 0.0001"), "duration", "at least one control step"),
    (("duration = 1.0", "duration = nan"), "duration", "finite"),
    (('axes = "xy"', 'axes = "xw"'), "tasks[0].axes", "subset"),
    (('kind = "com"', 'kind = "teleport"'), "tasks[0].kind", "com, angular_momentum, position"),
    (('kind = "com"', 'kind = "posture_"'), "tasks[0].kind", "did you mean 'posture'"),
    (_task("speed = 3"), "tasks[0].speed", "one of the keys"),
    (_task("kpp = 3"), "tasks[0].kpp", "did you mean 'kp'"),
    (('robot = "g1"', 'robot = "asimo"'), "robot", "g1, talos"),
    (
        ('robot = "g1"', 'robot = { urdf = "nope.urdf", base_link = "pelvis" }'),
        "robot.urdf",
        "existing URDF",
    ),
    (
        ('frame = "left_ankle_roll_link"', 'frame = "left_foot"'),
        "contacts[0].frame",
        "left_ankle_roll_link",
    ),
    (
        '\n[[contacts]]\nframe = "left_ankle_roll_link"\n',
        "contacts[1].frame",
        "not used by another contact",
    ),
    (_task("target = { relative = [0.0] }"), "tasks[0].target", "2 values"),
    (_task("target = { relative = [nan, 0.0] }"), "tasks[0].target.relative", "finite"),
    (("priority = 1", "priority = 1.5"), "tasks[0].priority", "an integer >= 1"),
    (("priority = 1", "priority = 0"), "tasks[0].priority", "an integer >= 1"),
    (_task("kv = -1.0"), "tasks[0].kv", "a number in [0, "),
    (_task(SINE.replace("0.5", "nan")), "tasks[0].trajectory.frequency", "finite"),
    (_task(SINE.replace("[0.0, 0.01]", "[0.0, inf]")), "tasks[0].trajectory.amplitude", "finite"),
    (
        _task('trajectory = { kind = "waypoints", times = [0, 1], points = [[0, 0], ["a", 0]] }'),
        "tasks[0].trajectory.points[1]",
        "finite numbers",
    ),
    (
        _task('trajectory = { kind = "waypoints", times = [0, 1], points = [[0, 0], [[1], 0]] }'),
        "tasks[0].trajectory.points[1]",
        "finite numbers",
    ),
    (
        _task('trajectory = { kind = "waypoints", times = [1, 0], points = [[0, 0], [1, 0]] }'),
        "tasks[0].trajectory.times",
        "increasing",
    ),
    (("[[contacts]]", "colour = 3\n[[contacts]]"), "colour", "one of the keys"),
    (("[[contacts]]", "[expect]\nfall = [1]\n\n[[contacts]]"), "expect.fall", "controller names"),
    (
        ("[[contacts]]", '[hqp]\nhierarchy = "lexicographic"\n\n[[contacts]]'),
        "hqp.hierarchy",
        "robust or strict",
    ),
    (('name = "mini"', 'name = "../../../tmp/x"'), "name", "report folder"),
    (('name = "mini"', 'name = ""'), "name", "report folder"),
    (("dt = 0.002", 'dt = 0.002\ninitial_pose = "sitting"'), "initial_pose", "stand"),
    (
        ("dt = 0.002", "dt = 0.002\ninitial_pose = { joints = { knee = 0.3 } }"),
        "initial_pose.joints",
        "left_knee_joint",
    ),
    (
        HAND.replace('frame = "right_rubber_hand"', 'frame = "right_rubber_hnd"'),
        "tasks[1].frame",
        "right_rubber_hand",
    ),
    (HAND + "kp = 30.0\n", "", ""),  # control: a valid file
    (
        HAND.replace('kind = "position"', 'kind = "posture"\npose = "sitting"').replace(
            'frame = "right_rubber_hand"\n', ""
        ),
        "tasks[1].pose",
        "crouch",
    ),
    (
        '\n[[pushes]]\nbody = "torso"\nstart = 0.1\nduration = 0.1\nforce = [1, 0, 0]\n',
        "pushes[0].body",
        "torso_link",
    ),
    (
        '\n[[pushes]]\nbody = "torso_link"\nstart = 0.1\nduration = 0.1\nforce = [nan, 0, 0]\n',
        "pushes[0].force",
        "finite",
    ),
    (
        '\n[[tasks]]\nname = "ball"\nkind = "obstacle"\nframes = ["right_rubber_hand"]\n'
        "sphere = { centre = [nan, 0, 1], radius = 0.1 }\n",
        "tasks[1].sphere.centre",
        "finite",
    ),
    (
        '\n[[tasks]]\nname = "ball"\nkind = "obstacle"\nframes = ["right_rubber_hand"]\n'
        "sphere = { centre = [0, 0, 1], radius = 0.1 }\ntarget = [0, 0, 0, 0, 0]\n",
        "tasks[1].target",
        "one of the keys",
    ),
    (
        '\n[[tasks]]\nname = "limits"\nkind = "joint_limits"\nmargin = 0.1\nlock_offset = 0.2\n',
        "tasks[1].lock_offset",
        "margin",
    ),
    # Finite values past any physical meaning overflow or stall the run after it started.
    ("\n[world]\nfriction = 1e300\n", "world.friction", "(0, 100]"),
    (
        ('frame = "left_ankle_roll_link"', 'frame = "left_ankle_roll_link"\nfriction = 1e300'),
        "contacts[0].friction",
        "(0, 100]",
    ),
    (_task(SINE.replace("[0.0, 0.01]", "[0.0, 1e300]")), "tasks[0].trajectory.amplitude", "1000"),
    (_task(SINE.replace("0.5", "1e300")), "tasks[0].trajectory.frequency", "<= 100"),
    (_task("target = [1e300, 0.0]"), "tasks[0].target", "magnitude at most 1000"),
    (
        _task('trajectory = { kind = "waypoints", times = [0, 1], points = [[0, 0], [1e300, 0]] }'),
        "tasks[0].trajectory.points[1]",
        "magnitude at most 1000",
    ),
    (
        '\n[[tasks]]\nname = "ball"\nkind = "obstacle"\nframes = ["right_rubber_hand"]\n'
        "sphere = { centre = [0, 0, 1], radius = 1e300 }\n",
        "tasks[1].sphere.radius",
        "at most 10 m",
    ),
    (
        '\n[[tasks]]\nname = "ball"\nkind = "obstacle"\nframes = ["right_rubber_hand"]\n'
        "sphere = { centre = [1e300, 0, 1], radius = 0.1 }\n",
        "tasks[1].sphere.centre",
        "magnitude at most 1000",
    ),
    # Name lists: a repeated name is a repeated task row or a support counted twice; an empty
    # one is a task over nothing (a phase without contacts is free flight: allowed).
    (
        _posture('joints = ["left_knee_joint", "left_knee_joint"]'),
        "tasks[1].joints",
        "'left_knee_joint' is listed twice",
    ),
    (_posture("joints = []"), "tasks[1].joints", "a non-empty list of joint names"),
    (
        _limits('joints = ["left_knee_joint", "left_knee_joint"]'),
        "tasks[1].joints",
        "'left_knee_joint' is listed twice",
    ),
    (_limits("joints = []"), "tasks[1].joints", "a non-empty list of joint names"),
    (
        '\n[[tasks]]\nname = "ball"\nkind = "obstacle"\n'
        'frames = ["right_rubber_hand", "right_rubber_hand"]\n'
        "sphere = { centre = [0, 0, 1], radius = 0.1 }\n",
        "tasks[1].frames",
        "'right_rubber_hand' is listed twice",
    ),
    (
        _effort('supports = ["left_ankle_roll_link", "left_ankle_roll_link"]'),
        "tasks[1].supports",
        "'left_ankle_roll_link' is listed twice",
    ),
    (_effort("supports = []"), "tasks[1].supports", "a non-empty list of contact frames"),
    (
        '\n[[phases]]\nstart = 0.5\ncontacts = ["left_ankle_roll_link", "left_ankle_roll_link"]\n',
        "phases[0].contacts",
        "'left_ankle_roll_link' is listed twice",
    ),
    ("\n[[phases]]\nstart = 0.5\ncontacts = []\n", "", ""),  # control: free flight
    (
        ("[[contacts]]", '[expect]\nfall = ["hqp", "hqp"]\n\n[[contacts]]'),
        "expect.fall",
        "'hqp' is listed twice",
    ),
    # Bounds with a physical reason (docs/scenarios.md).
    (("dt = 0.002", "dt = 0.5"), "dt", "(0, 0.01]"),
    (
        ('frame = "left_ankle_roll_link"', 'frame = "left_ankle_roll_link"\nmin_force = 1e300'),
        "contacts[0].min_force",
        "[0, 10000] N",
    ),
    (_task("weight = 1e300"), "tasks[0].weight", "(0, 1e+06]"),
    (
        ("[[contacts]]", "[expect]\nshort_duration = 1e-9\n\n[[contacts]]"),
        "expect.short_duration",
        "at least one control step",
    ),
    (
        ("[[contacts]]", "[expect]\nshort_duration = 2.0\n\n[[contacts]]"),
        "expect.short_duration",
        "at most the file's duration (1 s)",
    ),
    (
        ("dt = 0.002", "dt = 0.002\ninitial_pose = { joints = { left_knee_joint = 100.0 } }"),
        "initial_pose.joints.left_knee_joint",
        "an angle within left_knee_joint's URDF limits [",
    ),
]


@pytest.mark.parametrize(("edit", "key", "expected"), BAD_FILES)
def test_bad_files_name_file_key_and_choices(tmp_path, edit, key, expected):
    text = MINIMAL + edit if isinstance(edit, str) else MINIMAL.replace(*edit)
    assert text != MINIMAL
    path = _write(tmp_path, text)
    if not key:  # the control case
        load_scenario(path)
        return
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert err.value.file == str(path)
    assert err.value.key == key
    assert expected in str(err.value)
    assert len(str(err.value)) < 400 and "\n" not in str(err.value)


@pytest.mark.parametrize(
    "text",
    ["", '[[contacts]]\nframe = "left_ankle_roll_link"\n', "tasks = []\n"],
)
def test_files_without_motion_tasks_are_refused(tmp_path, text):
    head = MINIMAL.split("[[contacts]]")[0]
    body = text + '[[tasks]]\nname = "lim"\nkind = "joint_limits"\n' if text == "" else text
    with pytest.raises(ScenarioError) as err:
        load_scenario(_write(tmp_path, head + body))
    assert err.value.key == "tasks" and "motion task" in str(err.value)
    for kind in ("com", "angular_momentum", "switching_posture", "effort"):  # every motion kind
        assert kind in str(err.value)


def test_unreadable_files_are_scenario_errors(tmp_path):
    junk = tmp_path / "junk.toml"
    junk.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(ScenarioError, match="UTF-8"):
        load_scenario(junk)
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + textwrap.dedent(MINIMAL).encode())
    assert load_scenario(bom).name == "mini"  # a byte-order mark is dropped
    with pytest.raises(ScenarioError, match=r"existing \.toml file"):
        load_scenario(tmp_path)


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
    scenario = load_scenario("obstacle")  # its sphere is the world object "ball"
    assert scenario.obstacles == () and scenario.moving_objects == ("ball",)
    (ball,) = scenario.objects
    assert ball.size[0] == pytest.approx(0.16) and np.isfinite(ball.position).all()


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


@pytest.mark.parametrize(
    ("declared", "name", "runs"),
    [
        ("", "hqp", "robust"),
        ('[hqp]\nhierarchy = "strict"\n\n', "hqp", "strict"),
        ('[hqp]\nhierarchy = "strict"\n\n', "hqp:robust", "robust"),
        ("", "hqp:strict", "strict"),
    ],
)
def test_the_scenario_chooses_hqps_hierarchy_and_a_variant_overrides_it(
    tmp_path, declared, name, runs
):
    from compare.controllers import make_controller

    scenario = load_scenario(
        _write(tmp_path, MINIMAL.replace("[[contacts]]", declared + "[[contacts]]", 1))
    )
    controller = make_controller(name, scenario.load_robot(), scenario)
    assert controller.options.hierarchy == runs


def test_every_task_kind_is_documented():
    """docs/scenarios.md lists every kind the parser accepts, in its table of kinds."""
    from scenarios.task_reader import TASK_KINDS

    docs = (Path(__file__).resolve().parents[1] / "docs" / "scenarios.md").read_text()
    for kind in TASK_KINDS:
        assert f"| `{kind}` |" in docs, kind
