"""Sweep files (TOML): a base scenario and the axes to vary, expanded into runs.

A sweep file names a base scenario (a library name or a path, relative to the sweep file)
and what to vary (``docs/sweeps.md`` lists every key)::

    base = "push"
    controllers = ["analytic", "hqp"]   # the controller driving each run
    seeds = 4                           # seeds 0-3 (or a list of integers)

    [axes]                              # a list is an axis; the grid is their product
    "push.magnitude" = [20.0, 40.0]     # N
    "world.friction" = [0.5, 1.0]       # any scenario key by dotted path
    "tasks.balance.kp" = [100.0, 400.0] # tasks by name, contacts by frame, others by index

    [random]                            # drawn per run from the run's seed
    "push.direction" = { uniform = [0.0, 360.0] }
    "noise.joints" = 0.01               # rad: Gaussian noise on the initial joints

Each run is a scenario table of its own, written out as TOML (:func:`scenarios.toml_writer.dumps`): the base
file with the run's values set, randomness already drawn. A run is therefore a pure function
of that text (its ``scenario_toml``, hashed in ``scenario_sha256``) and its controller,
solver and mode. Randomness comes from one generator per run seed and key
(:func:`draw_generator`): two runs with the same seed see the same random values, whatever
the other axes (common random numbers: a controller axis compares on the same draws).

Every generated scenario is validated (parsed by :func:`scenarios.toml_reader.parse_scenario`
and checked against its robot) before anything runs: a bad value fails with the same
one-line :class:`scenarios.errors.ScenarioError` as a scenario file, the file naming the
sweep file and the run.
"""

from __future__ import annotations

import hashlib
import importlib.resources
import itertools
import json
import math
import tomllib
import zlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from scenarios import toml_writer
from scenarios.claims import check_claim_names
from scenarios.errors import (
    CrossWBCError,
    InvalidParameter,
    ScenarioError,
    UnknownNameError,
    closest_names,
    is_number,
)
from scenarios.scenario import Scenario
from scenarios.toml_reader import load_scenario, parse_scenario

from ..controllers import REGISTRY, base_name, check_expect_names, parse_controller

MODES = ("closed", "lockstep")
DISTRIBUTIONS = ("uniform", "normal", "choice")
PUSH_KEYS = {
    "magnitude": "a force in N (>= 0)",
    "direction": "an angle in degrees about the vertical, 0 along +x (world)",
    "start": "a time in seconds >= 0",
    "duration": "a duration in seconds > 0",
    "body": "a body name",
}
NOISE_KEYS = {"joints": "a standard deviation in rad (>= 0)"}
_TOP = {
    "name": "a name (default: the file's stem)",
    "description": "a string",
    "base": "a library scenario name or a path to a scenario file",
    "duration": 'seconds (> 0) or "short" (the base\'s [expect] short_duration)',
    "controllers": "a list of controller names (crosswbc list)",
    "solvers": 'a list of QP backends of hqp (crosswbc list), or "installed" (every one)',
    "modes": "a list of closed, lockstep",
    "evaluate": "a list of controller names evaluated on each run's states",
    "reference": "the controller driving lockstep runs",
    "seeds": "a number of seeds (0 .. n-1) or a list of integers",
    "samples": "a number of random combinations of the grid (>= 1)",
    "seed": "an integer (the generator of samples)",
    "worst": "how many of the worst runs get their own compare report (>= 0)",
    "render": "true or false (keyframes in the worst runs' reports)",
    "batch": "runs per Parquet file (>= 1)",
    "axes": "a table of dotted scenario keys: a list of values (an axis) or one value",
    "random": "a table of dotted scenario keys: { uniform = [lo, hi] }, { normal = [mean, "
    "sd] }, { choice = [values] } or one value",
}
# Rows of a list of tables are addressed by this key (else by index).
_ROW_KEYS = {"tasks": "name", "contacts": "frame"}


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: everything a worker needs, and nothing it must look up.

    ``controller`` is the run's subject: it drives its own run (``mode = "closed"``), or is
    evaluated on the states of ``driver`` (``"lockstep"``). ``evaluate`` lists every
    controller computing a command at each step (the driver first); agreement counts pair
    ``controller`` with each of the others. ``combo`` holds the run's value on every axis
    (``controller``, ``solver``, ``mode`` and ``seed`` included), ``drawn`` the values drawn
    from its seed."""

    index: int
    run_id: str
    sweep: str
    scenario: str
    controller: str
    solver: str | None
    mode: str
    driver: str
    evaluate: tuple[str, ...]
    seed: int
    combo: Mapping[str, Any]
    drawn: Mapping[str, Any]
    scenario_toml: str
    duration: float | None
    render: bool = False

    @property
    def scenario_sha256(self) -> str:
        """SHA-256 of the run's scenario text (``scenario_toml``), the row's file hash."""
        return hashlib.sha256(self.scenario_toml.encode()).hexdigest()

    def load(self) -> Scenario:
        """The run's scenario (parsed from ``scenario_toml``, its duration applied)."""
        scenario = parse_scenario(tomllib.loads(self.scenario_toml), file=self.label)
        return scenario if self.duration is None else scenario.with_duration(self.duration)

    @property
    def label(self) -> str:
        """``SWEEP#INDEX``: the run's name in messages."""
        return f"{self.sweep}#{self.index}"


