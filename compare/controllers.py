"""The controllers the harness can run, by name, built for one robot and scenario."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from scenarios.command import Command
from scenarios.errors import UnknownNameError
from scenarios.robot import Robot
from scenarios.scenario import Scenario
from scenarios.stack import Stack, State


class Controller(Protocol):
    def compute(self, state: State, stack: Stack) -> Command: ...


def _analytic(robot: Robot, scenario: Scenario, solver: str | None) -> Controller:
    from analytic import NullSpaceController

    return NullSpaceController(robot, cond_cutoff=scenario.cond_cutoff)


def _hqp(robot: Robot, scenario: Scenario, solver: str | None) -> Controller:
    from hqp import HQPController, HQPOptions

    return HQPController(
        robot,
        solver=solver or "proxqp",
        options=HQPOptions(dt=scenario.dt * scenario.decimation, cond_cutoff=scenario.cond_cutoff),
    )


def _placo(robot: Robot, scenario: Scenario, solver: str | None) -> Controller:
    from .peers.placo_adapter import PlacoController

    return PlacoController(robot, dt=scenario.dt * scenario.decimation)


FACTORIES: dict[str, Callable[[Robot, Scenario, str | None], Controller]] = {
    "analytic": _analytic,
    "hqp": _hqp,
    "placo": _placo,
}


def controller_factory(name: str) -> Callable[[Robot, Scenario, str | None], Controller]:
    """The factory of controller ``name``; raises UnknownNameError listing the valid names."""
    try:
        return FACTORIES[name]
    except KeyError:
        raise UnknownNameError("controller", name, FACTORIES) from None


def make_controller(
    name: str, robot: Robot, scenario: Scenario, *, solver: str | None = None
) -> Controller:
    """A fresh controller instance (controllers keep state: warm starts, joint locks)."""
    return controller_factory(name)(robot, scenario, solver)
