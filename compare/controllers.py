"""The controllers the harness can run, by name, built for one robot and scenario.

A controller spec is ``BASE[:HIERARCHY][:SOLVER]``: a controller of :data:`REGISTRY`, then,
for the controllers that take them, a hierarchy (``hqp:strict``) and a QP backend
(``hqp:quadprog``, ``hqp:strict:quadprog``), in that order. The hierarchies and the solver
names are disjoint, so a single suffix is read as whichever it names, and a solver name may
itself hold a colon (``hqp:qpsolvers:proxqp``). The spec, written in that canonical order, is
what runs, tracks and reports are keyed by: ``--controllers hqp:quadprog,hqp`` runs two hqp
controllers side by side, each with its own backend.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

from scenarios.command import HIERARCHIES, Command
from scenarios.enforcement import Enforcement
from scenarios.errors import (
    CrossWBCError,
    InvalidInput,
    ScenarioError,
    UnknownNameError,
    closest_names,
)
from scenarios.robot import Robot
from scenarios.scenario import Scenario
from scenarios.stack import Stack, State

DEFAULT_SOLVER = "hidaqp"  # hqp's backend when neither the spec nor --solver names one


class Controller(Protocol):
    """What the harness drives: anything with ``compute(state, stack) -> Command`` that says
    which of a stack's constraint items it enforces (:class:`analytic.NullSpaceController`,
    :class:`hqp.HQPController`, the PlaCo peer)."""

    def compute(self, state: State, stack: Stack) -> Command:
        """The command (τ in N·m, q̈, contact wrenches, level reports) at ``state``."""
        ...

    def enforcement(self, stack: Stack) -> Enforcement:
        """The stack's constraint items it enforces, and why not the others."""
        ...


@dataclass(frozen=True)
class ControllerSpec:
    """A parsed controller spec: ``base`` (a key of :data:`REGISTRY`), the ``hierarchy`` it
    names (None: the scenario's ``[hqp] hierarchy``) and the QP ``solver`` it names (None:
    ``--solver``, else :data:`DEFAULT_SOLVER`)."""

    base: str
    hierarchy: str | None = None
    solver: str | None = None

    def __str__(self) -> str:
        return ":".join(p for p in (self.base, self.hierarchy, self.solver) if p is not None)


@dataclass(frozen=True)
class ControllerSetup:
    """What a controller ran with, for the reports (``summary.json``'s ``solver``,
    ``method``, ``solver_settings`` and ``settings``; docs/outputs.md).

    Attributes:
        solver: The QP backend that solved the steps, or None for a law in closed form.
        method: How the hierarchy is solved, in words.
        solver_settings: The backend's settings as it ran (its defaults with any overrides).
        settings: The controller's own options.
        defaults: The controller's default options (the report shows what differs).
        enforcement: Which of the stack's constraint items it enforces, and why not the
            others (``enforced``, ``unenforced`` in ``summary.json``).
    """

    solver: str | None
    method: str
    solver_settings: Mapping[str, Any] = field(default_factory=dict)
    settings: Mapping[str, Any] = field(default_factory=dict)
    defaults: Mapping[str, Any] = field(default_factory=dict)
    enforcement: Enforcement | None = None

    def changed(self) -> dict[str, Any]:
        """The settings that differ from the controller's defaults."""
        return {k: v for k, v in self.settings.items() if self.defaults.get(k, v) != v}

    def as_dict(self) -> dict[str, Any]:
        """The four keys ``summary.json`` records, with only JSON's types (``defaults`` is
        left out: the report compares ``settings`` against it), and ``enforced`` and
        ``unenforced`` when the stack is known."""
        out = {
            "solver": self.solver,
            "method": self.method,
            "solver_settings": _plain(self.solver_settings),
            "settings": _plain(self.settings),
        }
        if self.enforcement is not None:
            out |= self.enforcement.to_dict()
        return out


