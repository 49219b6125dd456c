"""Stacks and scenarios written back to TOML (:mod:`scenarios.toml_writer`): reading the text
gives the same scenario, whose stacks return the same torques, bit for bit, on the same
states; what the file form cannot say is refused by name."""

from __future__ import annotations

import math
import tomllib
from dataclasses import fields

import numpy as np
import pytest

import scenarios as sc
from analytic import NullSpaceController
from hqp import HQPController
from scenarios.scenario import Scenario, scenario_table
from scenarios.stack import stack_toml
from scenarios.toml_writer import dumps

from .helpers import robot_named


def _states(robot, q0: np.ndarray, times) -> list[sc.State]:
    """The start state, then states off it (joints ±0.05 rad, velocities) at later times."""
    rng = np.random.default_rng(7)
    out = [sc.State(q0, np.zeros(robot.nv), 0.0)]
    for t in times:
        q = q0.copy()
        q[7:] = np.clip(q[7:] + rng.uniform(-0.05, 0.05, robot.n), robot.q_min, robot.q_max)
        out.append(sc.State(q, 0.2 * rng.normal(size=robot.nv), t))
    return out


def _torques(robot, make_stack, view, states) -> list[np.ndarray]:
    """τ of both controllers along ``states`` on a new stack (``view(stack, t)``: the stack
    in force at t)."""
    out = []
    for controller in (NullSpaceController(robot), HQPController(robot)):
        stack = make_stack()
        for state in states:
            out.append(controller.compute(state, view(stack, state.t)).tau)
    return out


