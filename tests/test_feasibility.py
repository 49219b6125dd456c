"""Feasibility flags and level statuses (dissertation 3.41–3.42, 5.25–5.26): κ measures
feasibility, not units; both controllers report the same κ and the same status words."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from analytic import NullSpaceController
from hqp import HQPController
from scenarios import (
    AngularMomentumTask,
    ComTask,
    Gains,
    LevelStatus,
    OrientationTask,
    PointContact,
    PoseTask,
    PositionTask,
    PostureTask,
    Stack,
    State,
    SurfaceContact,
    Target,
    balance_tasks,
)
from scenarios.feasibility import assess, condition, unit_scaling

from .helpers import robot_named

HANDS = {"g1": "right_rubber_hand", "talos": "gripper_right_joint"}
RIGHT_LEG_PITCH = {  # hip pitch, knee, ankle pitch
    "g1": ("right_hip_pitch_joint", "right_knee_joint", "right_ankle_pitch_joint"),
    "talos": ("leg_right_3_joint", "leg_right_4_joint", "leg_right_5_joint"),
}
EPS = np.finfo(float).eps
# The statuses from a level's structure; hqp's solve may override them (blocked, relaxed).
STRUCTURAL = (LevelStatus.SOLVED, LevelStatus.RANK_DEFICIENT, LevelStatus.INFEASIBLE)


def _standing(robot):
    pose = "stand" if "stand" in robot.poses else None
    q = robot.standing_configuration(pose) if pose else robot.standing_configuration()
    return State(q, np.zeros(robot.nv), 0.0)


def _readme_stack(robot, balance=None, hand=PositionTask):
    """The README's stack: balance (COG xyz + angular momentum), a hand, the posture."""
    balance = balance_tasks(priority=1) if balance is None else balance
    return Stack(
        robot,
        [
            *balance,
            hand("hand", frame=HANDS[robot.name], priority=2),
            PostureTask("posture", priority=3, gains=Gains(kp=30.0)),
        ],
        contacts=[SurfaceContact(frame) for frame in robot.soles],
    )


def _both(robot, state, stack):
    return [c.compute(state, stack) for c in (NullSpaceController(robot), HQPController(robot))]


def _task_levels(cmd):
    return {lv.priority: lv for lv in cmd.levels if lv.priority > 0 and not lv.regularization}


def _close(a: float, b: float, kappa: float) -> bool:
    """Equal to rounding: the eigenvalues of a Gram matrix carry ~κ²·ε relative error."""
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= 1e4 * EPS * kappa**2 * max(abs(a), abs(b))


# -- the README's stack at a plain stand --------------------------------------------------------
@pytest.mark.parametrize("name", ["g1", "talos"])
def test_the_readme_stack_standing_is_feasible_in_both_controllers(name):
    """COG + momentum mix m/s² and N·m: unscaled, κ(Λ*⁻¹) was 162 (G1) and 1.3e3 (Talos),
    and the posture and hqp's regularization levels were flagged on every step."""
    robot = robot_named(name)
    for cmd in _both(robot, _standing(robot), _readme_stack(robot)):
        for lv in cmd.levels:
            assert lv.feasible, (lv.priority, lv.tasks, lv.note)
        balance = cmd.level("balance")
        assert balance.status is LevelStatus.SOLVED and balance.cond_Lambda_inv < 20.0
        posture = cmd.level("posture")
        assert posture.rank < robot.n and posture.rank == posture.available
        assert posture.status in (LevelStatus.RANK_DEFICIENT, LevelStatus.BLOCKED)
        assert f"rank {posture.rank} of {robot.n} (supports and levels above)" in posture.note
        for lv in cmd.levels:
            if lv.regularization:  # hqp's Gauss and torque levels: not tasks
                assert math.isnan(lv.cond_Lambda_inv) and lv.status is LevelStatus.SOLVED


