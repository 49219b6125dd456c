"""Constraint items: the defaults, the registries of both controllers, and the page that
documents them (docs/constraints.md), run as written."""

from __future__ import annotations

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