def _same(a: list[np.ndarray], b: list[np.ndarray]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("name", sc.library_names())
def test_every_library_scenario_reads_back_the_same(name):
    scenario = sc.load_scenario(name)
    text = scenario.to_toml()
    again = sc.parse_scenario(tomllib.loads(text), file=scenario.file)
    for f in fields(Scenario):
        if f.name not in ("_task_builders", "_constraint_builder"):  # builders: by their tables
            assert getattr(again, f.name) == getattr(scenario, f.name), f.name
    assert scenario_table(again) == scenario_table(scenario)
    assert again.to_toml() == text  # a fixed point
    robot = scenario.load_robot()
    state0 = scenario.initial_state(robot)
    states = _states(robot, state0.q, (0.3 * scenario.duration, 0.7 * scenario.duration))
    _same(
        _torques(robot, lambda: scenario.build_stack(robot), scenario.stack_at, states),
        _torques(robot, lambda: again.build_stack(robot), again.stack_at, states),
    )


def _g1_stack(robot) -> sc.Stack:
    """Every kind, goal and option the file form has, on G1."""
    feet = [sc.SurfaceContact(f, friction=0.7, min_force=5.0) for f in sorted(robot.soles)]
    sphere = sc.Sphere(
        centre=(0.45, -0.3, 1.0),
        radius=0.08,
        velocity=(-0.05, 0.0, 0.0),
        amplitude=(0.0, 0.02, 0.0),
        frequency=0.5,
    )
    tasks = [
        sc.JointLimitsTask("limits", joints=["right_elbow_joint"], margin=0.2, lock_offset=0.1),
        sc.ObstacleTask("ball", frames=["right_rubber_hand"], sphere=sphere, safety=0.04),
        sc.ComTask(
            "cog",
            axes="xy",
            priority=1,
            gains=sc.Gains(kp=250.0, kv=30.0),
            trajectory=sc.Sine(amplitude=(0.01, 0.0), frequency=0.7, phase=0.3, ramp=0.2),
            law="pd",
        ),
        sc.AngularMomentumTask("momentum", priority=1, target=sc.Target(absolute=(0.0, 0.0, 0.1))),
        sc.ComTask("height", axes="z", priority=2, bound=sc.Bound(lower=(0.3,), upper=(math.inf,))),
        sc.PositionTask(
            "hand",
            frame="right_rubber_hand",
            priority=3,
            weight=2.5,
            gains=sc.Gains(kp=40.0, vmax=0.4, amax=3.0),
            target=sc.Target(relative=(0.1, -0.05, 0.08)),
            trajectory=sc.Sine(amplitude=(0.0, 0.0, 0.02), frequency=1.0, centre=(0.0, 0.0, 0.01)),
        ),
        sc.OrientationTask(
            "torso", frame="torso_link", priority=3, target=sc.Target(absolute=(0.0, 0.05, 0.0))
        ),
        sc.GazeTask(
            "gaze",
            frame="torso_link",
            axis="x",
            priority=4,
            target=sc.Target(absolute=(2.0, -0.5, 1.0)),
        ),
        sc.PoseTask(
            "left",
            frame="left_rubber_hand",
            priority=4,
            target=sc.Target(relative=(0.0, 0.05, 0.0, 0.0, 0.0, 0.1)),
            trajectory=sc.Waypoints(
                times=(0.0, 0.5, 1.0),
                points=((0.0,) * 6, (0.0, 0.02, 0.0, 0.0, 0.0, 0.0), (0.0,) * 6),
            ),
        ),
        sc.PostureTask(
            "waist",
            joints=["waist_yaw_joint", "waist_pitch_joint"],
            priority=5,
            pose={"waist_yaw_joint": 0.1},
        ),
        sc.SwitchingPostureTask(
            "switch",
            priority=6,
            gains=sc.Gains(kp=20.0),
            rule=sc.PoseSwitch(
                "right_rubber_hand", 0.9, below="crouch", above="stand", hysteresis=0.02
            ),
        ),
        sc.EffortTask(
            "effort",
            priority=7,
            weights={"left_knee_joint": 2.0},
            supports=feet[:1],
            gains=sc.Gains(kp=50.0, vmax=2.0),
        ),
    ]
    return sc.Stack(robot, tasks, feet)


def _talos_stack(robot) -> sc.Stack:
    feet = [sc.SurfaceContact(f) for f in sorted(robot.soles)]
    tasks = [
        *sc.balance_tasks(priority=1, com_kp=300.0, target=sc.Target(relative=(0.01, 0.0, -0.02))),
        sc.PositionTask(
            "gripper",
            frame="gripper_left_base_link",
            priority=2,
            target=sc.Target(relative=(0.05, 0.0, 0.1)),
        ),
        sc.PostureTask("posture", priority=3, gains=sc.Gains(kp=30.0), pose="stand"),
    ]
    return sc.Stack(robot, tasks, [feet[0], sc.PointContact(feet[1].frame, friction=0.5)])


STACKS = {"g1-every-kind": ("g1", _g1_stack), "talos-balance": ("talos", _talos_stack)}


@pytest.mark.parametrize("case", STACKS.values(), ids=STACKS)
def test_a_python_stack_reads_back_with_the_same_torques(case, tmp_path):
    robot_name, build = case
    robot = robot_named(robot_name)
    stack = build(robot)
    path = sc.write_scenario(stack, tmp_path / "mine.toml", name="mine", duration=1.0)
    scenario = sc.load_scenario(path)  # the whole check, every name against the robot
    assert scenario.robot_spec == robot_name
    assert [t.name for t in scenario.build_stack(robot).tasks] == [t.name for t in stack.tasks]
    q0 = robot.standing_configuration("stand")
    states = _states(robot, q0, (0.25, 0.6))
    _same(
        _torques(robot, lambda: build(robot), lambda s, t: s, states),
        _torques(robot, lambda: scenario.build_stack(robot), scenario.stack_at, states),
    )
    assert stack.to_toml(name="mine", duration=1.0) == path.read_text()


def test_what_the_file_form_cannot_say_is_refused_by_name(g1):
    feet = [sc.SurfaceContact(f) for f in g1.soles]
    callable_rule = sc.SwitchingPostureTask("s", rule=lambda kin: "stand", poses=("stand",))
    with pytest.raises(sc.InvalidInput, match=r"task 's'.*PoseSwitch"):
        sc.Stack(g1, [callable_rule], feet).to_toml(name="x", duration=1.0)
    own = sc.Sole("left_ankle_roll_link", (-0.1, 0.1), (-0.03, 0.03), -0.035)
    soles = [sc.SurfaceContact("left_ankle_roll_link", sole=own)]
    text = sc.Stack(g1, [sc.ComTask("c")], soles).to_toml(name="x", duration=1.0)
    assert sc.parse_scenario(tomllib.loads(text)).contacts[0].sole == own  # a rectangle
    other = sc.Sole("right_ankle_roll_link", (-0.1, 0.1), (-0.03, 0.03), -0.035)
    soles = [sc.SurfaceContact("left_ankle_roll_link", sole=other)]
    with pytest.raises(sc.InvalidInput, match="'left_ankle_roll_link' has a sole rectangle"):
        sc.Stack(g1, [sc.ComTask("c")], soles).to_toml(name="x", duration=1.0)
    effort = sc.EffortTask(supports=feet)
    with pytest.raises(sc.InvalidInput, match="supports"):
        sc.Stack(g1, [effort], feet[:1]).to_toml(name="x", duration=1.0)


def test_strings_keys_and_numbers_survive_toml():
    table = {
        "description": 'quote " backslash \\ tab \t newline \n DEL \x7f bell \x07 é 🦾',
        "numbers": [0.1, 1e-300, 5e-324, 1e16, -0.0, math.inf, -math.inf, 3, True],
        "tasks": [{"name": "a b", "pose": {"odd key.x": 0.25, "plain_key": -1.5}}],
        "world": {"friction": 0.3333333333333333},
    }
    back = tomllib.loads(dumps(table))
    assert back == table
    assert math.copysign(1.0, back["numbers"][4]) < 0  # -0.0 stays negative


def test_a_stack_toml_has_the_documented_form(g1):
    stack = sc.Stack(g1, [*sc.balance_tasks()], [sc.SurfaceContact(f) for f in sorted(g1.soles)])
    text = stack_toml(stack, name="stand", duration=2.0, initial_pose={"left_knee_joint": 0.7})
    raw = tomllib.loads(text)
    assert raw["robot"] == "g1" and raw["initial_pose"] == {"joints": {"left_knee_joint": 0.7}}
    assert [t["kind"] for t in raw["tasks"]] == ["com", "angular_momentum"]
    assert raw["world"] == {"friction": 1.0} and raw["hqp"] == {"hierarchy": "robust"}
    assert "[[contacts]]" in text and "[[tasks]]" in text and 'robot = "g1"' in text


def test_a_robot_from_a_urdf_is_written_by_its_path(g1, tmp_path):
    """A built-in robot, loaded by name or by its own file, is written as its name (the
    loader recognizes a built-in's text); any other URDF by its path and base link."""
    from scenarios.toml_writer import robot_spec

    from .biped import STAND, write_biped

    assert robot_spec(g1) == "g1"
    assert robot_spec(sc.load_robot(urdf=g1.urdf_path, base_link=g1.base_link)) == "g1"
    path = write_biped(tmp_path)
    robot = sc.load_robot(urdf=path, standing=STAND)
    assert robot_spec(robot) == {"urdf": str(path.resolve()), "base_link": robot.base_link}