@dataclass(frozen=True)
class Sweep:
    """A parsed sweep file (:func:`load_sweep`); :meth:`runs` expands it."""

    name: str
    file: str
    description: str
    base: str
    base_table: Mapping[str, Any]
    controllers: tuple[str, ...]
    solvers: tuple[str | None, ...]
    modes: tuple[str, ...]
    evaluate: tuple[str, ...]
    reference: str
    seeds: tuple[int, ...]
    axes: Mapping[str, tuple[Any, ...]]
    random: Mapping[str, Any]
    samples: int | None
    seed: int
    duration: float | None
    worst: int
    render: bool
    batch: int
    _robot_cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def grid(self) -> list[tuple[str, tuple[Any, ...]]]:
        """Every axis and its values, in the order runs are generated (scenario keys, then
        controller, solver, mode, seed). The solver axis applies to runs with a controller
        that takes a QP backend; the others run once with ``solver = None``."""
        return [
            *self.axes.items(),
            ("controller", self.controllers),
            ("solver", self.solvers),
            ("mode", self.modes),
            ("seed", self.seeds),
        ]

    def combinations(self) -> Iterator[dict[str, Any]]:
        """The combinations run: the full grid, or ``samples`` of them drawn without
        replacement with ``seed`` (in grid order). Runs whose controllers take no QP
        backend keep one solver value (None)."""
        names = [k for k, _ in self.grid]
        seen: set[str] = set()
        for values in self._chosen():
            combo = dict(zip(names, values, strict=True))
            if not self._takes_solver(combo):
                combo["solver"] = None
            key = json.dumps(combo, sort_keys=True)
            if key not in seen:
                seen.add(key)
                yield combo

    def _chosen(self) -> Iterator[tuple[Any, ...]]:
        lists = [values for _, values in self.grid]
        if self.samples is None:
            yield from itertools.product(*lists)
            return
        sizes = [len(v) for v in lists]
        total = math.prod(sizes)
        rng = np.random.default_rng(self.seed)
        for flat in sorted(rng.choice(total, size=self.samples, replace=False).tolist()):
            picked = []
            for values, size in zip(reversed(lists), reversed(sizes), strict=True):
                flat, i = divmod(flat, size)
                picked.append(values[i])
            yield tuple(reversed(picked))

    def _takes_solver(self, combo: Mapping[str, Any]) -> bool:
        return any(REGISTRY[base_name(c)].takes_solver for c in self._evaluated(combo))

    def _evaluated(self, combo: Mapping[str, Any]) -> tuple[str, ...]:
        driver = self.reference if combo["mode"] == "lockstep" else combo["controller"]
        return tuple(dict.fromkeys([driver, combo["controller"], *self.evaluate]))

    def runs(self) -> list[RunSpec]:
        """Every run, each scenario generated and validated: raises
        :class:`ScenarioError` for the first one that is not a valid scenario."""
        out = []
        for index, combo in enumerate(self.combinations()):
            out.append(self._run(index, combo))
        return out

    def _run(self, index: int, combo: dict[str, Any]) -> RunSpec:
        label = f"{self.file}: run {index} (" + _describe(combo) + ")"
        table = json.loads(json.dumps(self.base_table))  # a deep copy
        table["seed"] = int(combo["seed"])
        values = {k: v for k, v in combo.items() if k in self.axes}
        drawn = {
            key: _draw(dist, draw_generator(combo["seed"], key))
            for key, dist in self.random.items()
        }
        settings = {**values, **drawn}
        plain = {k: v for k, v in settings.items() if not k.startswith(("push.", "noise."))}
        for key, value in plain.items():
            _set_path(table, key, value, label)
        scenario = _validated(table, label)
        robot = self._robot(scenario)
        push = {k[5:]: v for k, v in settings.items() if k.startswith("push.")}
        if push:
            table["pushes"] = [_push(push, table.get("pushes", []), label)]
        sigma = settings.get("noise.joints")
        if sigma is not None:
            noisy = _joint_noise(scenario, robot, sigma, draw_generator(combo["seed"], "noise"))
            table["initial_pose"] = {"joints": noisy}
        scenario = _validated(table, label)
        evaluate = self._evaluated(combo)
        for name in evaluate:
            _check_controller(name, label)
        driver = evaluate[0]
        duration = self._duration(scenario, label)
        text = toml_writer.dumps(table)
        ident = json.dumps(
            {"scenario": text, "combo": combo, "evaluate": evaluate, "duration": duration},
            sort_keys=True,
        )
        return RunSpec(
            index=index,
            run_id=hashlib.sha256(ident.encode()).hexdigest()[:16],
            sweep=self.name,
            scenario=scenario.name,
            controller=combo["controller"],
            solver=combo["solver"],
            mode=combo["mode"],
            driver=driver,
            evaluate=evaluate,
            seed=int(combo["seed"]),
            combo=combo,
            drawn=drawn,
            scenario_toml=text,
            duration=duration,
            render=self.render,
        )

    def _robot(self, scenario: Scenario):
        key = json.dumps(scenario.robot_spec, sort_keys=True)
        if key not in self._robot_cache:
            self._robot_cache[key] = scenario.load_robot()
        return self._robot_cache[key]

    def _duration(self, scenario: Scenario, label: str) -> float | None:
        if self.duration is None:
            return None
        try:
            return scenario.with_duration(self.duration).duration
        except InvalidParameter as err:
            raise ScenarioError(label, "duration", err.expected, err.got) from None


