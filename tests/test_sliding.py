"""A sliding contact (a hand on a wall, hybrid force/position control 2.68): one constrained
row along the wall's normal, a normal force the QP keeps above ``min_force``, the motion along
the wall a position task's on two axes."""

from __future__ import annotations

import numpy as np
import pytest

import analytic
import hqp
from scenarios import (
    ComTask,
    ForceTask,
    PositionTask,
    PostureTask,
    SlidingContact,
    Stack,
    State,
    SurfaceContact,
    Target,
)
from scenarios.errors import CrossWBCError
from scenarios.kinematics import Kinematics
from scenarios.sim import scene_geoms
from scenarios.world import WorldObject

from .helpers import random_state, robot_named

HAND = "right_rubber_hand"
# A wall in front of G1 (its local z, the normal, is −x: facing the robot).
WALL = WorldObject(
    "wall",
    "plane",
    (1.0, 1.0),
    (0.30, 0.0, 1.0),
    orientation=(0.0, -np.pi / 2, 0.0),
    collides=(HAND,),
)


def _rel(a, b):
    return float(np.linalg.norm(a - b) / (1.0 + np.linalg.norm(b)))


def test_a_hand_on_a_wall_is_bound_off_the_feet_and_gets_its_contact_sphere():
    """Bound, the hand is no foot (the support polygon is the feet's), and the simulation
    makes it touch the wall through one sphere at its frame origin, where the controllers
    apply its force, not through the hand's meshes."""
    robot = robot_named("g1")
    contact = SlidingContact(HAND, touches=WALL).bind(robot)
    assert isinstance(contact, SlidingContact)
    assert not contact.on_foot
    feet = [SurfaceContact(f).bind(robot) for f in robot.soles]
    objects, spheres = scene_geoms(robot, [WALL], [*feet, contact], 1.0)
    assert objects[0].bodies == () and objects[0].spheres == (0,)
    origin = robot.pin_model.frames[robot.frame_id(HAND)].placement.translation
    assert np.allclose(spheres[0][1], origin)


def test_a_sliding_contact_needs_a_normal_fixed_in_the_world():
    robot = robot_named("g1")
    with pytest.raises(CrossWBCError, match="needs a normal fixed in the world"):
        SlidingContact(
            HAND, touches=WorldObject("ball", "sphere", (0.2,), (0.3, 0, 1), collides=(HAND,))
        ).bind(robot)


def test_its_row_and_wrench_are_the_normal_components_of_the_point():
    """Js's row is nᵀ of the point's rows (J and J̇v); its force f is the wrench [f n; 0]."""
    robot = robot_named("g1")
    kin = Kinematics(robot)
    rng = np.random.default_rng(3)
    kin.update(*random_state(robot, rng, speed=0.5))
    sliding = SlidingContact(HAND, touches=WALL).bind(robot)
    n = WALL.normal()
    fid = robot.frame_id(HAND)
    assert np.allclose(sliding.jacobian(kin), n @ kin.jacobian(fid)[:3])
    assert np.allclose(sliding.drift(kin), n @ kin.drift(fid)[:3])
    G = sliding.wrench_basis(sliding.rotation(kin))
    assert np.allclose(G[:, 0], [*n, 0, 0, 0])


def _tasks(push_priority):
    return [
        ComTask("com", axes="xy", priority=1, target=Target(relative=(0.01, 0.0))),
        PositionTask("slide", frame=HAND, axes="yz", priority=2, target=Target(relative=(0.05, 0))),
        ForceTask(
            "push",
            contact=HAND,
            directions=[[-1.0, 0.0, 0.0]],
            priority=push_priority,
            target=Target(absolute=[20.0]),
        ),
        PostureTask("posture", priority=5, pose="stand"),
    ]


@pytest.mark.parametrize("push_priority", [1, 3])
def test_both_controllers_push_and_slide_with_the_same_command(push_priority):
    """Feet flat, the hand sliding on the wall with a 20 N push along its normal: the same q̈
    and τ (10⁻⁶ relative, as the equivalence tests), the push met, the hand's normal motion
    constrained and its motion along the wall the slide task's."""
    robot = robot_named("g1")
    rng = np.random.default_rng(5 + push_priority)
    ana, qp = analytic.NullSpaceController(robot), hqp.HQPController(robot)
    kin = Kinematics(robot)
    compared = 0
    for _ in range(10):
        q, v = random_state(robot, rng, speed=0.5)
        state = State(q, v, 0.0)
        contacts = [SurfaceContact(f) for f in robot.soles] + [SlidingContact(HAND, touches=WALL)]
        a = ana.compute(state, Stack(robot, _tasks(push_priority), contacts))
        if not a.level("push").feasible:
            continue
        compared += 1
        h = qp.compute(state, Stack(robot, _tasks(push_priority), contacts, constraints=()))
        assert h.failure is None
        assert _rel(h.qdd, a.qdd) < 1e-6
        assert _rel(h.tau, a.tau) < 1e-6
        kin.update(q, v)
        bound = contacts[-1].bind(robot)
        for cmd in (a, h):
            assert np.allclose(cmd.contact_wrenches[HAND], [-20.0, 0, 0, 0, 0, 0], atol=1e-6)
            normal = bound.jacobian(kin) @ cmd.qdd + bound.drift(kin)
            assert abs(normal[0]) < 1e-8
    assert compared >= 5


def test_the_qp_keeps_the_normal_force_above_its_minimum():
    """A push asked below ``min_force``: hqp holds the hand's normal force at the minimum
    (its ``:normal`` row active) and reports the push level as kept from its goal."""
    robot = robot_named("g1")
    q, v = random_state(robot, np.random.default_rng(2), speed=0.0)
    contacts = [SurfaceContact(f) for f in robot.soles] + [
        SlidingContact(HAND, touches=WALL, min_force=5.0)
    ]
    tasks = _tasks(3)
    tasks[2] = ForceTask(
        "push", contact=HAND, directions=[[-1.0, 0, 0]], priority=3, target=Target(absolute=[1.0])
    )
    cmd = hqp.HQPController(robot).compute(State(q, v, 0.0), Stack(robot, tasks, contacts))
    assert cmd.failure is None
    assert cmd.contact_wrenches[HAND][0] == pytest.approx(-5.0, abs=1e-6)
    assert f"{HAND}:normal" in cmd.level("push").blocked_by


def test_a_position_task_on_two_axes_has_those_rows():
    robot = robot_named("g1")
    kin = Kinematics(robot)
    kin.update(*random_state(robot, np.random.default_rng(4), speed=0.5))
    terms = []
    for axes in ("xyz", "zy"):
        task = PositionTask("p", frame=HAND, axes=axes)
        task.bind(robot)
        terms.append(task.evaluate(kin, 0.0))
    full, yz = terms
    assert yz.J.shape[0] == 2
    assert np.allclose(yz.J, full.J[[1, 2]]) and np.allclose(yz.x, full.x[[1, 2]])
    with pytest.raises(CrossWBCError, match="axes"):
        PositionTask("p", frame=HAND, axes="xw")
