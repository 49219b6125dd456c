"""TSID as a benchmark peer, timed in its own virtual environment.

TSID 1.7.1 is the only TSID that runs on this kind of machine, and only with ``pin==3.4.0``,
``cmeel-urdfdom>=4,<5`` and ``cmeel-tinyxml2<11`` (measured on the development machine), which
cannot share an interpreter with crosswbc (pin 3.8.0 for PlaCo). So TSID is never imported
here: :func:`run_tsid_benchmark` writes a JSON spec of a crosswbc stack (by default the
benchmark's standard stack, :mod:`compare.peers.stacks`: the same tasks, frames, gains and
targets as every other row) and runs :mod:`compare.peers.tsid_script` with the venv's
interpreter, which times each control step (``computeProblemData`` + ``solve`` +
``getActuatorForces``) and prints the statistics.

The venv is found through ``CROSSWBC_TSID_PYTHON`` (a python executable), else
``~/.cache/crosswbc/tsid-venv/bin/python``; :func:`setup_tsid_venv` creates the latter.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from scenarios import ComTask, JointLimitsTask, OrientationTask, PositionTask, PostureTask

from .stacks import FRAMES, standard_stack

ENV_VAR = "CROSSWBC_TSID_PYTHON"
DEFAULT_VENV = Path.home() / ".cache" / "crosswbc" / "tsid-venv"
REQUIREMENTS = ("tsid==1.7.1", "pin==3.4.0", "cmeel-urdfdom>=4,<5", "cmeel-tinyxml2<11")
SCRIPT = Path(__file__).with_name("tsid_script.py")


def tsid_python() -> Path | None:
    """The interpreter of the TSID venv: ``$CROSSWBC_TSID_PYTHON`` if set (``None`` when it is
    not an existing file), else the default venv's python if it exists, else ``None``."""
    configured = os.environ.get(ENV_VAR)
    if configured is not None:
        path = Path(configured).expanduser()
        return path if configured and path.is_file() else None
    default = DEFAULT_VENV / "bin" / "python"
    return default if default.is_file() else None


def setup_tsid_venv(venv: Path = DEFAULT_VENV, *, timeout: float = 1200.0) -> Path:
    """Create ``venv`` with TSID 1.7.1 and its pins (a few minutes; needs PyPI). Returns its
    python. Raises :class:`RuntimeError` with pip's output tail on failure."""
    venv = Path(venv).expanduser()
    python = venv / "bin" / "python"
    steps = [
        [sys.executable, "-m", "venv", str(venv)],
        [str(python), "-m", "pip", "install", "-q", "--upgrade", "pip"],
        [str(python), "-m", "pip", "install", "-q", *REQUIREMENTS],
        [str(python), "-c", "import tsid.tsid_pywrap, pinocchio"],
    ]
    for cmd in steps:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        if proc.returncode != 0:
            tail = (proc.stdout + proc.stderr).strip().splitlines()[-15:]
            raise RuntimeError(f"{' '.join(cmd)} failed:\n" + "\n".join(tail))
    return python


class UnsupportedStack(ValueError):
    """The stack holds something the TSID benchmark script does not express."""


def _task_spec(task, level: int) -> dict:
    """One motion task of the stack in the script's terms (relative targets only)."""
    kinds = {ComTask: "com", PositionTask: "position", OrientationTask: "orientation"}
    kind = "posture" if isinstance(task, PostureTask) else kinds.get(type(task))
    absolute = task.target is not None and task.target.absolute is not None
    if kind is None or task.trajectory is not None or absolute:
        raise UnsupportedStack(
            f"task {task.name!r} ({type(task).__name__}) is not a constant relative goal of "
            "kind com/position/orientation/posture"
        )
    g = task.gains
    if g.vmax is not None or g.amax is not None:
        raise UnsupportedStack(f"task {task.name!r} has saturated gains (TSID's PD has none)")
    spec = {"name": task.name, "kind": kind, "level": level, "kp": g.kp, "kd": g.damping}
    offset = task.target.values.tolist() if task.target is not None else [0.0] * task.dim
    if kind == "com":
        spec.update(axes=task.axes, offset=offset)
    elif kind in ("position", "orientation"):
        spec.update(frame=task.frame, offset=offset)
    elif task.joints is not None or task.pose != "stand" or task.target is not None:
        raise UnsupportedStack(f"task {task.name!r}: only the whole-body 'stand' posture")
    if kind == "orientation" and any(offset):
        raise UnsupportedStack(f"task {task.name!r}: only a held orientation")
    return spec


