"""Every task's Jacobian and drift against central finite differences on the manifold."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from scenarios import (
    AngularMomentumTask,
    ComTask,
    Gains,
    GazeTask,
    Kinematics,
    OrientationTask,
    PointContact,
    PoseTask,
    PositionTask,
    PostureTask,
    Sine,
    Sphere,
    Stack,
    SurfaceContact,
    Target,
    balance_tasks,
    load_scenario,
)
from scenarios.errors import InvalidInput, ScenarioError, UnknownFrame, UnknownJoint
from scenarios.tasks import ObstacleTask
from scenarios.tasks.momentum import COM_LAWS

from .helpers import random_state, robot_named, roundoff

EPS = 1e-6


def _tasks(robot):
    hand = "right_rubber_hand" if robot.name == "g1" else "arm_right_7_link"
    head = "head_link" if robot.name == "g1" else "head_2_link"
    return [
        ComTask("com", axes="xyz"),
        ComTask("com_xz", axes="zx"),
        PositionTask("hand", frame=hand),
        OrientationTask("hand_rot", frame=hand),
        PoseTask("hand_pose", frame=hand),
        GazeTask("gaze", frame=head, axis="x", target=Target(absolute=(2.0, 0.5, 1.0))),
        PostureTask("posture", joints=robot.joint_names[3:9]),
    ]


def _value_and_rate(task, kin):
    """Task 'position' in a chart where J is its derivative, and the task velocity J v."""
    J, _, x = task._coordinates(kin)
    return x, J @ kin.v


def _chart_difference(task, x_plus, x_minus):
    if isinstance(task, OrientationTask):
        return pin.log3(x_plus @ x_minus.T)
    if isinstance(task, PoseTask):
        return np.concatenate([x_plus[0] - x_minus[0], pin.log3(x_plus[1] @ x_minus[1].T)])
    if isinstance(task, GazeTask):  # local rotation increment, selected axes
        R0 = x_minus[1]
        return pin.log3(R0.T @ x_plus[1])[task._sel]
    return x_plus - x_minus


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
def test_jacobians_and_drifts_by_finite_differences(robot_name):
    robot = robot_named(robot_name)
    model = robot.pin_model
    rng = np.random.default_rng(3)
    kin, kp, km = Kinematics(robot), Kinematics(robot), Kinematics(robot)
    tasks = _tasks(robot)
    Stack(robot, tasks)
    for _ in range(4):
        q, v = random_state(robot, rng)
        kin.update(q, v)
        delta = rng.normal(size=robot.nv)
        qp = pin.integrate(model, q, EPS * delta)
        qm = pin.integrate(model, q, -EPS * delta)
        # Jacobian: x(q ⊕ εδ) − x(q ⊕ −εδ) ≈ 2ε J δ.
        kp.update(qp, v)
        km.update(qm, v)
        for task in tasks:
            J = task._coordinates(kin)[0]
            fd = _chart_difference(task, task._coordinates(kp)[2], task._coordinates(km)[2])
            np.testing.assert_allclose(fd / (2 * EPS), J @ delta, atol=1e-6, err_msg=task.name)
        # Drift: along the motion with q̈ = 0, d/dt (J v) = J̇ v.
        qp = pin.integrate(model, q, EPS * v)
        qm = pin.integrate(model, q, -EPS * v)
        kp.update(qp, v)
        km.update(qm, v)
        for task in tasks:
            _, drift, _ = task._coordinates(kin)
            fd = (_value_and_rate(task, kp)[1] - _value_and_rate(task, km)[1]) / (2 * EPS)
            np.testing.assert_allclose(fd, drift, atol=1e-6, err_msg=task.name)


def test_contact_and_obstacle_rows_by_finite_differences(g1):
    robot = g1
    rng = np.random.default_rng(4)
    kin, kp, km = Kinematics(robot), Kinematics(robot), Kinematics(robot)
    contacts = [
        SurfaceContact("left_ankle_roll_link").bind(robot),
        PointContact("right_ankle_roll_link").bind(robot),
    ]
    obstacle = ObstacleTask(
        "obs",
        frames=["right_rubber_hand"],
        sphere=Sphere((0.5, -0.3, 3.0), 0.1, velocity=(0.1, 0.0, 0.0)),
    )
    obstacle.bind(robot)
    for _ in range(3):
        q, v = random_state(robot, rng)
        kin.update(q, v)
        kp.update(pin.integrate(robot.pin_model, q, EPS * v), v)
        km.update(pin.integrate(robot.pin_model, q, -EPS * v), v)
        for c in contacts:
            fd = (c.jacobian(kp) @ v - c.jacobian(km) @ v) / (2 * EPS)
            np.testing.assert_allclose(fd, c.drift(kin), atol=1e-6)
        # d(t) along the motion (the sphere moves too): second difference in time.
        t = 0.3
        d0 = obstacle.proximities(kin, t)[0]
        dp = obstacle.proximities(kp, t + EPS)[0]
        dm = obstacle.proximities(km, t - EPS)[0]
        np.testing.assert_allclose((dp.distance - dm.distance) / (2 * EPS), d0.rate, atol=1e-6)
        np.testing.assert_allclose((dp.rate - dm.rate) / (2 * EPS), d0.drift, atol=1e-5)
        np.testing.assert_allclose(
            d0.J @ v, d0.rate + np.asarray(obstacle.sphere.velocity) @ d0.normal, atol=1e-9
        )


def test_policy_saturation_and_default_damping(g1):
    kin = Kinematics(g1)
    q = g1.standing_configuration()
    kin.update(q, np.zeros(g1.nv))
    far = PositionTask(
        "hand",
        frame="right_rubber_hand",
        gains=Gains(kp=400.0, vmax=0.5, amax=3.0),
        target=Target(relative=(1.0, 0.0, 0.0)),
    )
    free = PositionTask(
        "hand2",
        frame="right_rubber_hand",
        gains=Gains(kp=400.0),
        target=Target(relative=(1.0, 0.0, 0.0)),
    )
    Stack(g1, [far, free])
    a_sat = far.evaluate(kin, 0.0).a_ref
    a_free = free.evaluate(kin, 0.0).a_ref
    assert np.linalg.norm(a_sat) == pytest.approx(3.0)  # eq. 3.50: |a| = amax
    np.testing.assert_allclose(a_free, [400.0, 0.0, 0.0], atol=1e-9)  # kp e at rest
    assert Gains(kp=400.0).damping == pytest.approx(40.0)  # kv = 2 sqrt(kp)


def test_trajectory_feedforward_tracks_sine(g1):
    kin = Kinematics(g1)
    kin.update(g1.standing_configuration(), np.zeros(g1.nv))
    task = ComTask(
        "com",
        axes="y",
        gains=Gains(kp=0.0, kv=0.0),
        trajectory=Sine(amplitude=(0.03,), frequency=0.5),
    )
    Stack(g1, [task])
    t = 0.4
    w = 2 * np.pi * 0.5
    np.testing.assert_allclose(task.evaluate(kin, t).a_ref, [-0.03 * w * w * np.sin(w * t)])


def test_com_laws_feedforward_and_the_dissertations_pd(g1, tmp_path):
    """law="feedforward" adds ẍ_des + kv ẋ_des (3.45); law="pd" is −kp (x − x_des(t)) − kv ẋ
    (2.89): at a state at rest on the goal path they differ by exactly that feed-forward."""
    kin = Kinematics(g1)
    v = np.zeros(g1.nv)
    v[1] = 0.02  # the base moves sideways: ẋ ≠ 0
    kin.update(g1.standing_configuration(), v)
    sine = Sine(amplitude=(0.03,), frequency=0.5)
    gains = Gains(kp=400.0)
    ff, pd = (ComTask("com", axes="y", gains=gains, trajectory=sine, law=law) for law in COM_LAWS)
    Stack(g1, [ff])
    Stack(g1, [pd])
    t = 0.4
    term_ff, term_pd = ff.evaluate(kin, t), pd.evaluate(kin, t)
    _, v_des, a_des = ff.goal(t)
    ydot = term_pd.velocity
    np.testing.assert_allclose(term_pd.a_ref, 400.0 * term_pd.error - 40.0 * ydot, atol=1e-12)
    np.testing.assert_allclose(term_ff.a_ref - term_pd.a_ref, a_des + 40.0 * v_des, atol=1e-12)
    assert abs(v_des[0]) > 0.01  # the goal moves: the two laws are told apart
    with pytest.raises(InvalidInput, match=r"law must be one of feedforward, pd, got 'literal'"):
        ComTask("com", law="literal")
    path = tmp_path / "bad.toml"
    path.write_text(
        'name = "bad"\nrobot = "g1"\nduration = 1.0\n[[contacts]]\n'
        'frame = "left_ankle_roll_link"\n[[tasks]]\nname = "cog"\nkind = "com"\n'
        'law = "literal"\n'
    )
    with pytest.raises(ScenarioError, match=r"tasks\[0\]\.law.*feedforward, pd.*'literal'"):
        load_scenario(path)


def test_bad_task_inputs_are_named(g1):
    with pytest.raises(UnknownFrame, match=r"closest valid frames: right_rubber_hand"):
        Stack(g1, [PositionTask("hand", frame="right_rubber_hnd")])
    with pytest.raises(UnknownFrame) as err:  # nothing close: a few names and the count
        Stack(g1, [PositionTask("hand", frame="no_such_frame")])
    assert len(str(err.value)) < 300 and f"({len(g1.frame_names)} in all)" in str(err.value)
    with pytest.raises(UnknownJoint, match="left_knee_joint"):
        Stack(g1, [PostureTask("p", joints=["knee"])])
    with pytest.raises(InvalidInput, match="target must be 3 values"):
        Stack(
            g1,
            [PositionTask("hand", frame="right_rubber_hand", target=Target(relative=(0.0, 1.0)))],
        )
    with pytest.raises(InvalidInput, match="finite"):
        Target(absolute=(float("nan"), 0.0, 0.0))
    with pytest.raises(InvalidInput, match="unique"):
        Stack(g1, [ComTask("a"), ComTask("a")])


def test_saturated_law_equals_pd_below_the_limits():
    """Eq. 3.43-3.45: without saturation the velocity-saturated law is the PD law."""
    from scenarios.policies import reference_acceleration

    rng = np.random.default_rng(5)
    for _ in range(10):
        e, v_ff, a_ff, v = rng.normal(size=(4, 3))
        pd = reference_acceleration(e, v_ff - v, a_ff, Gains(kp=25.0), v)
        sat = reference_acceleration(e, v_ff - v, a_ff, Gains(kp=25.0, vmax=1e9, amax=1e9), v)
        np.testing.assert_allclose(sat, pd, atol=1e-12)
    # Saturated velocity: the reference damps toward the goal direction at vmax (eq. 3.46).
    v = np.array([2.0, 0.0, 0.0])
    a = reference_acceleration(np.zeros(3), -v, np.zeros(3), Gains(kp=25.0, vmax=1.0), v)
    np.testing.assert_allclose(a, -10.0 * v)


def test_ramped_sine_is_smooth_and_consistent():
    """Velocity and acceleration of a ramped sine are the derivatives of its position."""
    traj = Sine(amplitude=(0.05, 0.02), frequency=1.5, ramp=1.0)
    x0, v0, a0 = traj.sample(0.0)
    np.testing.assert_allclose(np.r_[x0, v0, a0], 0.0, atol=1e-15)
    h = 1e-6
    for t in (0.2, 0.7, 0.999, 1.3):
        (xm, vm, _), (_, v, a), (xp, vp, _) = traj.sample(t - h), traj.sample(t), traj.sample(t + h)
        np.testing.assert_allclose((xp - xm) / (2 * h), v, atol=1e-6)
        np.testing.assert_allclose((vp - vm) / (2 * h), a, atol=1e-5)


def test_trajectories_reject_non_finite_values():
    from scenarios import Waypoints

    with pytest.raises(InvalidInput, match="finite"):
        Sine(amplitude=(float("nan"),), frequency=1.0)
    with pytest.raises(InvalidInput, match="finite"):
        Waypoints(times=(0.0, 1.0), points=((0.0,), (float("inf"),)))


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
def test_the_centroidal_drift_reads_the_update_kinematics_after_any_accessor(robot_name):
    """``Kinematics.centroidal`` takes its time variation from the q̈ = 0 kinematics that
    ``update`` left in ``data``: after every other accessor has run, it equals pinocchio's
    own pass from (q, v, 0) on fresh data."""
    from scenarios.kinematics import Kinematics

    robot = robot_named(robot_name)
    q, v = random_state(robot, np.random.default_rng(4))
    kin = Kinematics(robot)
    kin.update(q, v)
    frame = robot.frame_id(next(iter(robot.soles)))
    kin.gravity, kin.jacobian(frame), kin.drift(frame), kin.velocity(frame), kin.placement(frame)
    Ag, drift, hg = kin.centroidal()
    model = robot.pin_model
    data = model.createData()
    want_Ag = pin.ccrba(model, data, q, v).copy()
    pin.computeCentroidalMomentumTimeVariation(model, data, q, v, np.zeros(model.nv))
    # Two passes (and hg = Ag v) that differ only by rounding: n·ε of the terms' size.
    tol = roundoff(n=model.nv)
    assert np.abs(Ag - want_Ag).max() <= tol * np.abs(want_Ag).max()
    assert np.abs(drift - data.dhg.vector).max() <= tol * np.abs(data.dhg.vector).max()
    assert np.abs(hg - data.hg.vector).max() <= tol * (np.abs(want_Ag) @ np.abs(v)).max()


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
def test_angular_momentum_rows_by_finite_differences_and_link_sums(robot_name):
    """k_G = J v (linear in v: FD over v gives J), J̇ v is d/dt (J v) at q̈ = 0 (FD along the
    motion), and k_G equals the sum over the links of I_i ω_i + m_i (c_i − c) × ċ_i, computed
    here from pinocchio's link velocities independently of the centroidal routines."""
    robot = robot_named(robot_name)
    model = robot.pin_model
    rng = np.random.default_rng(5)
    task = AngularMomentumTask("momentum")
    Stack(robot, [task])
    kin, kp, km = Kinematics(robot), Kinematics(robot), Kinematics(robot)
    data = model.createData()
    for _ in range(4):
        q, v = random_state(robot, rng)
        kin.update(q, v)
        J, drift, k = task._coordinates(kin)
        delta = rng.normal(size=robot.nv)
        kp.update(q, v + EPS * delta)
        km.update(q, v - EPS * delta)
        fd = (task._coordinates(kp)[2] - task._coordinates(km)[2]) / (2 * EPS)
        np.testing.assert_allclose(fd, J @ delta, atol=1e-6)
        kp.update(pin.integrate(model, q, EPS * v), v)
        km.update(pin.integrate(model, q, -EPS * v), v)
        fd = (task._coordinates(kp)[2] - task._coordinates(km)[2]) / (2 * EPS)
        np.testing.assert_allclose(fd, drift, atol=1e-5)
        pin.forwardKinematics(model, data, q, v)
        com = pin.centerOfMass(model, data, q)
        total = np.zeros(3)
        for i in range(1, model.njoints):
            oMi, inertia = data.oMi[i], model.inertias[i]
            c = oMi.act(inertia.lever)
            twist = data.v[i]  # local frame of joint i
            omega = oMi.rotation @ twist.angular
            c_dot = oMi.rotation @ (twist.linear + np.cross(twist.angular, inertia.lever))
            I_world = oMi.rotation @ inertia.inertia @ oMi.rotation.T
            total += I_world @ omega + inertia.mass * np.cross(c - com, c_dot)
        np.testing.assert_allclose(k, total, atol=1e-9)


def test_momentum_damping_reference_and_balance_level(g1):
    """k̇_ref = kp (k_des − k); the default goal is zero momentum; balance_tasks puts the COG
    and the momentum damping at one priority."""
    tasks = balance_tasks(priority=2, momentum_kp=8.0)
    Stack(g1, tasks)
    assert [t.priority for t in tasks] == [2, 2]
    kin = Kinematics(g1)
    q, v = random_state(g1, np.random.default_rng(9))
    kin.update(q, v)
    term = tasks[1].evaluate(kin, 0.0)
    np.testing.assert_allclose(term.a_ref, -8.0 * term.x)
    held = AngularMomentumTask("held", target=Target(relative=(0.0, 0.0, 0.0)))
    Stack(g1, [held])
    np.testing.assert_allclose(held.evaluate(kin, 0.0).a_ref, 0.0, atol=1e-12)
