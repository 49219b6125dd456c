"""``crosswbc bench``: per-control-step cost of crosswbc's controllers and its peers.

A control step is everything from a new state to τ: kinematics/dynamics update, task
evaluation and the solve. All controllers see the same smooth state sequence (joints
oscillating about the standing pose), and timings are interleaved — at step k every
controller computes once, in an order rotated with k — so that machine drift hits all alike;
ratios are taken pair by pair from the same run. TSID (optional, own venv) runs in a
subprocess and therefore is not interleaved.

Like for like: every row solves the same problem, the standard stack of
:mod:`compare.peers.stacks` (same tasks, frames, gains, targets, contacts and joint-limit
constraint) on the same states. What differs is how each controller treats it: the ``hier``
column says whether the priorities are strict or weights, and ``missing`` lists the
constraint families of :data:`compare.timing.FAMILIES` the row does not enforce. The first call of each
controller (first-use caches, QP models; numba's kernels are compiled or loaded when a
controller is built) is timed apart (``1st ms``) and excluded from the per-step figures, as
are the warm-up steps.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np

from scenarios import Kinematics, Robot
from scenarios.scenario import cached_robot
from scenarios.toml_reader import load_scenario

from .backend_bench import BACKENDS_SCENARIO, format_backends, measure_backends
from .controllers import make_controller
from .harness import compare_runs
from .peers.stacks import SUPPORTS, standard_stack
from .timing import (
    FAMILIES,
    Row,
    controller_factories,
    families_of,
    missing_families,
    state_sequence,
    timing_row,
)
from .yardstick import REFERENCE_US, Yardstick

SCALING = ("analytic", "hqp/hidaqp", "floor")  # controllers of the scaling tables
TABLES = ("main", "levels", "robots", "support", "binding", "backends")
SECTIONS = ("standard", "levels", "robots", "support", "binding", "backends")
DEFAULT_SECTIONS = SECTIONS[:-1]  # the backends table (every QP backend) is asked for by name
# The binding table: a motion the soles' CoP limits cut short, replayed in lockstep.
BINDING_SCENARIO = "cop_limited_cog"
BINDING_CONTROLLERS = ("hqp", "hqp:strict", "analytic")


def measure(
    robot: Robot,
    *,
    levels: int = 4,
    support: str = "double",
    controllers: Sequence[str] = ("analytic", "hqp", "placo", "floor"),
    steps: int = 300,
    warmup: int = 20,
    dt: float = 0.002,
    stack_name: str = "standard",
    table: str = "main",
) -> list[Row]:
    """Interleaved per-step timings of the given controllers on one configuration; ``table``
    (one of :data:`TABLES`) is recorded in the rows."""
    if table not in TABLES:
        raise ValueError(f"table must be one of {TABLES}, got {table!r}")
    factories = controller_factories(robot, controllers, dt)
    states = state_sequence(robot, steps + warmup, dt)
    instances, stacks, first = {}, {}, {}
    for label, factory in factories.items():
        instances[label] = factory()
        stacks[label] = standard_stack(robot, levels=levels, support=support)
        kin = Kinematics(robot)
        kin.update(states[0].q, states[0].v)
        stacks[label].start(kin)
        started = time.perf_counter()  # first-use caches, QP models (the kernels are ready)
        instances[label].compute(states[0], stacks[label])
        first[label] = (time.perf_counter() - started) * 1e3
    labels = list(instances)
    times: dict[str, list[float]] = {label: [] for label in labels}
    for k, state in enumerate(states):
        order = labels[k % len(labels) :] + labels[: k % len(labels)]
        for label in order:
            started = time.perf_counter()
            instances[label].compute(state, stacks[label])
            elapsed = time.perf_counter() - started
            if k >= warmup:
                times[label].append(elapsed)
    rows = []
    for label in labels:
        us = np.asarray(times[label]) * 1e6
        controller, _, solver = label.partition("/")
        hierarchy, families = families_of(instances[label], stacks[label])
        solver = solver or ("eiquadprog" if controller == "placo" else "-")
        key = (robot.name, stack_name, support, levels, controller, solver)
        rows.append(
            timing_row(
                key,
                us,
                families,
                table=table,
                hierarchy=hierarchy,
                first_call_ms=first[label],
                solves=controller != "floor",
            )
        )
    return rows


def measure_binding(
    *, scenario: str = BINDING_SCENARIO, duration: float | None = None, warmup: int = 20
) -> tuple[list[Row], str]:
    """``(rows, note)``: per-step cost where the inequalities bind. The scenario (the CoP-
    limited COG sine by default, full length unless ``duration``) runs in lockstep driven by
    hqp (robust), the others evaluated on the same states at every step (interleaved); times
    are each controller's own state-to-torque time (``Command.solve_time``, reports apart),
    the first ``warmup`` steps left out (first-use caches and QP models). ``note`` says
    on how many steps hqp left its closed-form fast path and a level was blocked."""
    sc = load_scenario(scenario, duration=duration)
    names = list(BINDING_CONTROLLERS)
    stick = Yardstick()
    (run,) = compare_runs(
        sc, controllers=names, mode="lockstep", reference=names[0], yardstick=stick
    )
    stack = sc.build_stack(run.robot)
    rows = []
    for name in names:
        us = np.asarray(run.tracks[name].solve_time[warmup:]) * 1e6
        hierarchy, families = families_of(make_controller(name, run.robot, sc), stack)
        base, _, variant = name.partition(":")
        if base == "hqp":
            hierarchy = variant or sc.hierarchy
        solver = "hidaqp" if base == "hqp" else "-"
        key = (run.robot.name, sc.name, "double", len(stack.levels), name, solver)
        rows.append(timing_row(key, us, families, table="binding", hierarchy=hierarchy))
    rows.append(_yardstick_row(run, stick, warmup))
    levels = run.tracks[names[0]].levels[warmup:]
    qp = sum(any(lv.priority and lv.solver != "closed_form" for lv in step) for step in levels)
    blocked = sum(any(lv.blocked for lv in step) for step in levels)
    note = (
        f"{sc.name}: {len(levels)} steps driven by {names[0]}; its QP ran on {qp} "
        f"({100 * qp / max(1, len(levels)):.0f} %), a level was blocked on {blocked} "
        f"({100 * blocked / max(1, len(levels)):.0f} %)"
    )
    return rows, note


def _yardstick_row(run, stick, warmup: int) -> Row:
    """The binding table's PlaCo row: its standard step (:mod:`compare.yardstick`), timed
    after the binding controllers at every step of the same run."""
    us = np.asarray(run.yardstick[warmup:]) * 1e6
    hierarchy, families = families_of(stick.controller, stick.stack)
    key = (run.robot.name, "standard", "double", len(stick.stack.levels), "placo", "eiquadprog")
    return timing_row(key, us, families, table="binding", hierarchy=hierarchy)


def _tsid_row(robot_name: str, steps: int) -> tuple[Row | None, str]:
    from .peers.tsid_bench import run_tsid_benchmark

    result = run_tsid_benchmark(robot_name, steps=steps)
    if isinstance(result, str):
        return None, result
    # Contact6d on the four sole corners: friction, CoP, yaw and unilateral by construction.
    families = {"contacts", "friction", "cop", "yaw", "unilateral", "torque"}
    limits = str(result.get("limits", ""))
    families |= {"joint_pos"} if "position" in limits else set()
    families |= {"joint_vel"} if "velocity" in limits else set()
    return (
        Row(
            robot_name,
            "standard",
            "double",
            4,
            "tsid",
            "eiquadprog",
            float(result["median_us"]),
            float(result["p90_us"]),
            float(result.get("p99_us", result["max_us"])),
            float(result["max_us"]),
            int(result["steps"]),
            table="main",
            hierarchy="weighted",
            families=[f for f in FAMILIES if f in families],
            missing=missing_families(families),
        ),
        "",
    )


def run_benchmark(
    *,
    robot: str = "g1",
    stack: str = "standard",
    steps: int = 300,
    sections: Sequence[str] = DEFAULT_SECTIONS,
    echo: Callable[[str], None] = print,
) -> list[Row]:
    """All benchmark tables; prints each as it is measured."""
    rows: list[Row] = []
    r = cached_robot(robot)
    if "standard" in sections:
        table = measure(r, steps=steps, stack_name=stack)
        tsid, why = _tsid_row(robot, steps)
        if tsid is not None:
            table.append(tsid)
        echo(format_table(table, f"standard stack on {robot}, double support"))
        if why:
            echo(f"tsid: skipped — {why}")
        echo(format_ratios(table))
        rows += table
    small = max(1, steps // 2)  # the sweeps take half as many steps per configuration
    sweeps = {
        "levels": (
            f"scaling with the number of levels on {robot}",
            [(r, {"levels": n}) for n in range(1, 9)],
        ),
        "robots": (
            "scaling with the robot (standard stack)",
            [(cached_robot(n), {}) for n in ("g1", "talos", "talos_full")],
        ),
        "support": (
            f"double support, single support, free flight on {robot}",
            [(r, {"support": s}) for s in SUPPORTS],
        ),
    }
    for section, (title, configs) in sweeps.items():
        if section not in sections:
            continue
        table = [
            row
            for model, options in configs
            for row in measure(
                model,
                controllers=SCALING,
                steps=small,
                stack_name=stack,
                table=section,
                **options,
            )
        ]
        echo(format_table(table, title))
        rows += table
    if "binding" in sections:
        if robot == "g1":
            table, note = measure_binding()
            echo(format_table(table, "where the inequalities bind (lockstep, own solve times)"))
            echo(note)
            echo(format_binding_ratios(table))
            rows += table
        else:
            echo(f"binding: skipped — {BINDING_SCENARIO} is a G1 scenario")
    if "backends" in sections:
        if robot == "g1":
            table, note = measure_backends(push=30.0)
            echo(format_backends(table, note))
            rows += table
        else:
            echo(f"backends: skipped — {BACKENDS_SCENARIO} is a G1 scenario")
    return rows


def format_table(rows: list[Row], title: str) -> str:
    """The rows as a text table; ``missing`` lists the families of :data:`compare.timing.FAMILIES` a row
    does not enforce (``-``: none missing; the floor solves nothing)."""
    lines = [
        f"\n{title}",
        f"{'robot':<11}{'support':<8}{'lvl':>4}  {'controller':<11}{'solver':<17}"
        f"{'median µs':>10}{'p90 µs':>9}{'p99 µs':>9}{'max µs':>9}{'steps/s':>9}"
        f"{'1st ms':>9}  {'hier':<9}missing",
    ]
    for r in rows:
        missing = ",".join(r.missing) or "-"
        if r.controller == "floor":
            missing = "(no solve)"
        first = f"{r.first_call_ms:>9.1f}" if np.isfinite(r.first_call_ms) else f"{'-':>9}"
        lines.append(
            f"{r.robot:<11}{r.support:<8}{r.levels:>4}  {r.controller:<11}{r.solver:<17}"
            f"{r.median_us:>10.0f}{r.p90_us:>9.0f}{r.p99_us:>9.0f}{r.max_us:>9.0f}"
            f"{1e6 / r.median_us:>9.0f}{first}  {r.hierarchy:<9}{missing}"
        )
    return "\n".join(lines)


def format_binding_ratios(binding: list[Row]) -> str:
    """Median ratios of the binding table: against analytic on the same states, and against
    PlaCo's standard step timed interleaved in the same run (:mod:`compare.yardstick`, the
    machine's speed at the moment), with what a 1 ms target set where that step took
    :data:`compare.yardstick.REFERENCE_US` becomes in that unit."""
    analytic = next((r for r in binding if r.controller == "analytic"), None)
    placo = next((r for r in binding if r.controller == "placo"), None)
    lines = ["ratios of medians (same run):"]
    for r in binding:
        parts = []
        if analytic is not None and r is not analytic and r is not placo:
            parts.append(f"{r.median_us / analytic.median_us:.2f}× analytic (same states)")
        if placo is not None and r is not placo:
            parts.append(f"{r.median_us / placo.median_us:.2f}× placo's standard step")
        if parts:
            lines.append(f"  {r.controller}: " + ", ".join(parts))
    if placo is not None:
        lines.append(
            f"  (placo's standard step timed after the others at every step; the target "
            f"'median ≤ 1 ms' was set where it took {REFERENCE_US:.0f} µs: "
            f"≤ {1e3 / REFERENCE_US:.2f}×)"
        )
    return "\n".join(lines)


def format_ratios(rows: list[Row]) -> str:
    """Median ratios against PlaCo (the target: ≤ 1.0) and against the pinocchio floor."""
    by = {(r.controller, r.solver): r for r in rows}
    placo = next((r for r in rows if r.controller == "placo"), None)
    floor = next((r for r in rows if r.controller == "floor"), None)
    lines = ["ratios of medians (same run):"]
    for key, r in by.items():
        if r.controller in ("placo", "floor"):
            continue
        parts = []
        if placo is not None:
            parts.append(f"{r.median_us / placo.median_us:.2f}× placo")
        if floor is not None:
            parts.append(f"{r.median_us / floor.median_us:.1f}× floor")
        lines.append(f"  {key[0]}/{key[1]}: " + ", ".join(parts))
    return "\n".join(lines)


def machine() -> str:
    """The CPU's model name, for the benchmark's header."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}"


def write_json(rows: list[Row], path: str | Path) -> None:
    """Write the rows as a JSON list, creating the folder."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps([asdict(r) for r in rows], indent=1))
