"""The PlaCo peer adapter: same model as crosswbc, consistent commands, G1 keeps standing."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("placo")

from compare.peers.placo_adapter import SOLE_SUFFIX, PlacoController
from compare.peers.stacks import FRAMES, standard_stack
from scenarios import (
    ComTask,
    CrossWBCError,
    Gains,
    GazeTask,
    Kinematics,
    ObstacleTask,
    OrientationTask,
    PoseTask,
    PositionTask,
    PostureTask,
    Simulator,
    Sine,
    Sphere,
    Stack,
    State,
    SurfaceContact,
    Target,
)
from scenarios.contacts import cop_margin, friction_usage


def _moving_state(robot, seed=0, speed=0.3):
    """Standing configuration, joints perturbed, small random velocity (feet not at rest)."""
    rng = np.random.default_rng(seed)
    q = robot.standing_configuration("stand")
    q[7:] += 0.05 * rng.normal(size=robot.n)
    v = speed * rng.normal(size=robot.nv)
    return State(q, v, 0.0)


def _dynamics_residual(robot, state, cmd, stack):
    kin = Kinematics(robot)
    kin.update(state.q, state.v)
    rhs = np.concatenate([np.zeros(6), cmd.tau])
    for c in stack.contacts:
        rhs += c.jacobian(kin).T @ cmd.contact_wrenches[c.frame]
    return kin, np.abs(kin.M @ cmd.qdd + kin.h - rhs).max()


def test_placo_model_equals_crosswbc_kinematics(any_robot):
    robot = any_robot
    hand, torso = FRAMES[robot.name]["rhand"], FRAMES[robot.name]["torso"]
    ctrl = PlacoController(robot)
    stack = standard_stack(robot)
    state = _moving_state(robot, speed=1.0)
    q = state.q.copy()
    q[3:7] = [0.1, -0.2, 0.3, 0.9]
    q[3:7] /= np.linalg.norm(q[3:7])
    ctrl.compute(State(q, state.v, 0.0), stack)
    w = ctrl._built.wrapper  # the wrapper PlaCo solved with, at (q, v)
    kin = Kinematics(robot)
    kin.update(q, state.v)
    # Same joints in the same order, same free-flyer convention, armature included.
    assert tuple(w.joint_names()) == robot.joint_names
    assert np.abs(w.mass_matrix() - kin.M).max() < 1e-12
    assert np.abs(w.non_linear_effects() - kin.h).max() < 1e-9
    for frame in (hand, torso, *robot.soles):
        fid = robot.frame_id(frame)
        J = w.frame_jacobian(frame, "local_world_aligned")
        dJ = w.frame_jacobian_time_variation(frame, "local_world_aligned")
        assert np.abs(J - kin.jacobian(fid)).max() < 1e-12
        # PlaCo's J̇v in LOCAL_WORLD_ALIGNED is crosswbc's classical drift.
        assert np.abs(dJ @ state.v - kin.drift(fid)).max() < 1e-9
    assert np.abs(w.com_jacobian() - kin.Jcom).max() < 1e-12
    assert np.abs(w.com_jacobian_time_variation() @ state.v - kin.com_drift).max() < 1e-9
    # The added sole frames sit at the sole-rectangle centres in the sole plane.
    for contact in stack.contacts:
        sole = contact.sole
        T = w.get_T_world_frame(contact.frame + SOLE_SUFFIX)
        local = kin.placement(robot.frame_id(contact.frame)).actInv(T[:3, 3])
        assert np.allclose(local, [np.mean(sole.x), np.mean(sole.y), sole.z], atol=1e-12)


@pytest.mark.parametrize("support", ["single", "flight"])
def test_single_support_and_free_flight(any_robot, support):
    robot = any_robot
    stack = standard_stack(robot)
    stack = stack.with_contacts(stack.contacts[:1] if support == "single" else ())
    state = _moving_state(robot, 6, 0.2)
    cmd = PlacoController(robot).compute(state, stack)
    assert cmd.failure is None
    assert np.all(np.abs(cmd.tau) <= robot.effort_limit + 1e-9)
    _, residual = _dynamics_residual(robot, state, cmd, stack)
    assert residual < 1e-9
    assert set(cmd.contact_wrenches) == {c.frame for c in stack.contacts}


@pytest.mark.parametrize("reference", ["a_ref", "native"])
def test_command_is_consistent_and_within_limits(g1, reference):
    stack = standard_stack(g1)
    ctrl = PlacoController(g1, reference=reference)
    for seed, speed in ((0, 0.0), (1, 0.3)):
        state = _moving_state(g1, seed, speed)
        cmd = ctrl.compute(state, stack)
        assert cmd.failure is None
        assert np.all(np.isfinite(cmd.tau)) and np.all(np.isfinite(cmd.qdd))
        assert np.all(np.abs(cmd.tau) <= g1.effort_limit + 1e-9)
        # A q̈ + h = Sᵀτ + Σ Jcᵀ f: PlaCo substitutes τ from the same equation (same M, h, J),
        # so the residual is floating-point rounding of M q̈ (‖M‖ ~ 30, ‖q̈‖ ≲ 1e2): measured
        # 2e-14; 1e-9 leaves margin without hiding a wrong wrench conversion (errors ≥ 1 N).
        kin, residual = _dynamics_residual(g1, state, cmd, stack)
        assert residual < 1e-9
        for c in stack.contacts:
            acc = c.jacobian(kin) @ cmd.qdd + c.drift(kin)
            # PlaCo zeroes the sole-centre frame's classical acceleration; at the ankle origin
            # that leaves ω × (ω × r), r = offset of the sole centre (≈ 5 cm).
            fid = g1.frame_id(c.frame)
            omega = kin.velocity(fid)[3:]
            r = kin.placement(fid).rotation @ np.array([np.mean(c.sole.x), 0.0, c.sole.z])
            expected = np.concatenate([np.cross(omega, np.cross(omega, r)), np.zeros(3)])
            assert np.abs(acc + expected).max() < 1e-9
            R = kin.placement(fid).rotation
            wrench = cmd.contact_wrenches[c.frame]
            # PlaCo's planar-contact constraints, in the sole-centre frame: unilateral, CoP in
            # the rectangle, friction pyramid. (It leaves the yaw moment m_z free: no
            # torsional-friction bound, unlike a physical sole.)
            f_l = R.T @ wrench[:3]
            centre = np.array([np.mean(c.sole.x), np.mean(c.sole.y), c.sole.z])
            m_l = R.T @ wrench[3:] - np.cross(centre, f_l)
            half_l, half_w = np.ptp(c.sole.x) / 2, np.ptp(c.sole.y) / 2
            tol = 1e-7
            assert f_l[2] >= -tol
            assert abs(m_l[1]) <= half_l * f_l[2] + tol and abs(m_l[0]) <= half_w * f_l[2] + tol
            assert max(abs(f_l[0]), abs(f_l[1])) <= c.friction * f_l[2] + tol
            if f_l[2] > 1.0:
                assert cop_margin(c, wrench, R) > -1e-9
                assert friction_usage(c, wrench, R[:, 2]) <= np.sqrt(2) + 1e-9
        assert [level.priority for level in cmd.levels] == [1, 2, 3, 4]
        # The top level is met almost exactly (weight 1e9 vs 1e6 below it).
        assert cmd.level("com").residuals["com"] < 1e-3


def test_native_and_a_ref_modes_agree_for_unsaturated_gains(g1):
    """PlaCo's own PD on the goals and crosswbc's a_ref fed with zero gains: one QP."""
    state = _moving_state(g1, 2, 0.3)
    a = PlacoController(g1, reference="a_ref").compute(state, standard_stack(g1))
    b = PlacoController(g1, reference="native").compute(state, standard_stack(g1))
    assert np.abs(a.tau - b.tau).max() < 1e-6
    assert np.abs(a.qdd - b.qdd).max() < 1e-6
    for la, lb in zip(a.levels, b.levels, strict=True):
        assert la.tasks == lb.tasks
        for name in la.tasks:
            assert abs(la.residuals[name] - lb.residuals[name]) < 1e-6


def test_native_and_a_ref_modes_agree_on_moving_goals(g1):
    """Trajectories (sines on the CoM, the torso orientation and a hand pose) at t > 0."""

    def make():
        tasks = [
            ComTask("com", axes="xy", priority=1, gains=Gains(kp=25.0),
                    trajectory=Sine(amplitude=(0.0, 0.02), frequency=0.5)),
            PoseTask("hand", frame="right_rubber_hand", priority=2, gains=Gains(kp=25.0),
                     target=Target(relative=(0.05, 0.0, 0.05, 0.0, 0.0, 0.2)),
                     trajectory=Sine(amplitude=(0.02, 0.0, 0.0, 0.0, 0.1, 0.0), frequency=1.0)),
            OrientationTask("torso", frame="torso_link", priority=3, gains=Gains(kp=25.0),
                            trajectory=Sine(amplitude=(0.0, 0.0, 0.1), frequency=0.7)),
            PostureTask("posture", priority=4, pose="stand", gains=Gains(kp=30.0),
                        trajectory=Sine(amplitude=(0.05,) * g1.n, frequency=0.3)),
        ]  # fmt: skip
        return Stack(g1, tasks, [SurfaceContact(f) for f in g1.soles])

    start = _moving_state(g1, 4, 0.0)
    state = _moving_state(g1, 5, 0.3)
    state = State(state.q, state.v, 0.4)
    out = []
    for reference in ("a_ref", "native"):
        stack = make()
        kin = Kinematics(g1)
        kin.update(start.q, start.v)
        stack.start(kin)  # anchors at the start state, as the harness does
        out.append(PlacoController(g1, reference=reference).compute(state, stack))
    a, b = out
    assert a.failure is None and b.failure is None
    assert np.abs(a.tau - b.tau).max() < 1e-6
    assert np.abs(a.qdd - b.qdd).max() < 1e-6
    for la, lb in zip(a.levels, b.levels, strict=True):
        assert np.allclose(np.sort(la.a_ref), np.sort(lb.a_ref), atol=1e-8)


def test_g1_keeps_standing_in_closed_loop(g1):
    sim = Simulator(g1, timestep=0.002)
    q0 = g1.standing_configuration("stand")
    sim.reset(q0)
    stack = standard_stack(g1)
    ctrl = PlacoController(g1, dt=0.002, diagnostics=False)
    com = stack.task("com")
    kin = Kinematics(g1)
    errors, tilts = [], []
    for _ in range(500):
        state = sim.state
        cmd = ctrl.compute(state, stack)
        assert cmd.failure is None
        sim.step(cmd.tau)
        kin.update(state.q, state.v)
        errors.append(np.linalg.norm(com.evaluate(kin, state.t).error))
        R = pin.Quaternion(sim.state.q[3:7]).matrix()
        tilts.append(np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))
    assert max(tilts) < 5.0
    assert sim.state.q[2] > q0[2] - 0.02
    assert errors[0] == pytest.approx(0.01, abs=1e-6)
    assert errors[-1] < 0.3 * errors[0]
    assert np.all(np.diff(errors[50:]) < 1e-6)  # decreasing once the feet have settled
    # The model predicts MuJoCo's motion once the soles are flat on the floor.
    assert np.abs(sim.last_acceleration - cmd.qdd).max() < 0.1


def test_gaze_task_maps_onto_a_masked_orientation_task(g1):
    gaze = GazeTask(
        "gaze",
        frame="torso_link",
        axis="x",
        priority=1,
        gains=Gains(kp=50.0),
        target=Target(relative=(0.0, 0.3, 0.2)),
    )
    posture = PostureTask("posture", priority=2, pose="stand", gains=Gains(kp=30.0))
    stack = Stack(g1, [gaze, posture], [SurfaceContact(f) for f in g1.soles])
    state = _moving_state(g1, 3, 0.2)
    cmd = PlacoController(g1).compute(state, stack)
    level = cmd.level("gaze")
    assert np.linalg.norm(level.a_ref) > 1.0
    assert level.residuals["gaze"] < 1e-3 * np.linalg.norm(level.a_ref)


def test_unsupported_tasks_raise_or_are_reported(g1):
    tasks = [
        *standard_stack(g1).tasks,
        ObstacleTask("ball", frames=["right_rubber_hand"], sphere=Sphere((0.4, 0, 1), 0.1)),
    ]
    stack = Stack(g1, tasks, [SurfaceContact(f) for f in g1.soles])
    state = _moving_state(g1)
    with pytest.raises(CrossWBCError, match="ball"):
        PlacoController(g1, strict=True).compute(state, stack)
    ctrl = PlacoController(g1)
    cmd = ctrl.compute(state, stack)
    assert ctrl.ignored == ("ball",)
    assert "ball" in cmd.failure
    assert np.all(np.isfinite(cmd.tau))


def test_eight_levels_stay_solvable(g1):
    """Weights spanning 10²¹ (10³ per level) break PlaCo's QP; the span is capped at 10¹²."""
    tasks = [
        ComTask("com", axes="xy", priority=1, gains=Gains(kp=400.0)),
        PositionTask("rh", frame="right_rubber_hand", priority=2, target=Target(relative=(0.1, -0.05, 0.1))),
        OrientationTask("torso", frame="torso_link", priority=3),
        PositionTask("lh", frame="left_rubber_hand", priority=4, target=Target(relative=(0.05, 0.05, 0.05))),
        OrientationTask("rh_rot", frame="right_rubber_hand", priority=5),
        OrientationTask("head", frame="head_link", priority=6),
        ComTask("com_z", axes="z", priority=7, gains=Gains(kp=100.0)),
        PostureTask("posture", priority=8, pose="stand", gains=Gains(kp=30.0)),
    ]  # fmt: skip
    stack = Stack(g1, tasks, [SurfaceContact(f) for f in g1.soles])
    ctrl = PlacoController(g1, reference="native")
    weights = ctrl.level_weights(8)
    assert weights[0] / weights[-1] == pytest.approx(1e12)
    assert ctrl.level_weights(4) == [1e9, 1e6, 1e3, 1.0]
    for seed in range(5):
        cmd = ctrl.compute(_moving_state(g1, seed, 0.3), stack)
        assert cmd.failure is None
        assert len(cmd.levels) == 8
