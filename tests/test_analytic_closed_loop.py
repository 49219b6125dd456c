"""Analytic controller in closed loop with MuJoCo (short runs).

* Joint-limit locking (thesis §5.1, Fig. 5.4): G1 standing reaches for a target beyond reach;
  the right elbow enters its activation zone, is locked, never passes the lock position, and
  the hand's κ(Λ*⁻¹) grows past the cutoff 20, at which point the hand is told to stay (as in
  the thesis).
* Free flight (ch. 6): angular momentum about the CoM is conserved while the joints move.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import scenarios as sc
from analytic import NullSpaceController

from .helpers import robot_named

HAND = "right_rubber_hand"
ELBOW = "right_elbow_joint"


def _reach_stack(robot, hand_task, margin, lock_offset):
    return sc.Stack(
        robot,
        [
            sc.ComTask("com", axes="xy", priority=1),
            hand_task,
            sc.OrientationTask("torso", frame="torso_link", priority=3),
            sc.PostureTask("posture", priority=4, pose="stand", gains=sc.Gains(kp=10.0)),
            sc.JointLimitsTask(
                "elbow_limit", joints=[ELBOW], margin=margin, lock_offset=lock_offset
            ),
        ],
        [sc.SurfaceContact(f) for f in robot.soles],
    )


def test_g1_elbow_lock_and_feasibility_cutoff():
    robot = robot_named("g1")
    sim = sc.Simulator(robot, timestep=0.002)
    sim.reset(robot.standing_configuration("stand"))
    ctrl = NullSpaceController(robot, cond_cutoff=20.0)
    # G1's arm is straight at elbow ≈ 1.5 rad, far from its hard limit 2.09 rad; a wide
    # activation zone with the lock 0.05 rad inside it (as in the thesis: zone 0.5 rad, lock
    # 0.05 rad inside) stops the elbow at 1.044 rad, before full stretch.
    margin, lock_offset = 1.1, 1.05
    upper = robot.q_max[robot.joint_index(ELBOW)]
    q_lock, zone = upper - lock_offset, upper - margin
    # Hand target 1 m to the right (and a bit forward) of its start: beyond reach.
    d = np.array([0.3, -1.0, 0.0]) / np.linalg.norm([0.3, -1.0, 0.0])
    # Velocity-saturated reach (3.43–3.44) as in the thesis's Fig. 5.4 (there 0.2 m/s).
    reach = sc.PositionTask(
        "hand",
        frame=HAND,
        priority=2,
        gains=sc.Gains(kp=30.0, vmax=0.3),
        target=sc.Target(relative=tuple(d)),
    )
    stack = _reach_stack(robot, reach, margin, lock_offset)
    j = 7 + robot.joint_index(ELBOW)
    kappas, elbow, locked_at, crossed_at = [], [], None, None
    for step in range(1000):
        state = sim.state
        cmd = ctrl.compute(state, stack)
        assert np.all(np.isfinite(cmd.tau))
        hand = cmd.level("hand")
        kappas.append(hand.cond_Lambda_inv)
        elbow.append(state.q[j])
        if locked_at is None and f"elbow_limit:{ELBOW}" in cmd.active:
            locked_at = step
            assert cmd.levels[0].priority == 0 and cmd.levels[0].rank == 1
        if crossed_at is None and not hand.feasible:
            crossed_at = step
            assert "cutoff" in hand.note
            # Thesis: when the cutoff is reached, command the hand to stay where it is.
            ctrl.kin.update(state.q, state.v)
            here = ctrl.kin.placement(robot.frame_id(HAND)).translation
            hold = sc.PositionTask(
                "hand", frame=HAND, priority=2, target=sc.Target(absolute=tuple(here))
            )
            stack = _reach_stack(robot, hold, margin, lock_offset)
        sim.step(cmd.tau)
        if crossed_at is not None and step > crossed_at + 10:
            break
    assert locked_at is not None, "the elbow never entered its activation zone"
    assert crossed_at is not None and crossed_at > locked_at
    assert kappas[0] < 20.0 < max(kappas)
    elbow = np.array(elbow)
    assert elbow[: locked_at + 1].max() >= zone - 0.02
    assert elbow.max() < q_lock + 0.01  # never passes the lock position
    assert sim.state.q[2] > 0.3  # still standing


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_free_flight_conserves_angular_momentum(name):
    """No contacts, joints tracking a sine: angular momentum about the CoM stays constant
    (the CoM is uncontrollable and falls with gravity)."""
    robot = robot_named(name)
    sim = sc.Simulator(robot, timestep=0.002)
    q0 = robot.standing_configuration("stand")
    q0[2] += 3.0
    rng = np.random.default_rng(0)
    v0 = np.zeros(robot.nv)
    v0[3:6] = rng.normal(size=3) * 0.3
    sim.reset(q0, v0)
    joints = [j for j in robot.joint_names if "shoulder" in j or "arm" in j][:4]
    posture = sc.PostureTask(
        "arms",
        joints=joints,
        priority=2,
        gains=sc.Gains(kp=50.0),
        trajectory=sc.Sine(amplitude=(0.3,) * len(joints), frequency=1.0),
    )
    stack = sc.Stack(robot, [sc.ComTask("com", priority=1), posture], [])
    ctrl = NullSpaceController(robot)
    model, data = robot.pin_model, robot.pin_model.createData()
    momenta = []
    for _ in range(150):
        state = sim.state
        cmd = ctrl.compute(state, stack)
        assert not cmd.level("com").feasible and cmd.level("com").rank == 0
        pin.computeCentroidalMomentum(model, data, state.q, state.v)
        momenta.append(data.hg.angular.copy())
        sim.step(cmd.tau)
    momenta = np.array(momenta)
    drift = np.abs(momenta - momenta[0]).max()
    assert drift < 1e-2 * (1 + np.abs(momenta[0]).max()), drift


def test_g1_stands_and_tracks_with_predicted_contact_wrenches():
    """The brief's 4-level stack (COG xy, right hand, torso, posture) on two soles in MuJoCo:
    the robot stays upright, the hand follows a sine and the predicted contact wrenches
    (2.21) match MuJoCo's measured ones."""
    robot = robot_named("g1")
    sim = sc.Simulator(robot, timestep=0.002)
    sim.reset(robot.standing_configuration("stand"))
    stack = sc.Stack(
        robot,
        [
            sc.ComTask("com", axes="xy"),
            sc.PositionTask(
                "hand",
                frame=HAND,
                priority=2,
                trajectory=sc.Sine(amplitude=(0.05, 0.05, 0.05), frequency=0.5),
            ),
            sc.OrientationTask("torso", frame="torso_link", priority=3),
            sc.PostureTask("posture", priority=4, pose="stand", gains=sc.Gains(kp=20.0)),
        ],
        [sc.SurfaceContact(f) for f in robot.soles],
    )
    ctrl = NullSpaceController(robot)
    hand_task = stack.task("hand")
    worst_force, worst_hand, worst_tilt = 0.0, 0.0, 0.0
    for step in range(300):
        state = sim.state
        cmd = ctrl.compute(state, stack)
        assert all(lv.feasible for lv in cmd.levels[:3])
        if step > 100:
            kin = ctrl.kin
            worst_hand = max(
                worst_hand, float(np.linalg.norm(hand_task.evaluate(kin, state.t).error))
            )
            origins = {f: kin.placement(robot.frame_id(f)).translation for f in robot.soles}
        sim.step(cmd.tau)
        if step > 100:
            measured = sim.contact_wrenches(origins)
            for f in robot.soles:
                worst_force = max(
                    worst_force, float(np.abs(measured[f][:3] - cmd.contact_wrenches[f][:3]).max())
                )
        R = pin.Quaternion(sim.state.q[3:7]).matrix()
        worst_tilt = max(worst_tilt, float(np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))))
    assert worst_tilt < 3.0
    assert worst_hand < 0.02
    assert worst_force < 0.5  # N, of ~330 N weight
