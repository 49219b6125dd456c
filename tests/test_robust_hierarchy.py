"""The robust hierarchy (hqp.robust, issue 11.1) against the strict one.

Where no level is blocked the two modes are the same solve (to 1e-9 relative on τ); where
the COG asks for more than the soles' CoP allows, strict keeps the balance level's optimum
and robust trades some of it for the levels below, inside the same inequalities.
"""

from __future__ import annotations

import numpy as np
import pytest

import hqp
from compare.timing import state_sequence
from scenarios import (
    Gains,
    PositionTask,
    PostureTask,
    Stack,
    State,
    SurfaceContact,
    Target,
    balance_tasks,
)

SOLVERS = ["hidaqp", "quadprog"]


def _stack(robot, *, com_shift: float) -> Stack:
    return Stack(
        robot,
        [
            *balance_tasks(priority=1, target=Target(relative=(com_shift, 0.0, 0.0))),
            PositionTask(
                "hand",
                frame="right_rubber_hand",
                priority=2,
                target=Target(relative=(0.05, 0.0, 0.05)),
            ),
            PostureTask("posture", priority=3, gains=Gains(kp=30.0)),
        ],
        contacts=[SurfaceContact(frame) for frame in robot.soles],
    )


def _pair(robot, stack, state, solver):
    out = {}
    for hierarchy in ("strict", "robust"):
        ctrl = hqp.HQPController(robot, solver=solver, options=hqp.HQPOptions(hierarchy=hierarchy))
        out[hierarchy] = ctrl.compute(state, stack)
    return out["strict"], out["robust"]


@pytest.mark.parametrize("solver", SOLVERS)
def test_robust_equals_strict_where_no_level_is_blocked(g1, solver):
    """The bench's states (joints oscillating about the stance) and a fast random joint
    velocity, the COG held: a 1 cm COG step at kp = 400 would already ask 4 m/s², beyond the
    CoP's ~1 m/s², and block the level."""
    rng = np.random.default_rng(3)
    v = np.zeros(g1.nv)
    v[6:] = 0.2 * rng.standard_normal(g1.nv - 6)
    states = [*state_sequence(g1, 300)[::100], State(g1.standing_configuration("stand"), v, 0.0)]
    stack = _stack(g1, com_shift=0.0)
    for state in states:
        strict, robust = _pair(g1, stack, state, solver)
        assert not any(level.blocked_by for level in robust.levels)
        scale = np.abs(strict.tau).max()
        assert np.abs(robust.tau - strict.tau).max() <= 1e-9 * scale
        assert np.abs(robust.qdd - strict.qdd).max() <= 1e-9 * max(1.0, np.abs(strict.qdd).max())


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_blocked_balance_level_gives_way_and_keeps_the_levels_below(g1, solver):
    """A 15 cm COG step at kp = 400 asks for 60 m/s², far beyond the CoP's ~1 m/s²."""
    q0 = g1.standing_configuration("stand")
    stack = _stack(g1, com_shift=0.15)
    strict, robust = _pair(g1, stack, State(q0, np.zeros(g1.nv), 0.0), solver)
    balance_s, balance_r = strict.level("balance"), robust.level("balance")
    assert balance_r.blocked_by, "the CoP rows block the balance level"
    assert any(":cop_" in row for row in balance_r.blocked_by)

    def residual(cmd, task):  # the whole level's: balance and momentum share one
        return np.linalg.norm(list(cmd.level(task).residuals.values()))

    # robust gives way on the blocked level, within the bound of hqp.robust ...
    relaxation = hqp.HQPOptions().robust_relaxation
    assert residual(strict, "balance") - 1e-9 <= residual(robust, "balance")
    assert residual(robust, "balance") <= (1 + relaxation) * residual(strict, "balance")
    assert "relaxed" in balance_r.status and "relaxed" not in balance_s.status
    # ... and the levels below keep more of what they ask: the hand is met in both (robust to
    # the one call's bias, its relaxed point is not polished), the
    # posture's error is cut by more than half (155 -> 26 rad/s² here)
    assert residual(robust, "hand") <= 1e-6 and residual(strict, "hand") <= 1e-8
    assert residual(robust, "posture") < 0.5 * residual(strict, "posture")
    # both stay inside the soles' limits and the torque limits
    for cmd in (strict, robust):
        assert np.all(np.isfinite(cmd.tau))
        assert np.all(np.abs(cmd.tau) <= g1.effort_limit * (1 + 1e-6))


def test_the_backends_agree_on_the_relaxed_hierarchy(g1):
    """The one-call solver and the cascade solve the same relaxed problem (the one call to
    its O(rho_soft) = 1e-4 bias: the relaxed point is not polished, hqp.robust)."""
    q0 = g1.standing_configuration("stand")
    stack = _stack(g1, com_shift=0.05)
    state = State(q0, np.zeros(g1.nv), 0.0)
    taus = [hqp.HQPController(g1, solver=solver).compute(state, stack).tau for solver in SOLVERS]
    assert np.abs(taus[0] - taus[1]).max() <= 1e-3 * np.abs(taus[1]).max()


def test_a_step_after_a_relaxed_one_is_relaxed_the_same_way(g1, monkeypatch):
    """After a relaxed step the next one is expected blocked: its closed-form pass covers the
    screened levels only (hqp.robust.solve_expected_blocked). On the same state it finds the
    same blocked level, the same box (to the one call's bias) and the same torques; where
    the demand is gone it solves the step as any other (here: the fast path)."""
    import hqp.controller

    taken = []
    expected = hqp.controller.solve_expected_blocked

    def spy(*args, **kwargs):
        answer = expected(*args, **kwargs)
        taken.append(answer is not None)
        return answer

    monkeypatch.setattr(hqp.controller, "solve_expected_blocked", spy)
    q0 = g1.standing_configuration("stand")
    state = State(q0, np.zeros(g1.nv), 0.0)
    ctrl = hqp.HQPController(g1)
    first = ctrl.compute(state, _stack(g1, com_shift=0.05))
    relaxed_first = dict(ctrl.last.blocked.relaxed)
    assert relaxed_first and taken == []
    again = ctrl.compute(state, _stack(g1, com_shift=0.05))
    assert taken == [True]
    relaxed_again = ctrl.last.blocked.relaxed
    assert relaxed_again.keys() == relaxed_first.keys()
    for k, width in relaxed_first.items():
        assert abs(relaxed_again[k] - width) <= 1e-3 * width
    assert np.abs(again.tau - first.tau).max() <= 1e-3 * np.abs(first.tau).max()
    assert again.level("balance").blocked_by == first.level("balance").blocked_by
    held = ctrl.compute(state, _stack(g1, com_shift=0.0))
    assert taken == [True, False] and ctrl.last.path == "fast"
    fresh = hqp.HQPController(g1).compute(state, _stack(g1, com_shift=0.0))
    assert np.array_equal(held.tau, fresh.tau)