def draw_generator(seed: int, key: str) -> np.random.Generator:
    """The generator of one random key of the runs with ``seed``: the same draws for the
    same seed and key, independent of every other key."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, zlib.crc32(key.encode())])


def _describe(combo: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} = {json.dumps(v)}" for k, v in combo.items() if v is not None)


# -- reading the sweep file ---------------------------------------------------------------
def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file: a path, or the name of a library sweep
    (``scenarios/library/sweeps/NAME.toml``). Raises :class:`ScenarioError` (file and
    dotted key) for a bad key; the runs are validated by :meth:`Sweep.runs`."""
    text, file, folder = _read(path)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(file, "<syntax>", "valid TOML", str(err)) from None
    return parse_sweep(raw, file=file, folder=folder)


def library_sweeps() -> tuple[str, ...]:
    """Names of the built-in sweeps."""
    folder = importlib.resources.files("scenarios.library") / "sweeps"
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")))


def _read(path: str | Path) -> tuple[str, str, Path | None]:
    p = Path(path)
    if p.suffix == ".toml" or p.exists():
        if not p.is_file():
            raise ScenarioError(str(p), "<file>", "an existing sweep file (.toml)")
        try:
            return p.read_bytes().decode("utf-8-sig"), str(p), p.resolve().parent
        except (OSError, UnicodeDecodeError) as err:
            raise ScenarioError(str(p), "<file>", "a readable UTF-8 file", str(err)) from None
    name = str(path)
    if name not in library_sweeps():
        raise UnknownNameError("sweep", name, library_sweeps(), "Or pass a sweep file (.toml).")
    res = importlib.resources.files("scenarios.library") / "sweeps" / f"{name}.toml"
    return res.read_text(), f"scenarios/library/sweeps/{name}.toml", None


