"""The controllers the harness can run, by name, built for one robot and scenario.

A name is a controller of :data:`REGISTRY`, optionally with one of its variants after a
colon (``hqp:strict``): the full name is what runs, tracks and reports are keyed by.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Protocol

from scenarios.command import Command
from scenarios.errors import InvalidInput, ScenarioError, UnknownNameError
from scenarios.robot import Robot
from scenarios.scenario import Scenario
from scenarios.stack import Stack, State


class Controller(Protocol):
    """What the harness drives: anything with ``compute(state, stack) -> Command``
    (:class:`analytic.NullSpaceController`, :class:`hqp.HQPController`, the PlaCo peer)."""

    def compute(self, state: State, stack: Stack) -> Command:
        """The command (τ in N·m, q̈, contact wrenches, level reports) at ``state``."""
        ...


Factory = Callable[[Robot, Scenario, str | None, str | None], Controller]


def _analytic(robot: Robot, scenario: Scenario, solver: str | None, variant: str | None):
    from analytic import NullSpaceController

    return NullSpaceController(robot, cond_cutoff=scenario.cond_cutoff)


def _hqp(robot: Robot, scenario: Scenario, solver: str | None, variant: str | None):
    """hqp in the scenario's hierarchy (``[hqp] hierarchy``, robust by default), or the one
    its variant names (``hqp:strict``, ``hqp:robust``)."""
    from hqp import HQPController, HQPOptions

    options = HQPOptions(
        hierarchy=variant or scenario.hierarchy,
        dt=scenario.dt * scenario.decimation,
        cond_cutoff=scenario.cond_cutoff,
    )
    return HQPController(robot, solver="hidaqp" if solver is None else solver, options=options)


def _placo(robot: Robot, scenario: Scenario, solver: str | None, variant: str | None):
    from .peers.placo_adapter import PlacoController

    return PlacoController(robot, dt=scenario.dt * scenario.decimation)


@dataclass(frozen=True)
class ControllerKind:
    """A controller of the registry: its factory ``(robot, scenario, solver, variant)``, the
    variants it accepts after a colon, and whether it takes a QP backend (``--solver``)."""

    factory: Factory
    variants: tuple[str, ...] = ()
    takes_solver: bool = False


REGISTRY: dict[str, ControllerKind] = {
    "analytic": ControllerKind(_analytic),
    "hqp": ControllerKind(_hqp, ("strict", "robust"), takes_solver=True),
    "placo": ControllerKind(_placo),
}


@dataclass(frozen=True)
class ControllerName:
    """A parsed controller name: ``base`` (a key of :data:`REGISTRY`) and ``variant``."""

    base: str
    variant: str | None = None

    def __str__(self) -> str:
        return self.base if self.variant is None else f"{self.base}:{self.variant}"


def parse_controller(name: str) -> ControllerName:
    """``"hqp"`` or ``"hqp:VARIANT"``; raises :class:`UnknownNameError` naming the valid
    controllers or the controller's variants."""
    base, sep, variant = name.strip().partition(":")
    kind = REGISTRY.get(base)
    if kind is None:
        raise UnknownNameError("controller", base, REGISTRY)
    if not sep:
        return ControllerName(base)
    if not kind.variants:
        raise InvalidInput(f"controller {base!r} takes no variant (got {name.strip()!r})")
    if variant not in kind.variants:
        raise UnknownNameError(f"variant of {base}", variant, kind.variants)
    return ControllerName(base, variant)


def parse_controllers(names: str | Iterable[str]) -> list[str]:
    """A list of controller names (a comma-separated string or names), each checked by
    :func:`parse_controller`; raises :class:`InvalidInput` when empty or when a name repeats."""
    items = names.split(",") if isinstance(names, str) else list(names)
    parsed = [str(parse_controller(n)) for n in items if n.strip()]
    if not parsed:
        raise InvalidInput("no controller named; valid controllers: " + ", ".join(REGISTRY))
    repeated = sorted({n for n in parsed if parsed.count(n) > 1})
    if repeated:
        raise InvalidInput(f"controller {repeated[0]!r} is listed twice; name each one once")
    return parsed


def check_solver(solver: str | None, controllers: Iterable[str]) -> None:
    """A ``--solver`` must have a controller that uses it: raises :class:`InvalidInput`
    otherwise (it would be ignored)."""
    users = [n for n, kind in REGISTRY.items() if kind.takes_solver]
    if solver is not None and not any(base_name(c) in users for c in controllers):
        raise InvalidInput(
            f"--solver {solver}: only {', '.join(users)} takes a QP backend, and none of the "
            "controllers is one"
        )


def controller_names() -> tuple[str, ...]:
    """Every full name :func:`parse_controller` accepts: each controller and its variants."""
    return tuple(
        full
        for base, kind in REGISTRY.items()
        for full in (base, *(f"{base}:{variant}" for variant in kind.variants))
    )


def check_expect_names(scenario: Scenario) -> None:
    """The controllers a scenario's ``[expect]`` names (``fall`` and each claim's
    ``controllers``) must exist: a misspelt one is never run, so its declared fall would
    become an undeclared one and its claim would go unchecked. Raises :class:`ScenarioError`
    at the key, with the closest valid names (:class:`UnknownNameError`)."""
    fall = scenario.expect.fall
    named = [("expect.fall", fall if isinstance(fall, tuple) else ())]
    named += [
        (f"expect.claims[{i}].controllers", claim.controllers)
        for i, claim in enumerate(scenario.expect.claims)
    ]
    valid = controller_names()
    for key, names in named:
        for name in names:
            if name not in valid:
                err = UnknownNameError("controller", name, valid)
                close = f"closest: {', '.join(err.closest)}; " if err.closest else ""
                raise ScenarioError(
                    scenario.file, key, "a controller name", name, hint=close + err.suggestion
                )


def base_name(name: str) -> str:
    """The registry controller of a full name (``hqp:strict`` → ``hqp``)."""
    return name.partition(":")[0]


def make_controller(
    name: str, robot: Robot, scenario: Scenario, *, solver: str | None = None
) -> Controller:
    """A fresh controller instance (controllers keep state: warm starts, joint locks)."""
    parsed = parse_controller(name)
    return REGISTRY[parsed.base].factory(robot, scenario, solver, parsed.variant)