def _plain(value: Any) -> Any:
    """``value`` with only JSON's types (mappings, lists, str, numbers, bool, None)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if hasattr(value, "item"):  # a numpy scalar
        return value.item()
    return str(value)


def _signature_defaults(cls: type, names: Iterable[str]) -> dict[str, Any]:
    params = inspect.signature(cls).parameters
    return {n: params[n].default for n in names if n in params}


# -- the controllers ---------------------------------------------------------------------------
ANALYTIC_SETTINGS = ("cond_cutoff", "rank_tol", "feasibility", "release_locks", "hierarchy")
PLACO_SETTINGS = ("dt", "reference", "weight_base", "max_weight_ratio", "torque_cost", "qdd_safe")


def _analytic(robot: Robot, scenario: Scenario, spec: ControllerSpec, solver: str | None):
    from analytic import NullSpaceController

    return NullSpaceController(robot, cond_cutoff=scenario.cond_cutoff)


def _describe_analytic(controller) -> ControllerSetup:
    from analytic import NullSpaceController

    return ControllerSetup(
        solver=None,
        method="closed form: prioritized projections (dissertation eq. 3.30), no QP",
        settings={k: getattr(controller, k) for k in ANALYTIC_SETTINGS},
        defaults=_signature_defaults(NullSpaceController, ANALYTIC_SETTINGS),
    )


def _hqp(robot: Robot, scenario: Scenario, spec: ControllerSpec, solver: str | None):
    """hqp in the scenario's hierarchy (``[hqp] hierarchy``, robust by default) or the one
    the spec names, with the spec's backend, else ``solver``, else :data:`DEFAULT_SOLVER`."""
    from hqp import HQPController, HQPOptions

    options = HQPOptions(
        hierarchy=spec.hierarchy or scenario.hierarchy,
        dt=scenario.dt * scenario.decimation,
        cond_cutoff=scenario.cond_cutoff,
    )
    return HQPController(robot, solver=spec.solver or solver or DEFAULT_SOLVER, options=options)


def _describe_hqp(controller) -> ControllerSetup:
    from hqp import HQPOptions

    if controller.hierarchical is not None:
        backend = controller.hierarchical
        method = (
            f"the whole hierarchy in one {backend.name} call; the cascade with "
            f"{controller.backend.name} where that call fails"
        )
    else:
        backend = controller.backend
        method = f"a cascade of one {backend.name} QP per level"
    settings = {**dataclasses.asdict(controller.options), "on_failure": controller.on_failure}
    defaults = {**dataclasses.asdict(HQPOptions()), "on_failure": "keep_higher"}
    return ControllerSetup(
        solver=controller.solver,
        method=method,
        # Every backend of hqp.solvers keeps the settings it runs with (defaults merged).
        solver_settings=dict(getattr(backend, "settings", {})),
        settings=settings,
        defaults=defaults,
    )


def _placo(robot: Robot, scenario: Scenario, spec: ControllerSpec, solver: str | None):
    from .peers.placo_adapter import PlacoController

    return PlacoController(robot, dt=scenario.dt * scenario.decimation)


def _describe_placo(controller) -> ControllerSetup:
    from .peers.placo_adapter import PlacoController

    return ControllerSetup(
        solver="eiquadprog",
        method="one weighted QP (PlaCo's DynamicsSolver, soft priorities)",
        settings={k: getattr(controller, k) for k in PLACO_SETTINGS},
        defaults=_signature_defaults(PlacoController, PLACO_SETTINGS),
    )


Factory = Callable[[Robot, Scenario, ControllerSpec, str | None], Controller]


