"""G1 stands for 3 s under joint PD plus contact-consistent gravity compensation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from scenarios.contacts import SurfaceContact
from scenarios.kinematics import Kinematics
from scenarios.sim import Simulator


def _contact_consistent_gravity(kin, contacts):
    """Min-norm (τ, f) with h = Sᵀτ + Jcᵀ f: the joint torques that hold the robot still."""
    n = kin.robot.n
    Jc = np.vstack([c.jacobian(kin) for c in contacts])
    S_T = np.vstack([np.zeros((6, n)), np.eye(n)])
    sol = np.linalg.lstsq(np.hstack([S_T, Jc.T]), kin.h, rcond=None)[0]
    return sol[:n]


def test_g1_stands_three_seconds(g1):
    sim = Simulator(g1, timestep=0.002)
    q0 = g1.standing_configuration("stand")
    sim.reset(q0)
    kin = Kinematics(g1)
    contacts = [SurfaceContact(f).bind(g1) for f in g1.soles]
    # Gains scale with each joint's torque limit: a uniform kd destabilizes the light wrists
    # (explicit damping kd·dt/I > 2 with I = armature).
    kp, kd = 4.0 * g1.effort_limit, 0.1 * g1.effort_limit
    tilts, forces = [], []
    for _ in range(1500):
        st = sim.state
        kin.update(st.q, st.v)
        tau = _contact_consistent_gravity(kin, contacts)
        tau += kp * (q0[7:] - st.q[7:]) - kd * st.v[6:]
        sim.step(tau)
        R = pin.Quaternion(sim.state.q[3:7]).matrix()
        tilts.append(np.degrees(np.arccos(np.clip(R[2, 2], -1, 1))))
        kin.update(sim.state.q, sim.state.v)
        origins = {c.frame: kin.placement(g1.frame_id(c.frame)).translation for c in contacts}
        w = sim.contact_wrenches(origins)
        forces.append(sum(wr[2] for wr in w.values()))
    assert max(tilts) < 1.0
    weight = g1.mass * 9.81
    assert abs(np.mean(forces[-100:]) - weight) / weight < 0.01


def test_plain_gravity_compensation_is_not_enough(g1):
    """The dissertation's point (§2.1): g(q)[6:] ignores the support; the robot falls."""
    sim = Simulator(g1, timestep=0.002)
    q0 = g1.standing_configuration("stand")
    sim.reset(q0)
    kin = Kinematics(g1)
    for _ in range(1500):
        st = sim.state
        kin.update(st.q, st.v)
        sim.step(kin.gravity[6:] + 4.0 * g1.effort_limit * (q0[7:] - st.q[7:]))
    R = pin.Quaternion(sim.state.q[3:7]).matrix()
    assert np.degrees(np.arccos(np.clip(R[2, 2], -1, 1))) > 10.0
