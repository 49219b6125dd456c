"""With no inequality active, the HQP cascade (Gauss energy then ‖τ‖² as its last levels)
reproduces Sentis's analytic null-space controller: same q̈ and τ.

Random states (joints within limits, any base orientation and velocity), in double support,
single support and free flight; also with a rank-deficient lower level (a 6D hand pose below
a conflicting hand position, no posture task: the Gauss level then decides the rest).
"""

from __future__ import annotations

import numpy as np
import pytest

import analytic  # an import error here must fail the suite, not skip the key test
import hqp
from scenarios import (
    ComTask,
    EffortTask,
    Gains,
    OrientationTask,
    PoseTask,
    PositionTask,
    PostureTask,
    Stack,
    State,
    SurfaceContact,
    Target,
    balance_tasks,
)

from .helpers import random_state, robot_named

HAND = {"g1": "right_wrist_yaw_link", "talos": "arm_right_7_link"}
TORSO = {"g1": "torso_link", "talos": "torso_2_link"}
N_STATES = 20


def _tasks(robot, kind):
    hand, torso = HAND[robot.name], TORSO[robot.name]
    if kind == "four_levels":
        return [
            ComTask("com", axes="xy", priority=1, target=Target(relative=(0.02, -0.01))),
            PositionTask(
                "hand", frame=hand, priority=2, target=Target(relative=(0.05, -0.05, 0.1))
            ),
            OrientationTask("torso", frame=torso, priority=3),
            PostureTask("posture", priority=4, pose="stand"),
        ]
    if kind == "balance":  # the recommended balance level: COG and momentum damping
        return [
            *balance_tasks(priority=1, target=Target(relative=(0.02, -0.01, 0.0))),
            PositionTask(
                "hand", frame=hand, priority=2, target=Target(relative=(0.05, -0.05, 0.1))
            ),
            PostureTask("posture", priority=3, pose="stand"),
        ]
    if kind == "effort":  # the effort criterion (4.44) as the lowest posture
        return [
            ComTask("com", axes="xy", priority=1, target=Target(relative=(0.02, -0.01))),
            PositionTask(
                "hand", frame=hand, priority=2, target=Target(relative=(0.05, -0.05, 0.1))
            ),
            EffortTask("effort", priority=3, gains=Gains(kp=5.0), model="gravity"),
        ]
    # Rank-deficient: the pose's translation rows are already decided by "hand" above
    # (and conflict with them: another target), so level 3 has rank 3 of 6.
    return [
        ComTask("com", axes="xy", priority=1),
        PositionTask("hand", frame=hand, priority=2, target=Target(relative=(0.05, 0.0, 0.1))),
        PoseTask(
            "hand_pose",
            frame=hand,
            priority=3,
            target=Target(relative=(0.0, 0.1, 0.0, 0.2, 0.0, 0.0)),
        ),
        OrientationTask("torso", frame=torso, priority=4),
    ]


def _contacts(robot, support):
    feet = [SurfaceContact(f) for f in robot.soles]
    return {"double": feet, "single": feet[:1], "free": []}[support]


def rel(a, b):
    return float(np.linalg.norm(a - b) / (1.0 + np.linalg.norm(b)))


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
@pytest.mark.parametrize("support", ["double", "single", "free"])
@pytest.mark.parametrize("kind", ["four_levels", "rank_deficient", "effort", "balance"])
def test_hqp_reproduces_the_analytic_controller(robot_name, support, kind):
    robot = robot_named(robot_name)
    rng = np.random.default_rng(hash((robot_name, support, kind)) % 2**32)
    ana = analytic.NullSpaceController(robot)
    cascade = hqp.HQPController(robot)  # its stacks hold no constraint item
    worst_qdd = worst_tau = 0.0
    for _ in range(N_STATES if robot_name == "g1" else N_STATES // 2):
        q, v = random_state(robot, rng, speed=0.5)
        state = State(q, v, 0.0)
        # Fresh stacks: each task anchors its relative target at its first evaluation.
        a = ana.compute(state, Stack(robot, _tasks(robot, kind), _contacts(robot, support)))
        h = cascade.compute(
            state, Stack(robot, _tasks(robot, kind), _contacts(robot, support), constraints=())
        )
        assert h.failure is None
        worst_qdd = max(worst_qdd, rel(h.qdd, a.qdd))
        worst_tau = max(worst_tau, rel(h.tau, a.tau))
        if kind == "rank_deficient":
            assert h.level("hand_pose").rank == 3
    assert worst_qdd < 1e-6, worst_qdd
    assert worst_tau < 1e-6, worst_tau


def test_equivalence_holds_with_the_inequalities_on_when_none_binds():
    """Standing with modest tasks: every inequality family on, none active — the fast path
    is taken and the command still equals the analytic one."""
    g1 = robot_named("g1")
    q = g1.standing_configuration("stand")
    state = State(q, np.zeros(g1.nv), 0.0)

    def tasks():
        return [
            ComTask("com", axes="xy", priority=1),
            PositionTask(
                "hand", frame=HAND["g1"], priority=2, target=Target(relative=(0.02, 0, 0))
            ),
            OrientationTask("torso", frame=TORSO["g1"], priority=3),
            PostureTask("posture", priority=4, pose="stand"),
        ]

    ctrl = hqp.HQPController(g1)
    h = ctrl.compute(state, Stack(g1, tasks(), _contacts(g1, "double")))
    a = analytic.NullSpaceController(g1).compute(state, Stack(g1, tasks(), _contacts(g1, "double")))
    assert h.active == () and ctrl.last.path == "fast"
    assert rel(h.qdd, a.qdd) < 1e-6 and rel(h.tau, a.tau) < 1e-6


@pytest.mark.parametrize("regularization", ["qdd", "tau_weighted", "force"])
def test_other_regularizations_break_the_equivalence(regularization):
    """Documented: only Gauss-then-τ reproduces Γ; the others choose another q̈/τ in the
    tasks' null space (here no posture task, so that null space is large)."""
    g1 = robot_named("g1")
    rng = np.random.default_rng(7)
    q, v = random_state(g1, rng, speed=0.5)
    state = State(q, v, 0.0)
    opts = hqp.HQPOptions(regularization=regularization)
    h = hqp.HQPController(g1, options=opts).compute(
        state, Stack(g1, _tasks(g1, "rank_deficient"), _contacts(g1, "double"), constraints=())
    )
    a = analytic.NullSpaceController(g1).compute(
        state, Stack(g1, _tasks(g1, "rank_deficient"), _contacts(g1, "double"))
    )
    assert rel(h.tau, a.tau) > 1e-3