def parse_sweep(raw: Mapping[str, Any], *, file: str, folder: Path | None = None) -> Sweep:
    """Validate a sweep table (as read from TOML); ``folder`` resolves a relative ``base``
    path (None: library scenarios only)."""
    if not isinstance(raw, Mapping):
        raise ScenarioError(file, "<root>", "a table", raw)
    unknown = sorted(set(raw) - set(_TOP))
    if unknown:
        close = closest_names(unknown[0], _TOP, n=3)
        raise ScenarioError(
            file,
            unknown[0],
            "one of the keys " + ", ".join(sorted(_TOP)),
            unknown[0],
            hint=f"did you mean {' or '.join(repr(c) for c in close)}?" if close else "",
        )
    get = _Getter(file, raw)
    base_name_or_path = get("base", str)
    base, base_table = _base(file, base_name_or_path, folder)
    name = get("name", str, Path(file).stem)
    controllers = tuple(get.names("controllers", ["analytic", "hqp"]))
    for c in controllers:
        _check_controller(c, file, key="controllers")
    evaluate = tuple(get.names("evaluate", list(controllers), empty=True))
    for c in evaluate:
        _check_controller(c, file, key="evaluate")
    reference = get("reference", str, controllers[0])
    _check_controller(reference, file, key="reference")
    solvers = _solvers(
        file, "installed" if raw.get("solvers") == "installed" else get.names("solvers", None)
    )
    takes = [c for c in (*controllers, *evaluate) if REGISTRY[base_name(c)].takes_solver]
    if solvers != (None,) and not takes:
        raise ScenarioError(file, "solvers", "controllers that take a QP backend (hqp)", None)
    modes = tuple(get.names("modes", ["closed"]))
    for mode in modes:
        if mode not in MODES:
            raise ScenarioError(file, "modes", "a list of " + ", ".join(MODES), mode)
    seeds = _seeds(file, raw.get("seeds", 1))
    samples = get("samples", int, None)
    if samples is not None and samples < 1:
        raise ScenarioError(file, "samples", _TOP["samples"], samples)
    duration = raw.get("duration")
    if duration == "short":
        duration = _short_duration(file, base_table)
    elif duration is not None and (not is_number(duration) or not 0 < duration < math.inf):
        raise ScenarioError(file, "duration", _TOP["duration"], duration)
    axes = {k: _axis(file, k, v) for k, v in _flatten(get("axes", dict, {})).items()}
    random = {k: _distribution(file, k, v) for k, v in _flatten_random(get("random", dict, {}))}
    both = sorted(set(axes) & set(random))
    if both:
        raise ScenarioError(file, f"random.{both[0]}", "a key not also in [axes]", both[0])
    for key in [*axes, *random]:
        _check_virtual(file, key)
    sweep = Sweep(
        name=name,
        file=file,
        description=get("description", str, ""),
        base=base,
        base_table=base_table,
        controllers=controllers,
        solvers=solvers,
        modes=modes,
        evaluate=evaluate,
        reference=reference,
        seeds=seeds,
        axes=axes,
        random=random,
        samples=samples,
        seed=get("seed", int, 0),
        duration=None if duration is None else float(duration),
        worst=get.count("worst", 10, minimum=0),
        render=get("render", bool, True),
        batch=get.count("batch", 8, minimum=1),
    )
    size = math.prod(len(v) for _, v in sweep.grid)
    if samples is not None and samples > size:
        raise ScenarioError(file, "samples", f"at most the grid's {size} combinations", samples)
    return sweep


