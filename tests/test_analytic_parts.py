"""Analytic controller parts: locks, obstacles, postures, balance, hybrid and internal forces."""

from __future__ import annotations

import numpy as np
import pytest

import scenarios as sc
from analytic import LevelSpec, NullSpaceController, macro_torques, prioritized_torques
from analytic.balance import zmp_from_com, zmp_reference_acceleration
from analytic.constraints import LockBook
from analytic.hybrid import (
    hybrid_level,
    internal_force_projector,
    internal_force_torques,
    remove_internal_torques,
    selection_projectors,
)
from analytic.prioritized import residual_null_space

from .helpers import random_state, robot_named

HAND = {"g1": "right_rubber_hand", "talos": "gripper_right_base_link"}


@pytest.fixture(scope="module", params=("g1", "talos"))
def robot(request):
    return robot_named(request.param)


def _feet(robot):
    return [sc.SurfaceContact(f) for f in robot.soles]


def _state_near_limits(robot, joints, side, depth, velocity):
    """Standing state with ``joints`` ``depth`` rad inside their upper (+1) or lower (−1)
    limit, moving at ``velocity`` toward it."""
    q = robot.standing_configuration("stand")
    v = np.zeros(robot.nv)
    for name in joints:
        k = robot.joint_index(name)
        q[7 + k] = robot.q_max[k] - depth if side > 0 else robot.q_min[k] + depth
        v[6 + k] = side * velocity
    return q, v


def test_several_joints_lock_and_the_lock_level_is_exact(robot):
    """Joints inside their activation zones, moving toward the limits, are locked together
    (5.31–5.33); the lock level is top priority and achieves its attraction exactly."""
    names = list(robot.joint_names[-4:])
    limits = sc.JointLimitsTask("limits", joints=names, margin=0.2, lock_offset=0.1)
    stack = sc.Stack(
        robot,
        [sc.ComTask("com", axes="xy"), sc.PostureTask("posture", priority=2), limits],
        _feet(robot),
    )
    ctrl = NullSpaceController(robot)
    q, v = _state_near_limits(robot, names[:2], +1, 0.15, 0.3)
    k2 = robot.joint_index(names[2])
    q[7 + k2] = robot.q_min[k2] + 0.15
    v[6 + k2] = -0.3
    cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
    top = cmd.levels[0]
    assert top.priority == 0 and top.rank == 3
    assert set(cmd.active) == {f"limits:{n}" for n in names[:3]}
    assert np.abs(top.achieved - top.a_ref).max() < 1e-8 * (1 + np.abs(top.a_ref).max())
    # Lock positions: 0.1 rad from the hard limits; the attraction pulls toward them.
    lock = {lk.name: lk for lk in ctrl.locks.locks.values()}
    assert lock[names[0]].position == pytest.approx(robot.q_max[robot.joint_index(names[0])] - 0.1)
    assert lock[names[2]].side == -1
    # A joint in its zone but moving away from the limit is not locked.
    q2, v2 = _state_near_limits(robot, names[3:], +1, 0.15, -0.3)
    ctrl.reset()
    assert ctrl.compute(sc.State(q2, v2, 0.0), stack).active == ()


def test_lock_hysteresis_release():
    """A lock holds while the tasks push toward the limit and is released when the tasks
    would move the joint back out (§5.1.2); releasing is optional."""
    robot = robot_named("g1")
    elbow = "right_elbow_joint"
    k = robot.joint_index(elbow)
    limits = sc.JointLimitsTask("limits", joints=[elbow], margin=0.2, lock_offset=0.1)
    q, v = _state_near_limits(robot, [elbow], +1, 0.15, 0.5)

    def stack_toward(value):
        pose = sc.PostureTask(
            "elbow", joints=[elbow], priority=2, target=sc.Target(absolute=(value,))
        )
        return sc.Stack(robot, [sc.ComTask("com", axes="xy"), pose, limits], _feet(robot))

    ctrl = NullSpaceController(robot)
    toward, away = stack_toward(robot.q_max[k] + 1.0), stack_toward(robot.q_max[k] - 1.0)
    assert ctrl.compute(sc.State(q, v, 0.0), toward).active == (f"limits:{elbow}",)
    v_held = v.copy()
    v_held[6 + k] = 0.0
    assert ctrl.compute(sc.State(q, v_held, 0.0), toward).active == (f"limits:{elbow}",)
    assert ctrl.compute(sc.State(q, v_held, 0.0), away).active == ()  # released
    sticky = NullSpaceController(robot, release_locks=False)
    sticky.compute(sc.State(q, v, 0.0), toward)
    assert sticky.compute(sc.State(q, v_held, 0.0), away).active == (f"limits:{elbow}",)
    book = LockBook()
    book.update(ctrl.kin, [limits])
    book.clear()
    assert not book.locks