def test_a_posture_under_the_supports_alone_is_rank_deficient_not_infeasible(g1):
    stack = Stack(
        g1,
        [PostureTask("posture", priority=1)],
        contacts=[SurfaceContact(f) for f in g1.soles],
    )
    for cmd in _both(g1, _standing(g1), stack):
        posture = cmd.level("posture")
        assert posture.rank == posture.available == 23 and posture.feasible
        assert posture.status is LevelStatus.RANK_DEFICIENT
        assert posture.note.startswith("rank 23 of 29 (supports)")
        assert posture.solver == "closed_form"


# -- κ measures feasibility, not units ----------------------------------------------------------
def _scaled(cls, c, rows=None):
    """``cls`` with its rows (or the rows ``rows`` only) multiplied by c: the same task in
    other units (mm instead of m, degrees instead of rad...)."""

    class Scaled(cls):
        def evaluate(self, kin, t):
            term = super().evaluate(kin, t)
            s = np.ones(term.dim)
            s[slice(None) if rows is None else rows] = c
            return dataclasses.replace(
                term, J=s[:, None] * term.J, drift=s * term.drift, a_ref=s * term.a_ref
            )

    return Scaled


def _unit_variants(c, pose=1.0):
    """(name, stack factory) pairs: the README stack with one task's units changed by c, and
    with a pose hand whose angular rows are changed by ``pose``. (A pose in mrad, 1e3, is
    beyond the law's own rank threshold — rank_tol relative to the level's largest
    eigenvalue — on Talos; degrees are not.)"""
    return [
        ("momentum", lambda r: _readme_stack(r, [*balance_tasks(priority=1)[:1], _momentum(c)])),
        ("cog", lambda r: _readme_stack(r, [_cog(c), AngularMomentumTask("momentum")])),
        ("hand", lambda r: _readme_stack(r, hand=_scaled(PositionTask, c))),
        ("pose_angular", lambda r: _readme_stack(r, hand=_scaled(PoseTask, pose, slice(3, 6)))),
    ]


def _momentum(c):
    return _scaled(AngularMomentumTask, c)("momentum", priority=1, gains=Gains(kp=10.0))


def _cog(c):
    return _scaled(ComTask, c)("balance", axes="xyz", priority=1, gains=Gains(kp=400.0))


@pytest.mark.parametrize("name", ["g1", "talos"])
@pytest.mark.parametrize("c", [1e3, 1e-3])
def test_a_change_of_units_changes_neither_kappa_nor_flags_nor_commands(name, c):
    robot = robot_named(name)
    state = _standing(robot)
    # Moving (drifts), slowly enough that no contact inequality binds: where one does, a
    # level's least squares weighs its rows in their units, in hqp as in any QP.
    state = State(state.q, 0.005 * np.sin(np.arange(robot.nv)), 0.0)
    variants = zip(_unit_variants(c, math.degrees(1.0)), _unit_variants(1.0), strict=True)
    for (variant, scaled), (_, plain) in variants:
        # The law factors each level's *unscaled* Λ*⁻¹, whose κ grows with c² (G1's balance
        # level: 162 in N·m, 1.6e8 in mN·m): its rounding, κ·ε, sets the tolerance here
        # (the analytic report's eigenvalues are those of the unscaled Λ*⁻¹).
        raw = [
            lv.singular_values[0] / lv.singular_values[lv.rank - 1]
            for lv in NullSpaceController(robot).compute(state, scaled(robot)).levels
            if lv.rank
        ]
        tol = 1e3 * EPS * max(raw)
        for ctrl_a, ctrl_b in (
            (NullSpaceController(robot), NullSpaceController(robot)),
            (HQPController(robot), HQPController(robot)),
        ):
            a, b = ctrl_a.compute(state, plain(robot)), ctrl_b.compute(state, scaled(robot))
            assert not any(lv.blocked_by for lv in a.levels if lv.priority < 3), a.active
            tau = np.abs(a.tau).max()
            assert np.abs(a.tau - b.tau).max() <= tol * (1.0 + tau), variant
            assert np.abs(a.qdd - b.qdd).max() <= tol * (1.0 + np.abs(a.qdd).max()), variant
            for la, lb in zip(a.levels, b.levels, strict=True):
                assert (la.rank, la.feasible, la.status) == (lb.rank, lb.feasible, lb.status)
                for x, y in ((la.cond_Lambda_inv, lb.cond_Lambda_inv), (la.cond_J, lb.cond_J)):
                    if math.isnan(x) or math.isinf(x):
                        assert math.isnan(y) or x == y, (variant, la.tasks)
                    else:
                        assert abs(x - y) <= tol * x, (variant, la.tasks, x, y)