class _Getter:
    """Typed access to the sweep table's top-level keys, errors naming file and key."""

    def __init__(self, file: str, raw: Mapping[str, Any]) -> None:
        self.file, self.raw = file, raw

    def __call__(self, key: str, kind: type, default: Any = ...) -> Any:
        if key not in self.raw:
            if default is ...:
                raise ScenarioError(self.file, key, _TOP[key] + " (required)")
            return default
        value = self.raw[key]
        if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
            raise ScenarioError(self.file, key, _TOP[key], value)
        return value

    def names(self, key: str, default: Any, *, empty: bool = False) -> list | None:
        value = self(key, list, default)
        if value is None:
            return None
        if not all(isinstance(v, str) for v in value) or (not value and not empty):
            raise ScenarioError(self.file, key, "a non-empty " + _TOP[key], value)
        if len(set(value)) != len(value):
            raise ScenarioError(self.file, key, _TOP[key] + ", each listed once", value)
        return value

    def count(self, key: str, default: int, *, minimum: int) -> int:
        value = self(key, int, default)
        if value < minimum:
            raise ScenarioError(self.file, key, _TOP[key], value)
        return value


def _base(file: str, name: str, folder: Path | None) -> tuple[str, dict[str, Any]]:
    """The base scenario's path or name and its table (checked: it is a valid scenario),
    a robot URDF path made absolute (the generated files live elsewhere)."""
    candidate = Path(name)
    if candidate.suffix == ".toml" and not candidate.is_absolute() and folder is not None:
        candidate = folder / candidate
    target = str(candidate) if candidate.suffix == ".toml" else name
    try:
        scenario = load_scenario(target)
    except ScenarioError:
        raise
    except CrossWBCError as err:
        raise ScenarioError(file, "base", _TOP["base"], name, hint=str(err)) from None
    if candidate.suffix == ".toml":
        table = tomllib.loads(candidate.read_bytes().decode("utf-8-sig"))
    else:
        res = importlib.resources.files("scenarios.library") / f"{name}.toml"
        table = tomllib.loads(res.read_text())
    if isinstance(scenario.robot_spec, Mapping):
        table["robot"] = dict(scenario.robot_spec)  # urdf resolved to an absolute path
    return target, table


def _short_duration(file: str, table: Mapping[str, Any]) -> float:
    short = table.get("expect", {}).get("short_duration")
    if short is None:
        raise ScenarioError(
            file, "duration", "seconds: the base scenario has no [expect] short_duration", "short"
        )
    return float(short)


def _solvers(file: str, names: Sequence[str] | str | None) -> tuple[str | None, ...]:
    """The solver axis: the names given, every installed one (``"installed"``), or None
    (hqp's default) when the key is left out."""
    if names is None:
        return (None,)
    from hqp import available_solvers

    valid = available_solvers()
    if names == "installed":
        return valid
    for name in names:
        if name not in valid:
            err = UnknownNameError("QP solver", name, valid)
            raise ScenarioError(file, "solvers", "installed QP solvers", name, hint=err.suggestion)
    return tuple(names)


def _seeds(file: str, value: Any) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool) and value >= 1:
        return tuple(range(value))
    if (
        isinstance(value, list)
        and value
        and all(isinstance(s, int) and not isinstance(s, bool) for s in value)
        and len(set(value)) == len(value)
    ):
        return tuple(value)
    raise ScenarioError(file, "seeds", _TOP["seeds"] + " (each once)", value)


