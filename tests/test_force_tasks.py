"""Force tasks (``force``, ``internal_force``): rows on the contact wrenches.

Both controllers realize them through the internal forces of a multi-contact stance (analytic:
the Γ_i of eq. 2.86; hqp: rows on its contact-force variables at the task's priority), so
with no inequality they give the same q̈ and τ, the motion of the stack without them, and the
wrench rows at their goals.
"""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

import analytic
import hqp
from scenarios import (
    ComTask,
    ForceTask,
    InternalForceTask,
    PointContact,
    PositionTask,
    PostureTask,
    Stack,
    State,
    SurfaceContact,
    Target,
    parse_scenario,
)
from scenarios.errors import CrossWBCError, ScenarioError
from scenarios.world import WorldObject

from .helpers import random_state, robot_named

HAND = {"g1": "right_wrist_yaw_link", "talos": "arm_right_7_link"}
N_STATES = 12
FORCE_TASKS = ("squeeze", "left_load", "right_moment")


def _tasks(robot, force_priority, *, forces=True):
    feet = list(robot.soles)
    weight = robot.mass * 9.81
    tasks = [
        ComTask("com", axes="xy", priority=1, target=Target(relative=(0.02, -0.01))),
        PositionTask(
            "hand", frame=HAND[robot.name], priority=2, target=Target(relative=(0.05, -0.05, 0.1))
        ),
        PostureTask("posture", priority=5, pose="stand"),
    ]
    if forces:
        tasks += [
            InternalForceTask(
                "squeeze", contacts=feet, priority=force_priority, target=Target(absolute=[-30.0])
            ),
            ForceTask(
                "left_load",
                contact=feet[0],
                directions=["z", "x"],
                priority=force_priority + 1,
                target=Target(absolute=[0.6 * weight, 5.0]),
            ),
            ForceTask(
                "right_moment",
                contact=feet[1],
                directions=(),
                moments=["z"],
                priority=force_priority + 1,
                target=Target(absolute=[0.5]),
            ),
        ]
    return tasks


def _rel(a, b):
    return float(np.linalg.norm(a - b) / (1.0 + np.linalg.norm(b)))


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
@pytest.mark.parametrize("force_priority", [1, 3, 6])
@pytest.mark.parametrize("contact_model", ["wrench", "corners"])
def test_both_controllers_meet_force_tasks_with_the_same_command(
    robot_name, force_priority, contact_model
):
    """Above, between and below the motion levels: the same q̈ and τ (10⁻⁶ relative, as
    the equivalence tests), q̈ that of the stack without force tasks, the goals met — on the
    states where every force direction is within the κ cutoff (the others are not expected
    equal: analytic leaves such a direction out, hqp meets it at whatever torque it takes)."""
    robot = robot_named(robot_name)
    rng = np.random.default_rng(7 + force_priority)
    ana = analytic.NullSpaceController(robot)
    qp = hqp.HQPController(robot, options=hqp.HQPOptions(contact_model=contact_model))
    compared = 0
    for _ in range(N_STATES):
        q, v = random_state(robot, rng, speed=0.5)
        state = State(q, v, 0.0)
        feet = [SurfaceContact(f) for f in robot.soles]
        a = ana.compute(state, Stack(robot, _tasks(robot, force_priority), feet))
        if not all(lv.feasible for lv in a.levels if lv.tasks[0] in FORCE_TASKS):
            continue
        compared += 1
        h = qp.compute(state, Stack(robot, _tasks(robot, force_priority), feet, constraints=()))
        plain = ana.compute(state, Stack(robot, _tasks(robot, 1, forces=False), feet))
        assert h.failure is None
        assert _rel(h.qdd, a.qdd) < 1e-6
        assert _rel(h.tau, a.tau) < 1e-6
        assert _rel(a.qdd, plain.qdd) < 1e-9  # internal forces: the motion is unchanged
        assert all(lv.feasible for lv in h.levels if set(lv.tasks) & set(FORCE_TASKS))
        for cmd in (a, h):
            for name in FORCE_TASKS:
                level = cmd.level(name)
                assert np.allclose(level.achieved, level.a_ref, atol=1e-6 * robot.mass * 9.81)
    assert compared >= N_STATES // 2


