"""Level 0 without a solution: its inequality families are relaxed in order, least first."""

from __future__ import annotations

import numpy as np

import hqp
from hqp.inequalities import Inequalities
from hqp.relax import ORDER, least_violation
from hqp.solvers import make_backend
from scenarios.contacts import friction_usage

from .helpers import robot_named
from .test_hqp import four_level_stack, standing


def _rows(C, lower, upper, groups):
    names = [f"row{i}" for i in range(len(lower))]
    return Inequalities(
        np.array(C, float),
        np.array(lower, float),
        np.array(upper, float),
        lambda: (names, names),
        groups,
    )


def test_the_softer_family_gives_way():
    """x ≤ 1 (torque) against x ≥ 3 (joint): the joint row moves by 2, the torque row holds;
    the equality y = x is kept and the unrelated row 0 ≤ y is untouched."""
    ineq = _rows(
        [[1, 0], [1, 0], [0, 1]],
        [-np.inf, 3.0, 0.0],
        [1.0, np.inf, np.inf],
        {"torque": slice(0, 1), "joint": slice(1, 2), "contact": slice(2, 3)},
    )
    E, e = np.array([[1.0, -1.0]]), np.zeros(1)
    relax = least_violation(E, e, ineq, make_backend("quadprog"))
    assert ORDER.index("torque") < ORDER.index("joint")
    assert [name for name, _ in relax.relaxed] == ["row1"]
    assert abs(relax.relaxed[0][1] - 2.0) < 1e-6
    assert relax.ineq.upper[0] == 1.0 and relax.ineq.lower[2] == 0.0
    assert relax.ineq.lower[1] < 1.0 + 1e-5  # x = 1 is feasible now


def test_impossible_normal_force_relaxes_only_the_contact_rows():
    """10 kN asked of the floor: beyond every torque limit. The normal-force rows give way,
    the torque limits and the friction cones still hold, and the report says so."""
    g1 = robot_named("g1")
    stack = four_level_stack(g1, min_force=5000.0, friction=0.5)
    ctrl = hqp.HQPController(g1)
    cmd = ctrl.compute(standing(g1), stack)
    assert cmd.failure is not None and "relaxed" in cmd.failure and ":normal" in cmd.failure
    assert ":tau" not in cmd.failure.split("relaxed", 1)[1]
    level0 = cmd.levels[0]
    assert not level0.feasible and level0.status.startswith("relaxed")
    assert np.all(np.abs(cmd.tau) <= g1.effort_limit + 1e-9)
    for contact in stack.contacts:
        w = cmd.contact_wrenches[contact.frame]
        assert w[2] > 0.0
        assert friction_usage(contact, w, np.array([0.0, 0.0, 1.0])) <= 1.0 + 1e-6
