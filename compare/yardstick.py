"""A yardstick of the machine's speed, timed in the same run: PlaCo's standard step.

A solve time in milliseconds says as much about the machine as about the controller: on the
2-core VM crosswbc is developed on, every controller's step swings by 1.5–2× within minutes,
with nothing else running. A speed target is therefore checked against a step timed on the
same machine at the same moment, interleaved with the controller's own (ratios within one
run, as ``crosswbc bench`` does).

The yardstick is one control step of PlaCo (third-party code: crosswbc's changes cannot move
it) on the benchmark's standard problem: G1 in double support, the standard stack of
:func:`compare.peers.stacks.standard_stack`, the states of :func:`compare.timing.state_sequence`
in a cycle — the PlaCo row of the bench's main table. A run asks for it when one of its
scenario's claims on the controller that drives it is a
:class:`scenarios.claims.SolveTimeRatio`; the harness then times one yardstick step after the
controllers' computes at every control step.

:data:`REFERENCE_US` converts a target stated in milliseconds on a given machine: the issue
that set hqp's binding targets ("median solve time ≤ 1 ms" in the CoP-limited COG motion)
measured PlaCo's standard step at 366 µs in the same run, so 1 ms there is 2.73 yardsticks.
"""

from __future__ import annotations

import time

from scenarios import CrossWBCError, Kinematics, Stack, State
from scenarios import claims as spec
from scenarios.scenario import Scenario, cached_robot

from .peers.stacks import standard_stack
from .timing import controller_factories, state_sequence

REFERENCE_US = 366.0  # µs: PlaCo's standard step on the machine where the ms targets were set
ROBOT = "g1"
STATES = 300  # the bench's standard states, cycled


class Yardstick:
    """PlaCo's standard step, timed one step at a time (:meth:`tick`); ``controller`` and
    ``stack`` are the PlaCo controller and the standard stack it solves.

    Raises:
        CrossWBCError: PlaCo is not installed (``pip install placo``).
    """

    def __init__(self, *, dt: float = 0.002) -> None:
        robot = cached_robot(ROBOT)
        factory = controller_factories(robot, ["placo"], dt).get("placo")
        if factory is None:
            raise CrossWBCError(
                "the solve-time yardstick is PlaCo's standard step, and placo is not "
                "installed: pip install 'placo>=0.10.2,<0.11'"
            )
        self.controller = factory()
        self.stack: Stack = standard_stack(robot, levels=4, support="double")
        self._states: list[State] = state_sequence(robot, STATES, dt)
        kin = Kinematics(robot)
        kin.update(self._states[0].q, self._states[0].v)
        self.stack.start(kin)
        self.controller.compute(self._states[0], self.stack)  # its first call, untimed
        self._k = 0

    def tick(self) -> float:
        """One yardstick step on the next standard state: its wall time (s)."""
        self._k += 1
        state = self._states[self._k % len(self._states)]
        started = time.perf_counter()
        self.controller.compute(state, self.stack)
        return time.perf_counter() - started


def needs_yardstick(scenario: Scenario, driver: str) -> bool:
    """Whether a claim of the scenario on the runs ``driver`` drives is stated in yardsticks
    (claims are measured on the run their controller drove)."""
    return any(
        isinstance(c, spec.SolveTimeRatio) and driver in c.controllers
        for c in scenario.expect.claims
    )