@pytest.mark.parametrize("force_priority", [1, 4])
def test_a_hand_contact_with_force_tasks_gives_the_same_command(force_priority):
    """G1's feet and its left hand on a table (a point contact): the hand's force and the
    squeeze between hand and foot are internal forces of the three-contact stance; both
    controllers meet them with the same q̈ and τ."""
    robot = robot_named("g1")
    hand = "left_rubber_hand"
    table = WorldObject("table", "box", (0.4, 0.35, 0.667), (0.05, 0.4, 0.3335), collides=(hand,))
    feet = list(robot.soles)
    rng = np.random.default_rng(11 + force_priority)
    ana, qp = analytic.NullSpaceController(robot), hqp.HQPController(robot)

    def tasks():
        return [
            ComTask("com", axes="xy", priority=2, target=Target(relative=(0.01, 0.01))),
            PositionTask(
                "reach", frame="right_rubber_hand", priority=3, target=Target(relative=(0.1, 0, 0))
            ),
            ForceTask(
                "press",
                contact=hand,
                priority=force_priority,
                target=Target(absolute=[0.0, 0.0, 40.0]),
            ),
            InternalForceTask(
                "hand_foot",
                contacts=[hand, feet[0]],
                priority=force_priority + 1,
                target=Target(absolute=[5.0]),
            ),
            PostureTask("posture", priority=6, pose="stand"),
        ]

    compared = 0
    for _ in range(N_STATES):
        q, v = random_state(robot, rng, speed=0.5)
        state = State(q, v, 0.0)
        contacts = [SurfaceContact(f) for f in feet] + [PointContact(hand, touches=table)]
        a = ana.compute(state, Stack(robot, tasks(), contacts))
        if not all(lv.feasible for lv in a.levels if set(lv.tasks) & {"press", "hand_foot"}):
            continue
        compared += 1
        h = qp.compute(state, Stack(robot, tasks(), contacts, constraints=()))
        assert h.failure is None
        assert _rel(h.qdd, a.qdd) < 1e-6
        assert _rel(h.tau, a.tau) < 1e-6
        assert np.allclose(a.contact_wrenches[hand][:3], [0.0, 0.0, 40.0], atol=1e-6)
    assert compared >= N_STATES // 2


def test_a_direction_the_motion_decides_is_left_out():
    """Both soles' moments about y at their centres: their sum is the net moment about the line
    through the centres, which the motion fixes. The analytic law keeps the three internal
    directions, reports the level infeasible (κ beyond the cutoff) and no torque blows up."""
    robot = robot_named("g1")
    feet = list(robot.soles)
    state = State(robot.standing_configuration("stand"), np.zeros(robot.nv), 0.0)
    cops = [
        ForceTask(
            f"cop_{i}",
            contact=f,
            directions=(),
            moments=["x", "y"],
            about="sole",
            priority=2,
            target=Target(absolute=[0.0, 0.0]),
        )
        for i, f in enumerate(feet)
    ]
    stack = Stack(robot, [ComTask("com", axes="xy"), *cops], [SurfaceContact(f) for f in feet])
    cmd = analytic.NullSpaceController(robot).compute(state, stack)
    level = cmd.level("cop_0")
    assert level.rank == 3 and not level.feasible and "κ cutoff" in level.note
    assert np.abs(cmd.tau).max() < 2 * np.abs(robot.effort_limit).max()


def test_the_wrench_rows_are_what_the_command_reports():
    """The achieved squeeze is ½ eᵀ(f_a − f_b) of the reported wrenches (e from b to a)."""
    robot = robot_named("g1")
    feet = list(robot.soles)
    state = State(robot.standing_configuration("stand"), np.zeros(robot.nv), 0.0)
    stack = Stack(robot, _tasks(robot, 3), [SurfaceContact(f) for f in feet])
    cmd = analytic.NullSpaceController(robot).compute(state, stack)
    ctl = analytic.NullSpaceController(robot)
    ctl.kin.update(state.q, state.v)
    a, b = (ctl.kin.placement(robot.frame_id(f)).translation for f in feet)
    e = (a - b) / np.linalg.norm(a - b)
    fa, fb = cmd.contact_wrenches[feet[0]][:3], cmd.contact_wrenches[feet[1]][:3]
    assert 0.5 * e @ (fa - fb) == pytest.approx(-30.0, abs=1e-6)
    assert cmd.contact_wrenches[feet[0]][2] == pytest.approx(0.6 * robot.mass * 9.81, abs=1e-6)