def benchmark_spec(robot, *, stack=None, steps: int, warmup: int = 20, dt: float = 0.002) -> dict:
    """The JSON spec of ``stack`` (default: the standard stack) on ``robot`` for
    :mod:`tsid_script`. Raises :class:`UnsupportedStack` for what the script cannot express."""
    from .placo_adapter import PEER_LIMITS, _strip_geometry

    stack = standard_stack(robot) if stack is None else stack
    levels = [tasks for _, tasks in stack.levels]
    tasks = [_task_spec(t, i) for i, level in enumerate(levels) for t in level]
    others = [c for c in stack.constraints if type(c) not in PEER_LIMITS]
    if others:
        raise UnsupportedStack(f"constraint {others[0].name!r} has no TSID counterpart here")
    if {c.frame for c in stack.contacts} != set(robot.soles) or len(stack.contacts) != 2:
        raise UnsupportedStack("the script models the robot's two soles as contacts")
    weight_base = 1e3
    for t in tasks:  # priority → weight, as PlaCo's levels (one weighted TSID level)
        t["weight"] = weight_base ** (len(levels) - 1 - t["level"])
    return {
        "urdf_text": _strip_geometry(robot.urdf_text),
        "dt": dt,
        "steps": int(steps),
        "warmup": int(warmup),
        "joint_names": list(robot.joint_names),
        "armature": dict(robot.armature),
        "q0": robot.standing_configuration("stand").tolist(),
        "q_posture": robot.pose("stand").tolist(),
        "soles": {c.frame: c.sole.corners().tolist() for c in stack.contacts},
        "mu": {c.frame: c.friction for c in stack.contacts},
        "w_force": 1e-5,
        "tasks": tasks,
        "joint_limits": any(isinstance(c, JointLimitsTask) for c in stack.constraints),
        "effort_limit": robot.effort_limit.tolist(),
        "q_min": robot.q_min.tolist(),
        "q_max": robot.q_max.tolist(),
        "v_max": robot.v_max.tolist(),
        "a_max": 1e3,
    }


def run_tsid_benchmark(
    robot_name: str = "g1", steps: int = 2000, *, timeout: float = 300.0
) -> dict | str:
    """Time TSID on the standard stack of ``robot_name``.

    Returns ``{median_us, p90_us, p99_us, max_us, steps, failures, ...}`` or a string saying
    why the benchmark was skipped (no venv configured, TSID failed to run...).
    """
    python = tsid_python()
    if python is None:
        configured = os.environ.get(ENV_VAR)
        where = (
            f"{ENV_VAR}={configured!r} is not a python executable"
            if configured is not None
            else f"no {DEFAULT_VENV}/bin/python and {ENV_VAR} unset"
        )
        return (
            f"TSID skipped: {where}; create the venv with "
            "`python -c 'from compare.peers import setup_tsid_venv; setup_tsid_venv()'` "
            f"({', '.join(REQUIREMENTS)})"
        )
    from scenarios import load_robot

    robot = load_robot(robot_name)
    if robot.name not in FRAMES:
        return f"TSID skipped: no standard-stack frames for robot {robot.name!r}"
    try:
        spec = benchmark_spec(robot, steps=steps)
    except UnsupportedStack as why:
        return f"TSID skipped: {why}"
    with tempfile.TemporaryDirectory(prefix="crosswbc-tsid-") as tmp:
        urdf = Path(tmp) / f"{robot.name}.urdf"
        urdf.write_text(spec.pop("urdf_text"))
        spec["urdf"] = str(urdf)
        spec_path = Path(tmp) / "spec.json"
        spec_path.write_text(json.dumps(spec))
        try:
            proc = subprocess.run(
                [str(python), str(SCRIPT), str(spec_path)],
                capture_output=True,
                text=True,
                timeout=timeout,
                cwd=tmp,
            )
        except (OSError, subprocess.TimeoutExpired) as exc:
            return f"TSID skipped: {python} could not run the benchmark ({exc})"
    if proc.returncode != 0:
        tail = proc.stderr.strip().splitlines()[-3:]
        return f"TSID skipped: the benchmark failed in {python}: " + " | ".join(tail)
    try:
        result = json.loads(proc.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return f"TSID skipped: unreadable benchmark output {proc.stdout[-200:]!r}"
    result.update(robot=robot.name, controller="tsid", solver="eiquadprog (HQuadProgFast)")
    return result
