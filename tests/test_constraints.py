"""Constraint items: the defaults, the registries of both controllers, and the page that
documents them (docs/constraints.md), run as written."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

import analytic
import hqp
import scenarios as sc
from hqp.layout import StepLayout
from scenarios.stack import State

from .helpers import robot_named
from .test_loop import ROOT, example


class Fence(sc.ConstraintSpec):
    """A constraint type no controller has a lowering for."""

    kind = "fence"


def _stack(robot, constraints=None):
    tasks = [sc.ComTask("com", axes="xy"), sc.PostureTask("posture", priority=2)]
    feet = [sc.SurfaceContact(f) for f in robot.soles]
    return sc.Stack(robot, tasks, feet, constraints=constraints)


def test_the_documented_example_prints_what_the_page_says(capsys):
    text = (ROOT / "docs/constraints.md").read_text()
    exec(compile(example("constraints", "docs/constraints.md"), "constraints", "exec"), {})
    out = capsys.readouterr().out
    printed = text.split("prints\n\n```text\n", 1)[1].split("\n```", 1)[0]
    assert out.strip() == printed.strip()


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
def test_a_type_without_a_lowering_is_listed_never_ignored(robot_name):
    robot = robot_named(robot_name)
    stack = _stack(robot, [*sc.default_constraints(), Fence("fence")])
    for controller in (analytic.NullSpaceController(robot), hqp.HQPController(robot)):
        said = controller.enforcement(stack)
        (fence,) = [u for u in said.unenforced if u.name == "fence"]
        assert fence.kind == "fence" and "no lowering for Fence" in fence.reason
        assert set(said.enforced) | {u.name for u in said.unenforced} == {
            c.name for c in stack.constraints
        }


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
def test_the_default_items_are_the_options_of_before(robot_name):
    """A stack without ``constraints`` holds the default items; the same items given
    explicitly, or fresh defaults, give the same torques to the last bit."""
    robot = robot_named(robot_name)
    rng = np.random.default_rng(5)
    q = robot.standing_configuration("stand")
    v = rng.normal(scale=0.2, size=robot.nv)
    state = State(q, v, 0.0)
    a = hqp.HQPController(robot).compute(state, _stack(robot))
    b = hqp.HQPController(robot).compute(state, _stack(robot, sc.default_constraints()))
    assert np.array_equal(a.tau, b.tau)
    assert [c.kind for c in _stack(robot).constraints] == [
        "contact_limits",
        "torque_limits",
        "joint_bounds",
        "support_region",
    ]


def test_without_items_hqp_is_the_equality_hierarchy():
    """No constraint item: nothing bounds the torques or the contacts, and hqp's torques are
    the analytic law's (the equivalence of docs/equivalence.md without inequalities)."""
    g1 = robot_named("g1")
    state = State(g1.standing_configuration("stand"), np.zeros(g1.nv), 0.0)
    stack = _stack(g1, ())
    assert hqp.HQPController(g1).enforcement(stack).enforced == ()
    h = hqp.HQPController(g1).compute(state, stack)
    a = analytic.NullSpaceController(g1).compute(state, stack)
    assert np.abs(h.tau - a.tau).max() <= 1e-8 * (1.0 + np.abs(a.tau).max())


def test_switched_off_contact_rows_leave_their_families_out():
    g1 = robot_named("g1")
    stack = _stack(g1, (sc.ContactLimits(cop=False, torsion=False), sc.TorqueLimits()))
    layout = StepLayout(g1, stack.contacts, stack.levels, stack.constraints, hqp.HQPOptions())
    names = [n for side in layout.names() for n in side]
    assert not any(":cop" in n or ":yaw" in n for n in names)
    assert any("friction" in n for n in names) and any(n.endswith(":tau_min") for n in names)


_FILE = """
name = "hands"
robot = "g1"
duration = 0.1
[[contacts]]
frame = "left_ankle_roll_link"
[[contacts]]
frame = "right_ankle_roll_link"
[[tasks]]
name = "com"
kind = "com"
axes = "xy"
{constraints}
"""
_HANDS = """
[[constraints]]
kind = "self_collision"
name = "hands"
pairs = [{ a = "left_rubber_hand", b = "right_rubber_hand", radius_a = 0.06 }]
"""


def _scenario(constraints: str):
    return sc.parse_scenario(tomllib.loads(_FILE.format(constraints=constraints)), file="f.toml")