def _check_controller(name: str, file: str, *, key: str = "controllers") -> None:
    try:
        parse_controller(name)
    except UnknownNameError as err:
        raise ScenarioError(file, key, "controller names", name, hint=err.suggestion) from None
    except CrossWBCError as err:
        raise ScenarioError(file, key, "controller names", name, hint=str(err)) from None


def _flatten(table: Mapping[str, Any]) -> dict[str, Any]:
    """Nested tables to dotted keys (``world.friction`` written either way)."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, Mapping):
            out.update({f"{key}.{k}": v for k, v in _flatten(value).items()})
        else:
            out[key] = value
    return out


def _flatten_random(table: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping) and not set(value) & set(DISTRIBUTIONS):
            yield from _flatten_random(value, dotted + ".")
        else:
            yield dotted, value


def _axis(file: str, key: str, value: Any) -> tuple[Any, ...]:
    """A list is an axis of values; one value is an axis of one."""
    if isinstance(value, list):
        if not value:
            raise ScenarioError(file, f"axes.{key}", "a non-empty list of values", value)
        return tuple(value)
    return (value,)


def _distribution(file: str, key: str, value: Any) -> Any:
    """``{ uniform = [lo, hi] }`` (numbers or equal-length lists), ``{ normal = [mean, sd] }``,
    ``{ choice = [values] }``, or one value (a constant)."""
    if not isinstance(value, Mapping):
        return {"value": value}
    where = f"random.{key}"
    if len(value) != 1 or next(iter(value)) not in DISTRIBUTIONS:
        raise ScenarioError(file, where, _TOP["random"], value)
    kind, args = next(iter(value.items()))
    if kind == "choice":
        if not isinstance(args, list) or not args:
            raise ScenarioError(file, f"{where}.choice", "a non-empty list of values", args)
        return {kind: args}
    lo_hi = args if isinstance(args, list) and len(args) == 2 else None
    ok = lo_hi is not None and all(_numbers(a) for a in lo_hi)
    if ok and isinstance(lo_hi[0], list) != isinstance(lo_hi[1], list):
        ok = False
    if ok and isinstance(lo_hi[0], list):
        ok = len(lo_hi[0]) == len(lo_hi[1])
    if ok:
        lo, hi = (np.asarray(a, float) for a in lo_hi)
        ok = bool(np.all(lo <= hi)) if kind == "uniform" else bool(np.all(hi >= 0))
    if not ok:
        second = "hi >= lo" if kind == "uniform" else "sd >= 0"
        raise ScenarioError(
            file,
            f"{where}.{kind}",
            f"two finite numbers (or two lists of the same length), {second}",
            args,
        )
    return {kind: args}


def _numbers(x: Any) -> bool:
    values = x if isinstance(x, list) else [x]
    return bool(values) and all(is_number(v) and math.isfinite(v) for v in values)


def _draw(dist: Mapping[str, Any], rng: np.random.Generator) -> Any:
    """One value of a :func:`_distribution` (plain Python: lists of floats for vectors)."""
    kind, args = next(iter(dist.items()))
    if kind == "value":
        return args
    if kind == "choice":
        return args[int(rng.integers(len(args)))]
    a, b = (np.asarray(v, float) for v in args)
    x = np.asarray(rng.uniform(a, b) if kind == "uniform" else rng.normal(a, b))
    return x.tolist() if x.ndim else float(x)


def _check_virtual(file: str, key: str) -> None:
    head, _, tail = key.partition(".")
    for name, keys in (("push", PUSH_KEYS), ("noise", NOISE_KEYS)):
        if head == name and tail not in keys:
            close = closest_names(tail, keys, n=3)
            raise ScenarioError(
                file,
                key,
                f"one of {', '.join(f'{name}.{k}' for k in keys)}",
                key,
                hint=f"did you mean {' or '.join(repr(f'{name}.{c}') for c in close)}?"
                if close
                else "",
            )


# -- building one run's scenario ------------------------------------------------------------
def _validated(table: dict[str, Any], label: str) -> Scenario:
    """The scenario of ``table``, checked like a scenario file (:func:`load_scenario`):
    parsed, every name checked against its robot, the controllers its [expect] names."""
    scenario = parse_scenario(table, file=label)
    robot = scenario.load_robot()
    scenario.check(robot)
    check_claim_names(scenario.expect.claims, robot, file=label)
    check_expect_names(scenario)
    return scenario


def _set_path(table: dict[str, Any], key: str, value: Any, label: str) -> None:
    """Set the scenario key ``key`` (dotted; rows of ``tasks`` by name, ``contacts`` by
    frame, of other lists by index) to ``value``, creating missing tables."""
    parts = key.split(".")
    node: Any = table
    path: list[str] = []
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            node_key = path[-1] if path else ""
            index = _row(node, part, node_key, label, ".".join(path))
            if last:
                raise ScenarioError(label, key, "a key inside a row, not the row itself", value)
            node, path = node[index], [*path, part]
            continue
        if not isinstance(node, dict):
            raise ScenarioError(label, ".".join(path), "a table (a key goes inside)", node)
        if last:
            node[part] = value
            return
        node = node.setdefault(part, {})
        path.append(part)


def _row(rows: list, part: str, list_key: str, label: str, where: str) -> int:
    if part.isdigit():
        if int(part) >= len(rows):
            raise ScenarioError(label, f"{where}.{part}", f"an index below {len(rows)}", part)
        return int(part)
    field_name = _ROW_KEYS.get(list_key)
    names = [r.get(field_name) for r in rows if isinstance(r, Mapping)] if field_name else []
    if part in names:
        return names.index(part)
    what = f"a {field_name} of [[{list_key}]]" if field_name else "an index"
    err = UnknownNameError(field_name or "index", part, [str(n) for n in names])
    raise ScenarioError(label, f"{where}.{part}", what, part, hint=err.suggestion)


def _push(values: Mapping[str, Any], base: list, label: str) -> dict[str, Any]:
    """The run's push: the base scenario's first push, with the ``push.*`` values."""
    first = base[0] if base and isinstance(base[0], Mapping) else {}
    force = np.asarray(first.get("force", [0.0, 0.0, 0.0]), float)
    horizontal = float(np.hypot(force[0], force[1]))
    defaults = {
        "magnitude": float(np.linalg.norm(force)),
        "direction": math.degrees(math.atan2(force[1], force[0])) if horizontal else 0.0,
        "start": first.get("start"),
        "duration": first.get("duration"),
        "body": first.get("body"),
    }
    merged = {**defaults, **values}
    for key, expected in PUSH_KEYS.items():
        value = merged[key]
        if value is None:
            raise ScenarioError(label, f"push.{key}", expected + " (the base has no push)")
        if key != "body" and not (is_number(value) and math.isfinite(value)):
            raise ScenarioError(label, f"push.{key}", expected, value)
    if merged["magnitude"] < 0:
        raise ScenarioError(label, "push.magnitude", PUSH_KEYS["magnitude"], merged["magnitude"])
    angle = math.radians(merged["direction"])
    magnitude = float(merged["magnitude"])
    return {
        "body": merged["body"],
        "start": float(merged["start"]),
        "duration": float(merged["duration"]),
        "force": [magnitude * math.cos(angle), magnitude * math.sin(angle), 0.0],
    }


def _joint_noise(
    scenario: Scenario, robot, sigma: Any, rng: np.random.Generator
) -> dict[str, float]:
    """The initial joints with Gaussian noise of ``sigma`` rad on each, clipped to the
    joints' limits."""
    if not (is_number(sigma) and math.isfinite(sigma) and sigma >= 0):
        raise ScenarioError(scenario.file, "noise.joints", NOISE_KEYS["joints"], sigma)
    q = scenario.initial_joints(robot)
    noisy = np.clip(q + rng.normal(0.0, float(sigma), size=q.shape), robot.q_min, robot.q_max)
    return {name: float(x) for name, x in zip(robot.joint_names, noisy, strict=True)}
