"""The pinocchio and MuJoCo models of each robot are the same rigid-body system."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from scenarios import convert
from scenarios.mjcf import FLOOR_BIT, OBSTACLE_BIT

from .helpers import random_state, robot_named

N_STATES = 20


def _mj_state(robot, m, d, q, v):
    qpos, qvel = robot.to_mujoco(q, v)
    d.qpos[:] = qpos
    d.qvel[:] = qvel
    d.qacc[:] = 0
    d.ctrl[:] = 0
    mujoco.mj_forward(m, d)


def _T(q):
    R = convert.quat_to_matrix_xyzw(q[3:7])
    T = np.eye(len(q) - 1)
    T[:3, :3] = R
    return T


def test_state_round_trip(any_robot):
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, v = random_state(any_robot, rng)
        a = rng.normal(size=any_robot.nv)
        qpos, qvel = any_robot.to_mujoco(q, v)
        q2, v2 = any_robot.to_pinocchio(qpos, qvel)
        np.testing.assert_allclose(q2, q, atol=1e-14)
        np.testing.assert_allclose(v2, v, atol=1e-14)
        qacc = any_robot.acceleration_to_mujoco(q, v, a)
        np.testing.assert_allclose(
            any_robot.acceleration_to_pinocchio(qpos, qvel, qacc), a, atol=1e-13
        )


def test_dynamics_and_kinematics_agree(any_robot):
    robot = any_robot
    m = robot.mj_model
    d = mujoco.MjData(m)
    model = robot.pin_model
    data = model.createData()
    rng = np.random.default_rng(1)
    body_frames = [
        (b, robot.frame_id(m.body(b).name))
        for b in range(1, m.nbody)
        if m.body(b).name in robot.frame_names and m.body_mocapid[b] < 0
    ]
    assert len(body_frames) == robot.n + 1
    for _ in range(N_STATES):
        q, v = random_state(robot, rng)
        _mj_state(robot, m, d, q, v)
        T = _T(q)
        Tinv = np.linalg.inv(T)
        # Mass matrix: M_mj = T^-T M T^-1.
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        M_mj = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M_mj)
        np.testing.assert_allclose(M_mj, Tinv.T @ M @ Tinv, atol=1e-9)
        # Bias forces with the Tdot term: h_mj = T^-T h - M_mj c.
        h = pin.nonLinearEffects(model, data, q, v)
        c = convert.pin_to_mj_acceleration(q, v, np.zeros(robot.nv))
        np.testing.assert_allclose(d.qfrc_bias, Tinv.T @ h - M_mj @ c, atol=1e-9)
        # CoM.
        com = pin.centerOfMass(model, data, q)
        np.testing.assert_allclose(d.subtree_com[1], com, atol=1e-9)
        # Frame placements and Jacobians (LOCAL_WORLD_ALIGNED, [linear; angular]).
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jacp = np.zeros((3, m.nv))
        jacr = np.zeros((3, m.nv))
        for body, fid in body_frames:
            oMf = data.oMf[fid]
            np.testing.assert_allclose(d.xpos[body], oMf.translation, atol=1e-9)
            np.testing.assert_allclose(d.xmat[body].reshape(3, 3), oMf.rotation, atol=1e-9)
            mujoco.mj_jacBody(m, d, jacp, jacr, body)
            J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(np.vstack([jacp, jacr]) @ T, J, atol=1e-9)
        # Forward dynamics without contact under the same torque.
        tau = rng.uniform(-1, 1, robot.n) * robot.effort_limit * 0.5
        d.ctrl[:] = tau
        mujoco.mj_forward(m, d)
        assert d.ncon == 0 or np.allclose(d.efc_force, 0)
        a = pin.aba(model, data, q, v, np.concatenate([np.zeros(6), tau]))
        qacc = convert.pin_to_mj_acceleration(q, v, a)
        scale = max(1.0, np.abs(qacc).max())
        np.testing.assert_allclose(d.qacc / scale, qacc / scale, atol=1e-8)


def test_model_properties(any_robot):
    m = any_robot.mj_model
    assert m.nu == any_robot.n
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    np.testing.assert_allclose(m.actuator_ctrlrange[:, 1], any_robot.effort_limit)
    assert [m.joint(i + 1).name for i in range(any_robot.n)] == list(any_robot.joint_names)
    assert abs(sum(m.body_mass) - any_robot.mass) < 1e-9
    # The floor collides with the feet only; every robot geom collides with obstacle spheres
    # (none in this model) and never with the robot itself (contype 0 off the feet).
    on_floor = [
        g for g in range(m.ngeom) if (m.geom_contype[g] | m.geom_conaffinity[g]) & FLOOR_BIT
    ]
    foot_bodies = {f.body for f in any_robot.foot_geoms}
    names = {m.body(m.geom_bodyid[g]).name for g in on_floor}
    assert names == foot_bodies | {"world"}
    robot = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]
    assert all(m.geom_conaffinity[g] == OBSTACLE_BIT for g in robot)
    assert all(m.geom_contype[g] in (0, FLOOR_BIT) for g in robot)
    visual = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    assert visual, "visual meshes must be kept"


@pytest.mark.parametrize("robot_name", ["g1"])
def test_g1_armature_matches(robot_name):
    robot = robot_named(robot_name)
    m = robot.mj_model
    assert robot.armature["left_knee_joint"] == pytest.approx(0.025102)
    np.testing.assert_allclose(m.dof_armature[6:], robot.pin_model.armature[6:])
    assert (m.dof_armature[6:] > 0).all()