def test_obstacle_repulsion_is_top_priority(robot):
    """A sphere closer than the safety distance to a watched frame activates a 1D repulsion
    along the distance vector (5.10–5.13) above all tasks."""
    ctrl = NullSpaceController(robot)
    q = robot.standing_configuration("stand")
    v = np.zeros(robot.nv)
    ctrl.kin.update(q, v)
    hand = HAND[robot.name]
    p = ctrl.kin.placement(robot.frame_id(hand)).translation
    sphere = sc.Sphere(centre=tuple(p + [0.0, 0.0, 0.12]), radius=0.1)
    obstacle = sc.ObstacleTask("ball", frames=[hand], sphere=sphere, safety=0.05)
    hold = sc.PositionTask("hand", frame=hand, priority=2)
    stack = sc.Stack(robot, [sc.ComTask("com", axes="xy"), hold, obstacle], _feet(robot))
    cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
    top = cmd.levels[0]
    assert cmd.active == (f"ball:{hand}",) and top.rank == 1
    assert top.a_ref[0] > 0  # pushes the hand away
    assert abs(top.achieved[0] - top.a_ref[0]) < 1e-8 * (1 + abs(top.a_ref[0]))
    assert cmd.level("hand").residuals["hand"] > 1e-3  # the hand gives way (conflict)
    far = sc.Sphere(centre=tuple(p + [0.0, 0.0, 1.0]), radius=0.1)
    stack2 = sc.Stack(
        robot,
        [sc.ComTask("com", axes="xy"), hold, sc.ObstacleTask("ball", frames=[hand], sphere=far)],
        _feet(robot),
    )
    assert ctrl.compute(sc.State(q, v, 0.0), stack2).active == ()


def test_residual_null_space_and_macro_task(robot):
    """Torques N*_tᵀ Γ₀ (4.3) change no task acceleration; the non-prioritized macro task
    (2.71) achieves all tasks when they are compatible."""
    ctrl = NullSpaceController(robot)
    rng = np.random.default_rng(2)
    q, v = random_state(robot, rng)
    tasks = [
        sc.ComTask("com", axes="xy"),
        sc.PositionTask("hand", frame=HAND[robot.name], priority=2),
        sc.OrientationTask(
            "torso", frame="torso_link" if robot.name == "g1" else "torso_2_link", priority=3
        ),
    ]
    stack = sc.Stack(robot, tasks, _feet(robot))
    ctrl.kin.update(q, v)
    sup = ctrl.support(stack.contacts)
    levels = ctrl.task_levels(stack, 0.0)
    sol = prioritized_torques(sup, levels)
    Nt = residual_null_space(sol)
    extra = Nt.T @ rng.normal(size=robot.n) * 100
    for s in levels:
        a0 = s.J @ sup.qdd(sol.Gamma) + s.drift
        a1 = s.J @ sup.qdd(sol.Gamma + extra) + s.drift
        assert np.abs(a0 - a1).max() < 1e-8 * (1 + np.abs(a0).max())
    macro = macro_torques(sup, levels)
    qdd = sup.qdd(macro.Gamma)
    for s in levels:
        assert np.abs(s.J @ qdd + s.drift - s.a_ref).max() < 1e-8 * (1 + np.abs(s.a_ref).max())


def test_zmp_law_places_the_zmp():
    """(3.51)–(3.54): commanding ẍ_cogH = a_ref puts the ZMP of (3.52) at the desired point."""
    com = np.array([0.02, -0.01, 0.7])
    zmp_des = np.array([0.05, 0.03])
    mass, fz = 33.3, 33.3 * 9.81
    a = zmp_reference_acceleration(com, zmp_des, mass, fz)
    assert np.allclose(zmp_from_com(com, a, mass, fz), zmp_des, atol=1e-12)
    with pytest.raises(ValueError):
        zmp_from_com(com, a, mass, 0.0)


