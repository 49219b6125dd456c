"""The analytic controller's torques and accelerations stay those of a recorded reference.

The fixture ``tests/data/analytic_regression.npz`` holds τ (N·m) and q̈ (pinocchio convention)
of :class:`analytic.NullSpaceController` (``diagnostics=False``, the benchmark's setting) on
the states of :func:`compare.timing.state_sequence` with the stack the benchmark used then
(:func:`_tasks`, frozen here: joint-limit constraints included), one controller per case
stepping through the sequence in order (the joint-lock memory carries over), plus random
states that put joints inside their limit zones (the constraint level and its locks).

It was produced with the controller *before* its compiled kernels (commit
a812904, NumPy/LAPACK code) and must only be regenerated when a change of the control law is
meant to change the result::

    .venv/bin/python -m tests.test_analytic_regression

Both diagnostics settings must reproduce it to 1e-9 relative (‖Δ‖∞ ≤ 1e-9·max(‖ref‖∞, 1)).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from analytic import NullSpaceController
from compare.peers.stacks import contacts_for
from compare.timing import state_sequence
from scenarios import (
    ComTask,
    Gains,
    JointLimitsTask,
    Kinematics,
    OrientationTask,
    PositionTask,
    PostureTask,
    Stack,
    State,
    Target,
)

from .helpers import random_state, robot_named

FIXTURE = Path(__file__).parent / "data" / "analytic_regression.npz"
RTOL = 1e-9
# name: (robot, support, levels, number of states, state source)
CASES = {
    "g1_double": ("g1", "double", 4, 60, "bench"),
    "g1_single": ("g1", "single", 4, 60, "bench"),
    "g1_free": ("g1", "free", 4, 60, "bench"),
    "g1_double_8": ("g1", "double", 8, 30, "bench"),
    "g1_free_8": ("g1", "free", 8, 20, "bench"),
    "talos_double": ("talos", "double", 4, 30, "bench"),
    "g1_double_random": ("g1", "double", 4, 30, "random"),
}


FRAMES = {
    "g1": ("right_rubber_hand", "left_rubber_hand", "torso_link", "head_link"),
    "talos": ("arm_right_7_link", "arm_left_7_link", "torso_2_link", "head_2_link"),
}


def _tasks(robot, levels: int) -> list:
    """The benchmark's stack when the fixture was recorded: COG xy (1), right hand (2),
    torso (3), left hand, right-hand orientation, head, COG height, posture (last)."""
    rhand, lhand, torso, head = FRAMES[robot.name]
    pool = [
        lambda p: ComTask("cog", axes="xy", priority=p, gains=Gains(400.0)),
        lambda p: PositionTask(
            "right_hand", frame=rhand, priority=p, target=Target(relative=(0.1, -0.05, 0.1))
        ),
        lambda p: OrientationTask("torso", frame=torso, priority=p),
        lambda p: PositionTask(
            "left_hand", frame=lhand, priority=p, target=Target(relative=(0.05, 0.05, 0.05))
        ),
        lambda p: OrientationTask("right_hand_rot", frame=rhand, priority=p),
        lambda p: OrientationTask("head", frame=head, priority=p),
        lambda p: ComTask("cog_z", axes="z", priority=p, gains=Gains(100.0)),
    ]
    tasks = [make(i + 1) for i, make in enumerate(pool[: levels - 1])]
    tasks.append(PostureTask("posture", priority=levels, gains=Gains(30.0), pose="stand"))
    tasks.append(JointLimitsTask(margin=0.1, lock_offset=0.05))
    return tasks


def _states(robot, count: int, source: str) -> list[State]:
    if source == "bench":
        return state_sequence(robot, count)
    rng = np.random.default_rng(7)
    return [State(*random_state(robot, rng, speed=0.5), t=0.002 * k) for k in range(count)]


def run_case(name: str, *, diagnostics: bool = False) -> dict[str, np.ndarray]:
    """τ and q̈ (stacked over the states) of one case."""
    robot_name, support, levels, count, source = CASES[name]
    robot = robot_named(robot_name)
    states = _states(robot, count, source)
    stack = Stack(robot, _tasks(robot, levels), contacts_for(robot, support))
    kin = Kinematics(robot)
    kin.update(states[0].q, states[0].v)
    stack.start(kin)
    ctrl = NullSpaceController(robot, diagnostics=diagnostics)
    taus, qdds = [], []
    for state in states:
        cmd = ctrl.compute(state, stack)
        taus.append(cmd.tau)
        qdds.append(cmd.qdd)
    return {f"{name}/tau": np.array(taus), f"{name}/qdd": np.array(qdds)}


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    with np.load(FIXTURE) as data:
        return dict(data)


@pytest.mark.parametrize("diagnostics", [False, True])
@pytest.mark.parametrize("name", list(CASES))
def test_matches_recorded_reference(reference, name, diagnostics):
    got = run_case(name, diagnostics=diagnostics)
    for key, value in got.items():
        ref = reference[key]
        assert value.shape == ref.shape, key
        scale = np.maximum(np.abs(ref).max(axis=1), 1.0)
        err = np.abs(value - ref).max(axis=1) / scale
        assert err.max() <= RTOL, f"{key}: relative error {err.max():.3g} at state {err.argmax()}"


def write_fixture(path: Path = FIXTURE) -> None:
    """Record every case with the current controller (see the module docstring)."""
    out: dict[str, np.ndarray] = {}
    for name in CASES:
        out.update(run_case(name))
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **out)
    print(f"wrote {path} ({len(out)} arrays)", file=sys.stderr)


if __name__ == "__main__":
    write_fixture()
