"""``reset()`` of both controllers: a second run from the same state is bit-identical to a
new controller's (everything that carries memory from one step to the next is forgotten)."""

from __future__ import annotations

import numpy as np
import pytest

from analytic import NullSpaceController
from hqp import HQPController, HQPOptions
from scenarios import load_scenario


def _run(controller, scenario, steps: int) -> np.ndarray:
    """The torques of a closed-loop run of ``steps`` control steps from the scenario's
    initial state, with a new stack (tasks anchor their own goals per run)."""
    robot = controller.robot
    sim = scenario.make_simulator(robot)
    stack = scenario.build_stack(robot)
    taus = []
    for _ in range(steps):
        state = sim.state
        tau = controller.compute(state, scenario.stack_at(stack, state.t)).tau
        taus.append(tau.copy())
        sim.step(tau)
    return np.array(taus)


# Each case carries memory between steps: without reset() the second run of hidaqp on
# cop_limited_cog differs from a new controller's from step 120 on (DAQP models warm-started
# from the first run's working sets), the proxqp cascade's on friction_limited_cog from step
# 29 (per-level warm starts); the analytic run ends with the elbow locked.
CASES = {
    "hqp-hidaqp": ("cop_limited_cog", 150, "hidaqp"),
    "hqp-proxqp-cascade": ("friction_limited_cog", 60, "proxqp"),
    "analytic": ("reach_unreachable", 200, None),
}


@pytest.mark.parametrize("case", CASES.values(), ids=CASES)
def test_a_run_after_reset_is_bit_identical_to_a_new_controllers(case):
    name, steps, solver = case
    scenario = load_scenario(name)
    robot = scenario.load_robot()

    def make():
        if solver is None:
            return NullSpaceController(robot, cond_cutoff=scenario.cond_cutoff)
        return HQPController(robot, solver=solver, options=HQPOptions(dt=scenario.dt))

    used = make()
    first = _run(used, scenario, steps)
    if solver is None:
        assert used.locks.locks  # the lock hysteresis holds state
    else:
        assert used.last is not None
    used.reset()
    if solver is None:
        assert not used.locks.locks and used.last_solution is None
    else:
        assert used.last is None
    again = _run(used, scenario, steps)
    fresh = _run(make(), scenario, steps)
    np.testing.assert_array_equal(again, fresh)
    np.testing.assert_array_equal(first, fresh)
