"""Standalone TSID benchmark, run by the TSID venv's interpreter (never imported by crosswbc).

Usage: ``python tsid_script.py SPEC.json`` — prints one JSON object on stdout.

The spec (written by :func:`compare.peers.tsid_bench.run_tsid_benchmark`) holds the URDF path,
the rotor armature, the initial configuration, the sole rectangles, the stack's tasks (kind,
frame, axes, relative offset, kp, kd, weight), the limits and the number of steps. The problem
is crosswbc's stack in TSID's terms: two ``Contact6d`` with the four sole corners (hard,
priority 0), every task weighted in priority level 1 (CoM axes, frame positions and
orientations as masked ``TaskSE3Equality``, the posture), actuation and joint
(position/velocity/acceleration) bounds as hard constraints. The
state is integrated with TSID's own accelerations (semi-implicit Euler), and every control
step is timed from new state to τ: ``computeProblemData`` + ``solve`` + ``getActuatorForces``.
Only the standard library, numpy, pinocchio and tsid are imported.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import pinocchio as pin
import tsid.tsid_pywrap as tsid

AXES_INDEX = {"x": 0, "y": 1, "z": 2}


def main(spec_path: str) -> dict:
    """The benchmark of the spec at ``spec_path``: the JSON object the script prints."""
    with open(spec_path) as f:
        spec = json.load(f)
    dt = float(spec["dt"])
    robot = tsid.RobotWrapper(spec["urdf"], [], pin.JointModelFreeFlyer(), False)
    model = robot.model()
    rotor = _set_armature(robot, model, spec)
    q = np.array(spec["q0"], float)
    v = np.zeros(robot.nv)
    form = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
    form.computeProblemData(0.0, q, v)
    data = form.data()
    _add_contacts(form, robot, model, data, spec)
    com_tasks = _add_motion_tasks(form, robot, model, data, spec)
    effort = np.array(spec["effort_limit"], float)
    actuation = tsid.TaskActuationBounds("actuation_bounds", robot)
    actuation.setBounds(-effort, effort)
    form.addActuationTask(actuation, 1.0, 0, 0.0)
    limits = _add_joint_bounds(form, robot, spec, dt)
    times, failures, tau, com_err0, err = _run(form, robot, model, spec, q, v, com_tasks)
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


def _set_armature(robot: tsid.RobotWrapper, model: pin.Model, spec: dict) -> str:
    """Check that TSID orders the joints as crosswbc does and give it the rotor armature;
    returns how the armature is modelled."""
    names = [model.names[i] for i in range(2, model.njoints)]
    if names != spec["joint_names"]:
        raise RuntimeError("TSID orders the joints differently from crosswbc")
    n = robot.na
    armature = np.array([spec["armature"].get(j, 0.0) for j in names])
    try:  # TSID 1.7.1's binding takes a non-const Eigen reference: unusable from Python
        robot.set_rotor_inertias(armature)
        robot.set_gear_ratios(np.ones(n))
        return "armature as rotor inertia"
    except Exception:
        return "no armature (set_rotor_inertias binding unusable)"


def _add_contacts(
    form: tsid.InverseDynamicsFormulationAccForce,
    robot: tsid.RobotWrapper,
    model: pin.Model,
    data: pin.Data,
    spec: dict,
) -> None:
    """Both soles as hard ``Contact6d`` on their four corners (priority 0)."""
    for frame, corners in spec["soles"].items():
        points = np.array(corners, float).T  # 3 × 4, in the contact frame
        contact = tsid.Contact6d(
            "contact_" + frame, robot, frame, points, np.array([0.0, 0.0, 1.0]),
            float(spec["mu"][frame]), 0.0, 1e4,
        )  # fmt: skip
        contact.setKp(np.zeros(6))
        contact.setKd(np.zeros(6))
        contact.setReference(robot.framePosition(data, model.getFrameId(frame)))
        form.addRigidContact(contact, float(spec["w_force"]), 1.0, 0)


def _sample(x: np.ndarray) -> tsid.TrajectorySample:
    s = tsid.TrajectorySample(len(x))
    s.value(x)
    return s


def _add_motion_tasks(
    form: tsid.InverseDynamicsFormulationAccForce,
    robot: tsid.RobotWrapper,
    model: pin.Model,
    data: pin.Data,
    spec: dict,
) -> list[tuple[np.ndarray, list[str]]]:
    """Every task of the spec, weighted in priority level 1; returns the COM tasks'
    ``(reference, axes)``."""
    n = robot.na
    motion = []  # (task, reference sample or SE3 trajectory, com axes or None)
    for t in spec["tasks"]:
        kp, kd, w = float(t["kp"]), float(t["kd"]), float(t["weight"])
        if t["kind"] == "com":
            task = tsid.TaskComEquality(t["name"], robot)
            task.setKp(kp * np.ones(3))
            task.setKd(kd * np.ones(3))
            mask = np.zeros(3)
            ref = robot.com(data).copy()
            for axis, value in zip(t["axes"], t["offset"], strict=True):
                mask[AXES_INDEX[axis]] = 1.0
                ref[AXES_INDEX[axis]] += value
            task.setMask(mask)
            task.setReference(_sample(ref))
            motion.append((task, ref, list(t["axes"])))
        elif t["kind"] in ("position", "orientation"):
            task = tsid.TaskSE3Equality(t["name"], robot, t["frame"])
            task.setKp(kp * np.ones(6))
            task.setKd(kd * np.ones(6))
            linear = t["kind"] == "position"
            task.setMask(np.array([1.0] * 3 + [0.0] * 3 if linear else [0.0] * 3 + [1.0] * 3))
            task.useLocalFrame(False)
            ref = robot.framePosition(data, model.getFrameId(t["frame"])).copy()
            if linear:
                ref.translation = ref.translation + np.array(t["offset"], float)
            traj = tsid.TrajectorySE3Constant(t["name"], ref)
            task.setReference(traj.computeNext())
            motion.append((task, None, None))
        elif t["kind"] == "posture":
            task = tsid.TaskJointPosture(t["name"], robot)
            task.setKp(kp * np.ones(n))
            task.setKd(kd * np.ones(n))
            task.setReference(_sample(np.array(spec["q_posture"], float)))
            motion.append((task, None, None))
        else:
            raise RuntimeError(f"unknown task kind {t['kind']!r}")
        form.addMotionTask(task, w, 1, 0.0)
    return [(ref, axes) for _, ref, axes in motion if axes is not None]


def _add_joint_bounds(
    form: tsid.InverseDynamicsFormulationAccForce, robot: tsid.RobotWrapper, spec: dict, dt: float
) -> str:
    """The joint bounds as a hard constraint when the spec asks for them; returns which."""
    n = robot.na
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
    if spec["joint_limits"]:
        form.addMotionTask(bounds, 1.0, 0, 0.0)
    else:
        limits = "none"
    return limits


def _com_error(
    robot: tsid.RobotWrapper, form: tsid.InverseDynamicsFormulationAccForce, com_tasks: list
) -> float:
    """‖COM − its reference‖ over the first COM task's axes (0 without one)."""
    if not com_tasks:
        return 0.0
    ref, axes = com_tasks[0]
    idx = [AXES_INDEX[a] for a in axes]
    return float(np.linalg.norm((ref - robot.com(form.data()))[idx]))


def _run(
    form: tsid.InverseDynamicsFormulationAccForce,
    robot: tsid.RobotWrapper,
    model: pin.Model,
    spec: dict,
    q: np.ndarray,
    v: np.ndarray,
    com_tasks: list,
) -> tuple[list[float], int, np.ndarray, float | None, float]:
    """The timed steps (state integrated with TSID's accelerations, semi-implicit Euler):
    ``(times µs after the warm-up, failures, last τ, first and last COM error)``."""
    dt = float(spec["dt"])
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
        err = _com_error(robot, form, com_tasks)
        com_err0 = err if com_err0 is None else com_err0
        v = v + dt * dv
        q = pin.integrate(model, q, dt * v)
        t += dt
    return times, failures, tau, com_err0, err


def _version(dist: str) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return "unknown"


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1])))
