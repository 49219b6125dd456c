"""An obstacle task's sphere as a world object (``sphere = { object = NAME, ... }``): the
file form and its errors, the MuJoCo body the task moves, and that the robot can touch it."""

from __future__ import annotations

import importlib.resources
import tomllib

import mujoco
import numpy as np
import pytest

from scenarios.constraints import ObstacleTask
from scenarios.errors import ScenarioError
from scenarios.kinematics import Kinematics
from scenarios.mjcf import OBSTACLE_BIT, OBSTACLE_MARGIN
from scenarios.toml_reader import load_scenario, parse_scenario

LIBRARY = importlib.resources.files("scenarios.library").joinpath("obstacle.toml").read_text()
HAND = "right_rubber_hand"


def _parse(text: str = LIBRARY):
    return parse_scenario(tomllib.loads(text), file="o.toml")


def _obstacle(scenario) -> ObstacleTask:
    return next(t for t in scenario.build_tasks() if isinstance(t, ObstacleTask))


def test_the_sphere_is_the_world_object_and_reads_back_the_same():
    scenario = _parse()
    (ball,) = scenario.objects
    sphere = _obstacle(scenario).sphere
    assert sphere.object == "ball" and _obstacle(scenario).body == "ball"
    assert sphere.centre == ball.position and sphere.radius == pytest.approx(0.08)
    assert scenario.obstacles == () and scenario.moving_objects == ("ball",)
    again = _parse(scenario.to_toml())
    assert again.objects == scenario.objects
    assert _obstacle(again).sphere == sphere


@pytest.mark.parametrize(
    ("edit", "key", "words"),
    [
        (('object = "ball", amplitude', 'object = "bal", amplitude'), "sphere.object", "ball"),
        (
            ('object = "ball", amplitude', 'object = "ball", radius = 0.1, amplitude'),
            "sphere.radius",
            "keys",
        ),
        (
            ('kind = "sphere"\nsize = [0.16]', 'kind = "box"\nsize = [0.16, 0.16, 0.16]'),
            "sphere.object",
            "sphere",
        ),
        (
            (
                'frame = "left_ankle_roll_link"\n',
                'frame = "left_ankle_roll_link"\nobject = "ball"\n',
            ),
            "contacts[0].object",
            "no obstacle task moves",
        ),
    ],
)
def test_file_errors_name_the_key(edit, key, words):
    assert edit[0] in LIBRARY
    with pytest.raises(ScenarioError) as err:
        _parse(LIBRARY.replace(*edit, 1))
    assert err.value.key.endswith(key)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_the_task_moves_the_object_and_the_robot_can_touch_it():
    """The ball is the mocap body of the task's path (an obstacle sphere's margin and gap,
    colliding with every robot geom); put against the hand, MuJoCo pushes the hand away."""
    scenario = load_scenario("obstacle")
    robot = scenario.load_robot()
    sim = scenario.make_simulator(robot)
    m = sim.model
    body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "ball")
    geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "ball")
    assert m.body_mocapid[body] == 0 and m.nmocap == 1  # no second sphere of the task's own
    assert m.geom_contype[geom] == OBSTACLE_BIT and m.geom_gap[geom] == OBSTACLE_MARGIN
    assert m.geom_size[geom][0] == pytest.approx(0.08)
    kin = Kinematics(robot)
    state = sim.state
    kin.update(state.q, state.v)
    hand = kin.placement(robot.frame_id(HAND)).translation.copy()
    sim.move_obstacle("ball", hand + [0.07, 0.0, 0.0])  # into the hand from the front
    mujoco.mj_forward(m, sim.data)
    assert sim.obstacle_distance("ball") < 0
    push = sim.contact_wrenches({HAND: hand})[HAND][:3]
    assert push[0] < -1.0  # on the robot, away from the ball
    np.testing.assert_allclose(sim.data.mocap_pos[0], hand + [0.07, 0.0, 0.0])