def test_a_file_s_items_are_the_defaults_with_its_own_in_their_place():
    g1 = robot_named("g1")
    plain = _scenario("").build_stack(g1)
    assert [c.kind for c in plain.items] == [c.kind for c in sc.default_constraints()]
    text = _HANDS + '[[constraints]]\nkind = "torque_limits"\nenabled = false\n'
    text += '[[constraints]]\nkind = "contact_limits"\ncop_scale = 0.5\n'
    stack = _scenario(text).build_stack(g1)
    kinds = [c.kind for c in stack.items]
    assert kinds == ["contact_limits", "joint_bounds", "support_region", "self_collision"]
    assert stack.constraint("contact_limits").cop_scale == 0.5
    (pair,) = stack.constraint("hands").pairs
    assert (pair.radius_a, pair.radius_b) == (0.06, 0.05)


def test_a_file_s_items_are_written_back_as_read():
    text = _HANDS + '[[constraints]]\nkind = "support_region"\nenabled = false\n'
    first = _scenario(text)
    again = sc.parse_scenario(tomllib.loads(first.to_toml()), file="g.toml")
    g1 = robot_named("g1")
    a, b = first.build_stack(g1), again.build_stack(g1)
    assert [type(c) for c in a.items] == [type(c) for c in b.items]
    assert b.constraint("hands").pairs == a.constraint("hands").pairs


@pytest.mark.parametrize(
    ("text", "key", "words"),
    [
        ('[[constraints]]\nkind = "self_colision"', "constraints[0].kind", "self_collision"),
        ('[[constraints]]\nkind = "torque_limits"\nscale = 1', "constraints[0].scale", ""),
        ('[[constraints]]\nkind = "support_region"\nscale = 2.0', "constraints[0].scale", "(0, 1]"),
        ('[[constraints]]\nkind = "joint_bounds"\nposition = "no"', "constraints[0].position", ""),
        (
            '[[constraints]]\nkind = "torque_limits"\n[[constraints]]\nkind = "torque_limits"',
            "constraints[1].kind",
            "twice",
        ),
        ('[[constraints]]\nkind = "self_collision"\npairs = []', "constraints[0]", "pairs"),
    ],
)
def test_bad_constraint_tables_are_one_line_errors(text, key, words):
    with pytest.raises(sc.ScenarioError) as err:
        _scenario(text)
    message = str(err.value)
    assert "\n" not in message and key in message and words in message


def test_the_dissertation_s_constraint_tasks_may_be_constraint_items():
    """``joint_limits`` and ``obstacle`` in [[constraints]] read as in [[tasks]], hold in
    every phase, are written back, and give the torques of the same tasks in [[tasks]]."""
    ball = (
        '[[constraints]]\nkind = "obstacle"\nname = "ball"\nframes = ["right_rubber_hand"]\n'
        "sphere = { centre = [0.4, -0.2, 0.9], radius = 0.08 }\ndeceleration = 2.0\n"
        '[[constraints]]\nkind = "joint_limits"\nname = "limits"\nmargin = 0.2\n'
    )
    item = _scenario(ball)
    g1 = robot_named("g1")
    stack = item.build_stack(g1)
    assert stack.constraint("ball").deceleration == 2.0
    assert [o.name for o in item.obstacles] == ["obstacle_ball"]
    again = sc.parse_scenario(tomllib.loads(item.to_toml()), file="g.toml")
    assert [c.name for c in again.build_stack(g1).constraints] == [
        c.name for c in stack.constraints
    ]
    as_tasks = (
        _scenario("")
        .to_toml()
        .replace("[[tasks]]", ball.replace("constraints", "tasks") + "[[tasks]]", 1)
    )
    tasks = sc.parse_scenario(tomllib.loads(as_tasks), file="h.toml").build_stack(g1)
    state = State(g1.standing_configuration("stand"), np.zeros(g1.nv), 0.0)
    for make in (analytic.NullSpaceController, hqp.HQPController):
        a, b = make(g1).compute(state, stack), make(g1).compute(state, tasks)
        assert np.array_equal(a.tau, b.tau)


def test_a_constraint_named_as_a_task_is_refused():
    text = '[[constraints]]\nkind = "joint_limits"\nname = "com"\n'
    with pytest.raises(sc.ScenarioError, match="constraints"):
        _scenario(text)