def test_internal_forces(robot):
    """(2.85)–(2.86): internal-force torques leave q̈ unchanged, span 6 dimensions in double
    support and none in single support, and can move the wrenches toward a target."""
    ctrl = NullSpaceController(robot)
    rng = np.random.default_rng(5)
    q, v = random_state(robot, rng)
    for contacts, dim in ((_feet(robot), 6), (_feet(robot)[:1], 0)):
        stack = sc.Stack(robot, [sc.ComTask("com", axes="xy")], contacts)
        cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
        sup = ctrl.last_support
        P = internal_force_projector(sup)
        assert np.linalg.matrix_rank(P, tol=1e-8) == dim
        assert np.abs(remove_internal_torques(sup, cmd.tau) - cmd.tau).max() < 1e-8 * (
            1 + np.abs(cmd.tau).max()
        )
        tau_i = P @ rng.normal(size=robot.n) * 50
        assert np.abs(sup.qdd(cmd.tau + tau_i) - cmd.qdd).max() < 1e-8 * (1 + np.abs(cmd.qdd).max())
        if dim:
            f0 = sup.contact_force(cmd.tau)
            target = f0.copy()
            target[:3] += [10.0, 0.0, 0.0]  # push the feet apart: an internal force
            target[6:9] -= [10.0, 0.0, 0.0]
            d_tau = internal_force_torques(sup, cmd.tau, target)
            f1 = sup.contact_force(cmd.tau + d_tau)
            assert np.linalg.norm(f1 - target) < np.linalg.norm(f0 - target) * 0.5
            assert np.abs(sup.qdd(cmd.tau + d_tau) - cmd.qdd).max() < 1e-8 * (
                1 + np.abs(cmd.qdd).max()
            )


def test_hybrid_force_position(robot):
    """(2.68): Ωf = 0 is motion control; in free space the force directions accelerate as
    Λ*⁻¹ Ωf F_ref on top of the motion part."""
    ctrl = NullSpaceController(robot)
    q, v = random_state(robot, np.random.default_rng(9))
    stack = sc.Stack(
        robot,
        [sc.ComTask("com", axes="xy"), sc.PositionTask("hand", frame=HAND[robot.name], priority=2)],
        _feet(robot),
    )
    ctrl.kin.update(q, v)
    sup = ctrl.support(stack.contacts)
    com, hand = ctrl.task_levels(stack, 0.0)
    Om, Of = selection_projectors(np.array([[0.0], [0.0], [1.0]]), 3)
    assert np.allclose(Om + Of, np.eye(3)) and np.allclose(Of @ Of, Of)
    plain = prioritized_torques(sup, [com, hand])
    same = prioritized_torques(sup, [com, hybrid_level(hand, np.zeros((3, 3)), np.zeros(3))])
    assert np.abs(plain.Gamma - same.Gamma).max() < 1e-9 * (1 + np.abs(plain.Gamma).max())
    F_ref = np.array([0.0, 0.0, 5.0])
    hyb = prioritized_torques(sup, [com, hybrid_level(hand, Of, F_ref)])
    a = hand.J @ sup.qdd(hyb.Gamma) + hand.drift
    lam_inv = hyb.levels[1].Jprio @ sup.Phi @ hyb.levels[1].Jprio.T
    expected = Om @ hand.a_ref + lam_inv @ (Of @ F_ref)
    assert np.abs(a - expected).max() < 1e-7 * (1 + np.abs(expected).max())
    # The CoM above is untouched by the force directions.
    for s, ref in ((com, plain), (com, hyb)):
        assert np.abs(s.J @ sup.qdd(ref.Gamma) + s.drift - s.a_ref).max() < 1e-8 * (
            1 + np.abs(s.a_ref).max()
        )
    assert isinstance(hand, LevelSpec)


def test_self_collision_pair_and_macro_hierarchy():
    """Self-collision (5.34–5.36): two hands closer than the safety distance are pushed apart
    by a 1D top-priority task; ``hierarchy="macro"`` stacks all motion levels (2.71)."""
    robot = robot_named("g1")
    q = robot.standing_configuration("stand")
    v = np.zeros(robot.nv)
    kin = sc.Kinematics(robot)
    kin.update(q, v)
    a, b = "right_rubber_hand", "left_rubber_hand"
    gap = np.linalg.norm(
        kin.placement(robot.frame_id(a)).translation - kin.placement(robot.frame_id(b)).translation
    )
    near = sc.CollisionPair(a, b, radius_a=gap / 2 - 0.01, radius_b=gap / 2 - 0.01)
    far = sc.CollisionPair(a, b, radius_a=0.01, radius_b=0.01)
    tasks = [sc.ComTask("com", axes="xy"), sc.PostureTask("posture", priority=2)]

    def stack(pair):
        item = sc.SelfCollision("hands", pairs=[pair], safety=0.05)
        return sc.Stack(robot, tasks, _feet(robot), constraints=[item])

    cmd = NullSpaceController(robot).compute(sc.State(q, v, 0.0), stack(near))
    top = cmd.levels[0]
    assert cmd.active == (f"hands:{near.label}",) and top.priority == 0 and top.rank == 1
    assert top.a_ref[0] > 0 and abs(top.achieved[0] - top.a_ref[0]) < 1e-8 * (1 + top.a_ref[0])
    assert NullSpaceController(robot).compute(sc.State(q, v, 0.0), stack(far)).active == ()
    with pytest.raises(sc.CrossWBCError):
        stack(sc.CollisionPair("nope", b))
    # Macro: one level holding every task; compatible tasks are all achieved.
    tasks = [sc.ComTask("com", axes="xy"), sc.PositionTask("hand", frame=a, priority=2)]
    macro = NullSpaceController(robot, hierarchy="macro").compute(
        sc.State(q, v, 0.0), sc.Stack(robot, tasks, _feet(robot))
    )
    assert len(macro.levels) == 1 and macro.levels[0].tasks == ("com", "hand")
    assert np.abs(macro.levels[0].achieved - macro.levels[0].a_ref).max() < 1e-8 * (
        1 + np.abs(macro.levels[0].a_ref).max()
    )