@dataclass(frozen=True)
class ControllerKind:
    """A controller of the registry: its factory ``(robot, scenario, spec, solver)``
    (``solver``: ``--solver``, for specs that name none), what it ran with (``describe``),
    the hierarchies it accepts after a colon, and whether it takes a QP backend."""

    factory: Factory
    describe: Callable[[Any], ControllerSetup]
    hierarchies: tuple[str, ...] = ()
    takes_solver: bool = False

    @property
    def takes_suffix(self) -> bool:
        """Whether a spec may name anything after the controller (``hqp:strict:daqp``)."""
        return bool(self.hierarchies) or self.takes_solver


REGISTRY: dict[str, ControllerKind] = {
    "analytic": ControllerKind(_analytic, _describe_analytic),
    "hqp": ControllerKind(_hqp, _describe_hqp, HIERARCHIES, takes_solver=True),
    "placo": ControllerKind(_placo, _describe_placo),
}


# -- specs -------------------------------------------------------------------------------------
def solver_names() -> tuple[str, ...]:
    """The QP backends a spec or ``--solver`` may name (:func:`hqp.available_solvers`)."""
    from hqp import available_solvers

    return available_solvers()


def check_solver_name(solver: str, *, hint: str = "") -> str:
    """``solver`` when it is an installed QP backend; else :class:`UnknownNameError` with
    the closest names ("did you mean ...?") and ``hint``."""
    valid = solver_names()
    if solver in valid:
        return solver
    raise UnknownNameError(
        "QP solver", solver, valid, hint=(_did_you_mean(solver, valid) + hint).strip()
    )


def _did_you_mean(name: str, valid: Iterable[str]) -> str:
    close = closest_names(name, valid, n=3)
    return f"Did you mean {' or '.join(repr(c) for c in close)}? " if close else ""


def spec_grammar(base: str) -> str:
    """How a spec of ``base`` is written (``hqp[:HIERARCHY][:SOLVER]``)."""
    kind = REGISTRY[base]
    return (
        base
        + ("[:HIERARCHY]" if kind.hierarchies else "")
        + ("[:SOLVER]" if kind.takes_solver else "")
    )


def parse_controller(name: str) -> ControllerSpec:
    """``BASE[:HIERARCHY][:SOLVER]`` (module docstring); raises :class:`UnknownNameError`
    naming the valid controllers, hierarchies or solvers (the closest first), or
    :class:`InvalidInput` for a suffix the controller does not take."""
    if not isinstance(name, str):
        raise InvalidInput(f"a controller spec is a string, got {type(name).__name__}: {name!r}")
    text = name.strip()
    base, sep, rest = text.partition(":")
    kind = REGISTRY.get(base)
    if kind is None:
        raise UnknownNameError("controller", base, REGISTRY)
    if not sep:
        return ControllerSpec(base)
    if not kind.takes_suffix:
        raise InvalidInput(f"controller {base!r} takes no variant (got {text!r})")
    head, sep, tail = rest.partition(":")
    if head in kind.hierarchies:
        if not sep:
            return ControllerSpec(base, head)
        return ControllerSpec(base, head, _spec_solver(base, kind, tail, text))
    if kind.takes_solver and rest in solver_names():
        return ControllerSpec(base, None, rest)
    valid = (*kind.hierarchies, *(solver_names() if kind.takes_solver else ()))
    if tail in kind.hierarchies and head in valid:
        guess = f"The hierarchy comes first: {base}:{tail}:{head}. "
    else:
        guess = _did_you_mean(rest, valid)
    raise UnknownNameError(
        f"variant of {base}", rest, valid, hint=guess + f"A spec is {spec_grammar(base)}"
    )


def _spec_solver(base: str, kind: ControllerKind, solver: str, text: str) -> str:
    if not kind.takes_solver:
        raise InvalidInput(f"controller {base!r} takes no QP solver (got {text!r})")
    return check_solver_name(solver, hint=f"A spec is {spec_grammar(base)} (got {text!r})")