def test_a_force_task_on_a_contact_not_in_force_asks_for_nothing():
    """Single support with the lifted foot's force task: no row in either controller, the
    command that of the stack without it, the level reported met."""
    robot = robot_named("g1")
    feet = list(robot.soles)
    state = State(robot.standing_configuration("stand"), np.zeros(robot.nv), 0.0)
    lifted = ForceTask("lifted", contact=feet[1], priority=2, target=Target(absolute=[0, 0, 50]))
    support = [SurfaceContact(feet[0])]
    base = [ComTask("com", axes="xy", priority=1), PostureTask("posture", priority=3)]
    for ctl in (analytic.NullSpaceController(robot), hqp.HQPController(robot)):
        with_task = ctl.compute(state, Stack(robot, [*base, lifted], support, constraints=()))
        ctl.reset()
        without = ctl.compute(state, Stack(robot, base, support, constraints=()))
        assert _rel(with_task.tau, without.tau) < 1e-9
        level = with_task.level("lifted")
        assert np.allclose(level.achieved, level.a_ref)


@pytest.mark.parametrize(
    ("make", "key"),
    [
        (lambda: ForceTask("f", contact="x", target=Target(relative=[1, 2, 3])), "target"),
        (lambda: ForceTask("f", contact="x", directions=["x", "x"]), "directions"),
        (lambda: ForceTask("f", contact="x", directions=["w"]), "directions"),
        (lambda: ForceTask("f", contact="x", directions=(), target=Target(absolute=[])), ""),
        (lambda: ForceTask("f", contact="x", about="hip"), "about"),
        (lambda: InternalForceTask("i", contacts=["a", "a"]), "contacts"),
    ],
)
def test_bad_force_tasks_say_which_argument(make, key):
    with pytest.raises(CrossWBCError) as err:
        make()
    assert key in str(err.value)


def test_sole_moments_need_a_sole():
    robot = robot_named("g1")
    task = ForceTask(
        "hand",
        contact=HAND["g1"],
        directions=(),
        moments=["x"],
        about="sole",
        target=Target(absolute=[0.0]),
    )
    with pytest.raises(CrossWBCError, match="has no sole"):
        Stack(robot, [ComTask("com"), task], [SurfaceContact(f) for f in robot.soles])


FILE = """
name = "forces"
robot = "g1"
duration = 0.1
[[contacts]]
frame = "left_ankle_roll_link"
kind = "surface"
[[contacts]]
frame = "right_ankle_roll_link"
kind = "surface"
[[tasks]]
name = "com"
kind = "com"
[[tasks]]
name = "squeeze"
kind = "internal_force"
contacts = ["left_ankle_roll_link", "right_ankle_roll_link"]
priority = 2
target = [10.0]
trajectory = { kind = "sine", amplitude = [5.0], frequency = 1.0 }
[[tasks]]
name = "cop"
kind = "force"
contact = "left_ankle_roll_link"
directions = ["z"]
moments = ["x", "y"]
about = "sole"
priority = 3
target = [150.0, 0.0, 0.0]
"""


def _parse(text):
    return parse_scenario(tomllib.loads(text), file="forces.toml")


def test_force_tasks_read_and_write_back():
    robot = robot_named("g1")
    sc = _parse(FILE)
    again = _parse(sc.to_toml())
    for s in (sc, again):
        stack = s.build_stack(robot)
        squeeze, cop = stack.task("squeeze"), stack.task("cop")
        assert squeeze.contacts == ("left_ankle_roll_link", "right_ankle_roll_link")
        assert cop.about == "sole" and cop.dim == 3
        assert [p for p, _ in stack.force_levels] == [2, 3]


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        (
            "priority = 3\ntarget = [150.0, 0.0, 0.0]",
            "priority = 3\nkp = 5.0\ntarget = [150.0, 0.0, 0.0]",
            "kp",
        ),
        ('about = "sole"', 'about = "heel"', "about"),
        ('directions = ["z"]', 'directions = "z"', "directions"),
    ],
)
def test_bad_force_task_tables_are_one_line_errors(old, new, key):
    with pytest.raises(ScenarioError) as err:
        _parse(FILE.replace(old, new))
    assert "\n" not in str(err.value) and key in str(err.value)