def test_posture_switching(robot):
    """(4.41–4.43): the posture imitates the pose chosen by the rule; switching changes the
    posture reference and the command follows it in the residual redundancy."""
    from analytic.posture import SwitchingPostureTask

    hand = HAND[robot.name]
    fid = robot.frame_id(hand)
    threshold = {"value": 10.0}

    def rule(kin):
        return "stand" if kin.placement(fid).translation[2] < threshold["value"] else "crouch"

    posture = SwitchingPostureTask("posture", poses=("stand", "crouch"), rule=rule, priority=2)
    stack = sc.Stack(robot, [sc.ComTask("com", axes="xy"), posture], _feet(robot))
    ctrl = NullSpaceController(robot)
    q = robot.standing_configuration("stand")
    v = np.zeros(robot.nv)
    cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
    assert posture.active_pose == "stand"
    assert np.abs(cmd.level("posture").a_ref).max() < 1e-9  # already in the pose
    threshold["value"] = -10.0
    cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
    assert posture.active_pose == "crouch"
    err = robot.pose("crouch") - robot.pose("stand")
    assert np.allclose(cmd.level("posture").a_ref, posture.gains.kp * err)
    assert np.dot(cmd.qdd[6:], err) > 0  # moves toward the crouching pose


def test_redundant_contacts_use_the_pseudo_inverse():
    """Two point contacts at the same point (rank-deficient Js): Λs is a pseudo-inverse,
    the constraint still holds and the forces are finite (split evenly, minimum norm)."""
    robot = robot_named("g1")
    contacts = [
        sc.SurfaceContact("right_ankle_roll_link"),
        sc.PointContact("left_ankle_roll_link"),
        sc.PointContact("left_ankle_roll_joint"),  # same point, same body
    ]
    stack = sc.Stack(
        robot, [sc.ComTask("com", axes="xy"), sc.PostureTask("posture", priority=2)], contacts
    )
    ctrl = NullSpaceController(robot)
    q, v = random_state(robot, np.random.default_rng(4))
    cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
    sup = ctrl.last_support
    assert sup.Lambda_s_pinv.rank == 9
    kin = ctrl.kin
    Js = np.vstack([c.jacobian(kin) for c in stack.contacts])
    drift = np.concatenate([c.drift(kin) for c in stack.contacts])
    assert np.abs(Js @ cmd.qdd + drift).max() < 1e-8 * (1 + np.abs(drift).max())
    fa, fb = (
        cmd.contact_wrenches["left_ankle_roll_link"],
        cmd.contact_wrenches["left_ankle_roll_joint"],
    )
    assert np.all(np.isfinite(fa)) and np.allclose(fa, fb, atol=1e-6 * (1 + np.abs(fa).max()))


def test_zmp_balance_task_places_the_zmp(robot):
    """(3.65)–(3.67) in the controller: the COG level achieves the ZMP reference and the ZMP
    computed from the achieved COG acceleration (3.63) is the desired one."""
    from analytic.balance import ZmpBalanceTask

    q = robot.standing_configuration("stand")
    v = np.zeros(robot.nv)
    zmp = (0.02, -0.01)
    stack = sc.Stack(
        robot, [ZmpBalanceTask("zmp", zmp=zmp), sc.PostureTask("posture", priority=2)], _feet(robot)
    )
    ctrl = NullSpaceController(robot)
    cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
    lvl = cmd.level("zmp")
    assert lvl.feasible and np.abs(lvl.achieved - lvl.a_ref).max() < 1e-9
    g = float(np.linalg.norm(robot.pin_model.gravity.linear))
    assert np.allclose(
        zmp_from_com(ctrl.kin.com, lvl.achieved, robot.mass, robot.mass * g), zmp, atol=1e-9
    )