def test_unit_scaling_is_one_scalar_per_block():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(5, 8))
    R = J @ J.T
    d = unit_scaling(R, (3, 2))
    assert d[0] == d[1] == d[2] and d[3] == d[4]
    assert math.isclose(d[0], np.linalg.norm(R[:3, :3], 2) ** -0.5)
    # One block: one scalar, the thesis's κ unchanged.
    one = unit_scaling(R, (5,))
    assert condition(R, one, 5) == pytest.approx(np.linalg.cond(R), rel=1e-9)
    # A block of zero rows is left alone.
    Z = np.zeros((5, 5))
    Z[:3, :3] = R[:3, :3]
    assert np.all(unit_scaling(Z, (3, 2))[3:] == 1.0)


# -- the same κ and statuses in both controllers ------------------------------------------------
def _stacks(robot):
    feet = list(robot.soles)
    surfaces = [SurfaceContact(f) for f in feet]
    hand = HANDS[robot.name]
    yield "readme", _readme_stack(robot)
    yield "readme_pose", _readme_stack(robot, hand=PoseTask)
    yield (
        "single_support",
        Stack(
            robot,
            [
                ComTask("com", axes="xy", priority=1),
                PositionTask("foot", frame=feet[1], priority=2),
                OrientationTask("hand_orientation", frame=hand, priority=2),
                PostureTask("posture", priority=3),
            ],
            contacts=surfaces[:1],
        ),
    )
    yield (
        "points",
        Stack(
            robot,
            [*balance_tasks(priority=1), PostureTask("posture", priority=2)],
            contacts=[PointContact(f) for f in feet],
        ),
    )
    yield (
        "conflicts",  # a task repeated below itself; one level holding the same rows twice
        Stack(
            robot,
            [
                ComTask("com", axes="xy", priority=1),
                PositionTask("hand", frame=hand, priority=2),
                PositionTask("hand_again", frame=hand, priority=2),
                ComTask("com_again", axes="x", priority=3),
                PostureTask("posture", priority=4),
            ],
            contacts=surfaces,
        ),
    )
    yield (
        "free_flight",
        Stack(robot, [*balance_tasks(priority=1), PostureTask("posture", priority=2)]),
    )


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_both_controllers_report_the_same_kappa_and_rank_structure(name):
    robot = robot_named(name)
    rng = np.random.default_rng(7)
    base = _standing(robot)
    states = [base, State(base.q, 0.3 * rng.normal(size=robot.nv), 0.0)]
    compared = 0
    for label, stack in _stacks(robot):
        for state in states:
            analytic, hqp_cmd = _both(robot, state, stack)
            la, lb = _task_levels(analytic), _task_levels(hqp_cmd)
            assert set(la) == set(lb), label
            for p, a in la.items():
                b = lb[p]
                where = (label, p, a.tasks)
                assert (a.rank, a.available) == (b.rank, b.available), where
                kappa = max(a.cond_Lambda_inv, 1.0) if math.isfinite(a.cond_Lambda_inv) else 1.0
                assert _close(a.cond_Lambda_inv, b.cond_Lambda_inv, kappa), where
                assert _close(a.cond_J, b.cond_J, kappa), where
                assert a.feasible == b.feasible, where
                if b.status in STRUCTURAL and not hqp_cmd.active:  # the same law, the same words
                    assert a.status == b.status, where
                    compared += 1
    assert compared >= 10


