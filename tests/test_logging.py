"""The ``crosswbc`` loggers: silent by default, events logged when they begin and end (not at
every control step), nothing gathered when nobody listens, and ``crosswbc run -v``."""

from __future__ import annotations

import logging
import subprocess
import sys

import numpy as np
import pytest

import scenarios as sc
from analytic import NullSpaceController
from compare.cli import main
from hqp import HQPController
from scenarios.logs import Episodes


def _state(robot, t: float) -> sc.State:
    return sc.State(robot.standing_configuration("stand"), np.zeros(robot.nv), t)


def _infeasible(robot) -> sc.Stack:
    """Soles asked to press 10 kN each: level 0 (dynamics, torque limits, unilaterality)
    has no solution and is relaxed by its least violation."""
    contacts = [sc.SurfaceContact(f, min_force=1e4) for f in robot.soles]
    return sc.Stack(robot, [*sc.balance_tasks(), sc.PostureTask("posture", priority=2)], contacts)


def _blocked(robot) -> sc.Stack:
    """The COG asked 30 cm forward at once: the soles' CoP rows block the balance level, which
    the robust hierarchy relaxes."""
    tasks = [
        *sc.balance_tasks(target=sc.Target(relative=(0.3, 0.0, 0.0))),
        sc.PostureTask("posture", priority=2),
    ]
    return sc.Stack(robot, tasks, [sc.SurfaceContact(f) for f in robot.soles])


def _standing(robot) -> sc.Stack:
    tasks = [*sc.balance_tasks(), sc.PostureTask("posture", priority=2)]
    return sc.Stack(robot, tasks, [sc.SurfaceContact(f) for f in robot.soles])


def _messages(caplog, level: int = logging.DEBUG) -> list[str]:
    return [
        r.getMessage()
        for r in caplog.records
        if r.name.startswith("crosswbc") and r.levelno >= level
    ]


def test_importing_the_library_configures_no_logging_and_prints_nothing():
    """No handler or level on the root logger, only a NullHandler on ``crosswbc``; an
    infeasible level 0 (a WARNING) prints nothing unless the application asks."""
    code = """
import logging, sys
import numpy as np
import scenarios as sc, analytic, hqp, compare.cli
from hqp import HQPController
root, lib = logging.getLogger(), logging.getLogger("crosswbc")
assert root.handlers == [] and root.level == logging.WARNING, (root.handlers, root.level)
assert [type(h) for h in lib.handlers] == [logging.NullHandler] and lib.level == 0, lib.handlers
g1 = sc.load_robot("g1")
contacts = [sc.SurfaceContact(f, min_force=1e4) for f in g1.soles]
stack = sc.Stack(g1, [*sc.balance_tasks(), sc.PostureTask("p", priority=2)], contacts)
state = sc.State(g1.standing_configuration("stand"), np.zeros(g1.nv), 0.0)
assert HQPController(g1).compute(state, stack).failure.startswith("level 0 infeasible")
print("ok")
"""
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=600, check=False
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "ok"
    assert "crosswbc" not in run.stderr and "level 0" not in run.stderr, run.stderr


def test_hqp_logs_each_event_when_it_begins_and_ends(g1, caplog):
    controller = HQPController(g1)
    with caplog.at_level(logging.INFO, logger="crosswbc"):
        for k in range(3):
            cmd = controller.compute(_state(g1, 0.002 * k), _infeasible(g1))
            assert cmd.failure is not None
        warnings = _messages(caplog, logging.WARNING)
        assert len(warnings) == 1, warnings  # three infeasible steps, one line
        assert warnings[0].startswith("t=0.0000 s: level 0 infeasible") and "relaxed" in warnings[0]
        caplog.clear()
        for k in range(3, 6):
            assert controller.compute(_state(g1, 0.002 * k), _blocked(g1)).failure is None
        lines = _messages(caplog)
    assert "t=0.0060 s: level 0 infeasible: over, after 3 steps from t=0.0000 s" in lines
    relaxed = [m for m in lines if "blocked by" in m and "flagged" not in m]
    assert len(relaxed) == 1 and relaxed[0].startswith("t=0.0060 s: level 1 (balance, momentum)")
    assert "cop_x_min" in relaxed[0]  # the rows that block it
    assert controller.last.blocked.relaxed  # what the log says is what the step did


def test_every_step_of_an_event_goes_to_debug(g1, caplog):
    controller = HQPController(g1)
    with caplog.at_level(logging.DEBUG, logger="crosswbc.hqp"):
        for k in range(4):
            controller.compute(_state(g1, 0.002 * k), _blocked(g1))
    steps = [m for m in _messages(caplog) if "blocked by" in m and "flagged" not in m]
    assert len(steps) == 4 and steps[-1].endswith("(step 4)")


def test_analytic_logs_a_rank_deficient_level_once(g1, caplog):
    controller = NullSpaceController(g1)
    with caplog.at_level(logging.INFO, logger="crosswbc.analytic"):
        for k in range(5):
            controller.compute(_state(g1, 0.002 * k), _standing(g1))
    posture = [m for m in _messages(caplog) if "level 2 (posture)" in m]
    rank = controller.last_solution.levels[1].rank
    assert len(posture) == 1 and f"rank {rank} of {g1.n}" in posture[0], posture
    controller.reset()  # a new run: the condition is logged again
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="crosswbc.analytic"):
        controller.compute(_state(g1, 0.0), _standing(g1))
    assert any("level 2 (posture)" in m for m in _messages(caplog))


@pytest.mark.parametrize("level", [None, logging.ERROR])
def test_nothing_is_gathered_while_nobody_listens(g1, monkeypatch, level):
    """Logging at its default (WARNING, only the NullHandler) on steps without a failure, or
    the crosswbc logger above WARNING on any step: the events are not even gathered."""
    calls = []
    monkeypatch.setattr(Episodes, "update", lambda self, t, now: calls.append(now))
    logger = logging.getLogger("crosswbc")
    old = logger.level
    logger.setLevel(logging.NOTSET if level is None else level)
    try:
        hqp, analytic = HQPController(g1), NullSpaceController(g1)
        for k in range(3):
            hqp.compute(_state(g1, 0.002 * k), _standing(g1))
            hqp.compute(_state(g1, 0.002 * k), _blocked(g1))
            analytic.compute(_state(g1, 0.002 * k), _standing(g1))
            if level is not None:
                hqp.compute(_state(g1, 0.002 * k), _infeasible(g1))
    finally:
        logger.setLevel(old)
    assert calls == []


def test_the_cli_shows_the_events_with_verbose(capsys):
    code = main(["run", "cop_limited_cog", "--controller", "hqp", "--duration", "0.3", "-v"])
    assert code == 0
    err = capsys.readouterr().err
    assert "crosswbc.hqp: INFO: t=0.2400 s: level 1 (balance, momentum) blocked by" in err, err
    lib = logging.getLogger("crosswbc")
    assert [type(h) for h in lib.handlers] == [logging.NullHandler] and lib.level == 0
