"""Standalone TSID benchmark, run by the TSID venv's interpreter (never imported by crosswbc).

Usage: ``python tsid_script.py SPEC.json`` — prints one JSON object on stdout.

The spec (written by :func:`compare.peers.tsid_bench.run_tsid_benchmark`) holds the URDF path,
the rotor armature, the initial configuration, the sole rectangles, the task frames, gains and
weights, the limits and the number of steps. The problem is the standard stack of ``crosswbc bench`` in
TSID's terms: two ``Contact6d`` with the four sole corners (hard, priority 0), the CoM xy,
the right-hand position, the torso orientation and the posture as weighted tasks of priority
level 1, actuation and joint (position/velocity/acceleration) bounds as hard constraints. The
state is integrated with TSID's own accelerations (semi-implicit Euler), and every control
step is timed from new state to τ: ``computeProblemData`` + ``solve`` + ``getActuatorForces``.
Only the standard library, numpy, pinocchio and tsid are imported.
"""

from __future__ import annotations

import json
import sys
import time


def main(spec_path: str) -> dict:
    import numpy as np
    import pinocchio as pin
    import tsid.tsid_pywrap as tsid

    with open(spec_path) as f:
        spec = json.load(f)
    dt = float(spec["dt"])
    robot = tsid.RobotWrapper(spec["urdf"], [], pin.JointModelFreeFlyer(), False)
    model = robot.model()
    names = [model.names[i] for i in range(2, model.njoints)]
    if names != spec["joint_names"]:
        raise RuntimeError("TSID orders the joints differently from crosswbc")
    n = robot.na
    armature = np.array([spec["armature"].get(j, 0.0) for j in names])
    try:  # TSID 1.7.1's binding takes a non-const Eigen reference: unusable from Python
        robot.set_rotor_inertias(armature)
        robot.set_gear_ratios(np.ones(n))
        rotor = "armature as rotor inertia"
    except Exception:
        rotor = "no armature (set_rotor_inertias binding unusable)"

    q = np.array(spec["q0"], float)
    v = np.zeros(robot.nv)
    form = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
    form.computeProblemData(0.0, q, v)
    data = form.data()

    contacts = []
    for frame, corners in spec["soles"].items():
        points = np.array(corners, float).T  # 3 × 4, in the contact frame
        contact = tsid.Contact6d(
            "contact_" + frame, robot, frame, points, np.array([0.0, 0.0, 1.0]),
            float(spec["mu"]), 0.0, 1e4,
        )  # fmt: skip
        contact.setKp(np.zeros(6))
        contact.setKd(np.zeros(6))
        contact.setReference(robot.framePosition(data, model.getFrameId(frame)))
        form.addRigidContact(contact, float(spec["w_force"]), 1.0, 0)
        contacts.append(contact)

    kp, w = spec["kp"], spec["weights"]

    def damp(k):
        return 2.0 * np.sqrt(k)

    com = tsid.TaskComEquality("com", robot)
    com.setKp(kp["com"] * np.ones(3))
    com.setKd(damp(kp["com"]) * np.ones(3))
    com.setMask(np.array([1.0, 1.0, 0.0]))
    com_ref = robot.com(data).copy()
    com_ref[:2] += np.array(spec["com_offset"], float)
    form.addMotionTask(com, w["com"], 1, 0.0)

    hand = tsid.TaskSE3Equality("right_hand", robot, spec["hand_frame"])
    hand.setKp(kp["right_hand"] * np.ones(6))
    hand.setKd(damp(kp["right_hand"]) * np.ones(6))
    hand.setMask(np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]))
    hand.useLocalFrame(False)
    hand_ref = robot.framePosition(data, model.getFrameId(spec["hand_frame"])).copy()
    hand_ref.translation = hand_ref.translation + np.array(spec["hand_offset"], float)
    form.addMotionTask(hand, w["right_hand"], 1, 0.0)

    torso = tsid.TaskSE3Equality("torso", robot, spec["torso_frame"])
    torso.setKp(kp["torso"] * np.ones(6))
    torso.setKd(damp(kp["torso"]) * np.ones(6))
    torso.setMask(np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0]))
    torso.useLocalFrame(False)
    torso_ref = robot.framePosition(data, model.getFrameId(spec["torso_frame"])).copy()
    form.addMotionTask(torso, w["torso"], 1, 0.0)

    posture = tsid.TaskJointPosture("posture", robot)
    posture.setKp(kp["posture"] * np.ones(n))
    posture.setKd(damp(kp["posture"]) * np.ones(n))
    form.addMotionTask(posture, w["posture"], 1, 0.0)

    effort = np.array(spec["effort_limit"], float)
    actuation = tsid.TaskActuationBounds("actuation_bounds", robot)
    actuation.setBounds(-effort, effort)
    form.addActuationTask(actuation, 1.0, 0, 0.0)
    if hasattr(tsid, "TaskJointPosVelAccBounds"):
        bounds = tsid.TaskJointPosVelAccBounds("joint_bounds", robot, dt, False)
        bounds.setPositionBounds(np.array(spec["q_min"]), np.array(spec["q_max"]))
        bounds.setVelocityBounds(np.array(spec["v_max"]))
        bounds.setAccelerationBounds(float(spec["a_max"]) * np.ones(n))
        limits = "joint position/velocity/acceleration (TaskJointPosVelAccBounds)"
    else:
        bounds = tsid.TaskJointBounds("joint_bounds", robot, dt)
        v_max = np.array(spec["v_max"])
        bounds.setVelocityBounds(-v_max, v_max)
        limits = "joint velocity (TaskJointBounds)"
    form.addMotionTask(bounds, 1.0, 0, 0.0)

    def sample(x):
        s = tsid.TrajectorySample(len(x))
        s.value(x)
        return s

    com.setReference(sample(com_ref))
    traj_hand = tsid.TrajectorySE3Constant("hand", hand_ref)
    hand.setReference(traj_hand.computeNext())
    traj_torso = tsid.TrajectorySE3Constant("torso", torso_ref)
    torso.setReference(traj_torso.computeNext())
    posture.setReference(sample(np.array(spec["q_posture"], float)))

    solver = tsid.SolverHQuadProgFast("qp")
    solver.resize(form.nVar, form.nEq, form.nIn)

    steps, warmup = int(spec["steps"]), int(spec["warmup"])
    times = []
    failures = 0
    com_err0 = None
    t = 0.0
    for k in range(steps + warmup):
        t0 = time.perf_counter_ns()
        hqp = form.computeProblemData(t, q, v)
        sol = solver.solve(hqp)
        tau = form.getActuatorForces(sol)
        t1 = time.perf_counter_ns()
        if sol.status != 0:
            failures += 1
            break
        dv = form.getAccelerations(sol)
        if k >= warmup:
            times.append((t1 - t0) / 1e3)
        err = float(np.linalg.norm((com_ref - robot.com(form.data()))[:2]))
        com_err0 = err if com_err0 is None else com_err0
        v = v + dt * dv
        q = pin.integrate(model, q, dt * v)
        t += dt
    times_arr = np.array(times)
    return {
        "median_us": float(np.median(times_arr)) if times else float("nan"),
        "p90_us": float(np.percentile(times_arr, 90)) if times else float("nan"),
        "p99_us": float(np.percentile(times_arr, 99)) if times else float("nan"),
        "max_us": float(times_arr.max()) if times else float("nan"),
        "steps": len(times),
        "failures": failures,
        "tau_max_ratio": float(np.max(np.abs(tau) / effort)),
        "com_error_start": com_err0,
        "com_error_end": err,
        "nvar": int(form.nVar),
        "neq": int(form.nEq),
        "nin": int(form.nIn),
        "limits": limits,
        "model": rotor,
        "tsid": _version("tsid"),
        "pinocchio": pin.__version__,
    }


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "unknown"


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1])))