def parse_controllers(names: str | Iterable[str]) -> list[str]:
    """A list of canonical controller specs (a comma-separated string or specs), each
    checked by :func:`parse_controller`; raises :class:`InvalidInput` when empty or when a
    spec repeats."""
    items = names.split(",") if isinstance(names, str) else list(names)
    parsed = [str(parse_controller(n)) for n in items if not isinstance(n, str) or n.strip()]
    if not parsed:
        raise InvalidInput("no controller named; valid controllers: " + ", ".join(REGISTRY))
    repeated = sorted({n for n in parsed if parsed.count(n) > 1})
    if repeated:
        raise InvalidInput(f"controller {repeated[0]!r} is listed twice; name each one once")
    return parsed


def check_solver(solver: str | None, controllers: Iterable[str]) -> None:
    """A ``--solver`` must be an installed backend (with "did you mean") that some
    controller uses, one that takes a QP backend and names none of its own: raises
    :class:`UnknownNameError` or :class:`InvalidInput` otherwise (it would be ignored)."""
    if solver is None:
        return
    specs = [parse_controller(c) for c in controllers]
    if any(REGISTRY[s.base].takes_solver and s.solver is None for s in specs):
        check_solver_name(solver)
        return
    users = [n for n, kind in REGISTRY.items() if kind.takes_solver]
    if any(s.base in users for s in specs):
        raise InvalidInput(
            f"--solver {solver}: every {'/'.join(users)} controller names its own solver "
            f"({', '.join(str(s) for s in specs if s.base in users)}); drop --solver"
        )
    raise InvalidInput(
        f"--solver {solver}: only {', '.join(users)} takes a QP backend, and none of the "
        "controllers is one"
    )


def controller_names() -> tuple[str, ...]:
    """Every controller spec without a solver: each controller and its hierarchies (any
    spec of a controller that takes a QP backend may add ``:SOLVER``)."""
    return tuple(
        full
        for base, kind in REGISTRY.items()
        for full in (base, *(f"{base}:{h}" for h in kind.hierarchies))
    )


def check_expect_names(scenario: Scenario) -> None:
    """The controllers a scenario's ``[expect]`` names (``fall`` and each claim's
    ``controllers``) must be valid specs: a misspelt one is never run, so its declared fall
    would become an undeclared one and its claim would go unchecked. Raises
    :class:`ScenarioError` at the key, with the closest valid names."""
    fall = scenario.expect.fall
    named = [("expect.fall", fall if isinstance(fall, tuple) else ())]
    named += [
        (f"expect.claims[{i}].controllers", claim.controllers)
        for i, claim in enumerate(scenario.expect.claims)
    ]
    valid = controller_names()
    for key, names in named:
        for name in names:
            try:
                parse_controller(name)
            except CrossWBCError as why:
                err = UnknownNameError("controller", name, valid)
                close = f"closest: {', '.join(err.closest)}; " if err.closest else ""
                raise ScenarioError(
                    scenario.file,
                    key,
                    "a controller name",
                    name,
                    hint=f"{close}{err.suggestion} ({why})",
                ) from None


def base_name(name: str) -> str:
    """The registry controller of a spec (``hqp:strict:quadprog`` → ``hqp``)."""
    return name.partition(":")[0]


def make_controller(
    name: str, robot: Robot, scenario: Scenario, *, solver: str | None = None
) -> Controller:
    """A fresh controller instance (controllers keep state: warm starts, joint locks).
    ``solver``: the QP backend of a spec that names none (``--solver``)."""
    spec = parse_controller(name)
    return REGISTRY[spec.base].factory(robot, scenario, spec, solver)


def describe_controller(
    name: str, controller: Controller, stack: Stack | None = None
) -> ControllerSetup:
    """What ``controller``, made by :func:`make_controller` for spec ``name``, runs with
    (and, given the ``stack``, which of its constraint items it enforces)."""
    setup = REGISTRY[parse_controller(name).base].describe(controller)
    if stack is None:
        return setup
    return replace(setup, enforcement=controller.enforcement(stack))