def test_free_flight_balance_is_infeasible_not_solved(g1):
    """No contact: the COG falls and the momentum is conserved whatever the torques — rank 0
    of 6 with a residual of g; it used to read "solved (hidaqp)"."""
    stack = Stack(g1, [*balance_tasks(priority=1), PostureTask("posture", priority=2)])
    for cmd in _both(g1, _standing(g1), stack):
        balance = cmd.level("balance")
        assert balance.rank == 0 and balance.status is LevelStatus.INFEASIBLE
        assert not balance.feasible and "rank 0 of 6" in balance.note
        assert balance.residuals["balance"] > 9.0
        posture = cmd.level("posture")
        assert posture.status is LevelStatus.SOLVED and posture.rank == g1.n


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_a_stretched_leg_is_infeasible_in_both(name):
    """Fig. 3.4: the swing foot at full stretch, the pelvis held above it. The foot's
    Jacobian loses the direction along the leg: a singularity, not a structural rank loss —
    flagged in both controllers (hqp's robust hierarchy also relaxes it)."""
    robot = robot_named(name)
    state = _standing(robot)
    q = state.q.copy()
    for joint in RIGHT_LEG_PITCH[name]:  # the right leg straight
        q[7 + robot.joint_index(joint)] = 0.0
    feet = list(robot.soles)
    stack = Stack(
        robot,
        [
            PoseTask("pelvis", frame=robot.base_link, priority=1),
            PositionTask("foot", frame=feet[1], priority=2, target=Target(relative=(0, 0, -0.1))),
            PostureTask("posture", priority=3),
        ],
        contacts=[SurfaceContact(feet[0])],
    )
    analytic, hqp_cmd = _both(robot, State(q, state.v, 0.0), stack)
    for cmd in (analytic, hqp_cmd):
        foot = cmd.level("foot")
        assert foot.rank == 3 and foot.cond_Lambda_inv > 1e4 and not foot.feasible, foot.note
    assert analytic.level("foot").status is LevelStatus.INFEASIBLE
    assert hqp_cmd.level("foot").status in (LevelStatus.INFEASIBLE, LevelStatus.RELAXED)


def test_assess_tells_structure_from_singularity():
    def verdict(**kw):
        args = dict(rows=3, rank=3, available=20, kappa=5.0, cutoff=20.0)
        return assess(**{**args, **kw})

    assert verdict().status is LevelStatus.SOLVED
    assert verdict(kappa=25.0).status is LevelStatus.INFEASIBLE  # beyond the cutoff
    assert verdict(rank=2).status is LevelStatus.INFEASIBLE  # a direction lost
    lost = verdict(rank=0)
    assert not lost.feasible and lost.note.startswith("rank 0 of 3")
    posture = verdict(rows=29, rank=14, available=14, kappa=1e3, supports_remove=6, above=9)
    assert posture.status is LevelStatus.RANK_DEFICIENT and posture.feasible
    assert posture.note.startswith("rank 14 of 29 (supports and levels above)")
    alone = verdict(rows=29, rank=23, available=23, supports_remove=6)
    assert alone.note.startswith("rank 23 of 29 (supports)")
    flight = verdict(rows=29, rank=20, available=20, above=9)
    assert flight.note.startswith("rank 20 of 29 (levels above)")
    assert verdict(rows=29, rank=0, available=0, above=35).status is LevelStatus.RANK_DEFICIENT
    assert verdict(rows=29, rank=13, available=14).status is LevelStatus.INFEASIBLE
    assert verdict(rows=0, rank=0).status is LevelStatus.SOLVED


def test_status_words_are_one_vocabulary():
    """A report's status is a LevelStatus; a string naming one is converted, any other word
    ("degraded", "solved (closed form)") is refused."""
    from scenarios import LevelReport

    z = np.zeros(0)
    report = LevelReport(1, ("t",), z, z, 0, 1.0, 1.0, True, status="rank_deficient")
    assert report.status is LevelStatus.RANK_DEFICIENT
    for word in ("degraded", "solved (closed form)"):
        with pytest.raises(ValueError, match=word.split()[0]):
            LevelReport(1, ("t",), z, z, 0, 1.0, 1.0, True, status=word)
