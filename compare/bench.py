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
constraint families of :data:`FAMILIES` the row does not enforce. The first call of each
controller (first-use caches, QP models; numba's kernels are compiled or loaded when a
controller is built) is timed apart (``1st ms``) and excluded from the per-step figures, as
are the warm-up steps.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from scenarios import FrameTask, JointLimitsTask, Kinematics, Robot, Stack, State
from scenarios.limits import ContactLimits, JointBounds, TorqueLimits
from scenarios.scenario import cached_robot
from scenarios.toml_reader import load_scenario

from .peers.stacks import SUPPORTS, standard_stack

SCALING = ("analytic", "hqp/hidaqp", "floor")  # controllers of the scaling tables
TABLES = ("main", "levels", "robots", "support", "binding", "backends")
SECTIONS = ("standard", "levels", "robots", "support", "binding", "backends")
DEFAULT_SECTIONS = SECTIONS[:-1]  # the backends table (every QP backend) is asked for by name
# The binding table: a motion the soles' CoP limits cut short, replayed in lockstep.
BINDING_SCENARIO = "cop_limited_cog"
BINDING_CONTROLLERS = ("hqp", "hqp:strict", "analytic")
# Constraint families of the standard problem: rigid sole contacts, friction pyramids, centre
# of pressure in the sole, yaw moment in the sole's wrench cone, unilateral normal forces,
# torque limits, joint position and joint velocity limits.
FAMILIES = (
    "contacts",
    "friction",
    "cop",
    "yaw",
    "unilateral",
    "torque",
    "joint_pos",
    "joint_vel",
)


@dataclass
class Row:
    """One benchmark row (µs per control step; ``first_call_ms``: the controller's first
    call, compilation included, not in the statistics)."""

    robot: str
    stack: str
    support: str
    levels: int
    controller: str
    solver: str
    median_us: float
    p90_us: float
    p99_us: float
    max_us: float
    steps: int
    table: str = "main"
    first_call_ms: float = float("nan")
    hierarchy: str = "-"
    families: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    # The backends table (compare.backend_bench): τ against the default backend's, relative.
    tau_rel_max: float = float("nan")
    tau_steps_over: int = 0
    tau_steps_explained: int = 0  # of those, how many the default's level reports explain
    tau_steps_own: int = 0  # ... and how many only the backend's own reports explain


def _missing(families: set[str]) -> list[str]:
    return [f for f in FAMILIES if f not in families]


# The bench's family labels of each constraint type a controller may enforce.
_LABELS: dict[type, Callable[[object], set[str]]] = {
    ContactLimits: lambda c: {
        k
        for k, on in (
            ("friction", c.friction),
            ("cop", c.cop),
            ("yaw", c.torsion),
            ("unilateral", c.unilateral),
        )
        if on
    },
    TorqueLimits: lambda c: {"torque"},
    JointBounds: lambda c: {
        k for k, on in (("joint_pos", c.position), ("joint_vel", c.velocity)) if on
    },
    JointLimitsTask: lambda c: {"joint_pos"},
}


def families_of(controller, stack: Stack) -> tuple[str, set[str]]:
    """(hierarchy, constraint families) a controller instance enforces on ``stack``: a peer's
    own limits, or the families of the stack's items our controllers say they enforce
    (``enforcement(stack)``)."""
    from hqp import HQPController

    from .peers.placo_adapter import PlacoController

    if isinstance(controller, Floor):
        return "-", set()
    if isinstance(controller, PlacoController):
        # Planar contacts: unilateral, CoP in the rectangle, friction pyramid; no yaw bound.
        joint_pos, joint_vel, torque = controller.limits
        on = {"joint_pos": joint_pos, "joint_vel": joint_vel, "torque": torque}
        return "weighted", {"contacts", "friction", "cop", "unilateral"} | {
            k for k, v in on.items() if v
        }
    enforced = set(controller.enforcement(stack).enforced)
    families = {"contacts"}  # both laws hold their contacts as equalities
    for item in stack.constraints:
        labels = _LABELS.get(type(item))
        if labels is not None and item.name in enforced:
            families |= labels(item)
    hierarchy = controller.options.mode if isinstance(controller, HQPController) else "strict"
    return hierarchy, families


def state_sequence(robot: Robot, steps: int, dt: float = 0.002, seed: int = 0) -> list[State]:
    """Joints oscillating (±0.05 rad, 0.3–1 Hz) about the standing pose; exact velocities."""
    rng = np.random.default_rng(seed)
    q0 = robot.standing_configuration("stand")
    amp = 0.05 * rng.uniform(0.5, 1.0, robot.n)
    freq = rng.uniform(0.3, 1.0, robot.n)
    phase = rng.uniform(0, 2 * np.pi, robot.n)
    out = []
    for k in range(steps):
        t = k * dt
        w = 2 * np.pi * freq
        q = q0.copy()
        q[7:] = np.clip(q0[7:] + amp * np.sin(w * t + phase), robot.q_min, robot.q_max)
        v = np.zeros(robot.nv)
        v[6:] = amp * w * np.cos(w * t + phase)
        out.append(State(q, v, t))
    return out


class Floor:
    """What any controller pays at least: crba, nonLinearEffects and the frame Jacobians of
    the stack's tasks and contacts (pinocchio)."""

    def __init__(self, robot: Robot) -> None:
        self.model = robot.pin_model
        self.data = self.model.createData()
        self.robot = robot

    def compute(self, state: State, stack: Stack) -> None:
        """The dynamics and kinematics update alone (the floor row: no task, no solve)."""
        model, data = self.model, self.data
        pin.crba(model, data, state.q)
        pin.nonLinearEffects(model, data, state.q, state.v)
        pin.computeJointJacobians(model, data, state.q)
        pin.updateFramePlacements(model, data)
        for fid in self._frames(stack):
            pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)

    def _frames(self, stack: Stack) -> list[int]:
        fids = [self.robot.frame_id(c.frame) for c in stack.contacts]
        fids += [t.frame_id for t in stack.tasks if isinstance(t, FrameTask)]
        return fids


def controller_factories(robot: Robot, names: Sequence[str], dt: float) -> dict[str, Callable]:
    """``{label: factory}`` for the requested controller names (``hqp`` expands to every
    installed backend)."""
    out: dict[str, Callable] = {}
    for name in names:
        if name == "analytic":
            from analytic import NullSpaceController

            out["analytic"] = lambda: NullSpaceController(robot, diagnostics=False)
        elif name == "hqp":
            from hqp import HQPController, HQPOptions, available_solvers

            for solver in available_solvers():
                out[f"hqp/{solver}"] = lambda s=solver: HQPController(
                    robot, solver=s, options=HQPOptions(dt=dt, diagnostics=False)
                )
        elif name.startswith("hqp/"):
            from hqp import HQPController, HQPOptions

            solver = name.split("/", 1)[1]
            out[name] = lambda s=solver: HQPController(
                robot, solver=s, options=HQPOptions(dt=dt, diagnostics=False)
            )
        elif name == "placo":
            from .peers.placo_adapter import PlacoController, placo_available

            if placo_available():
                out["placo"] = lambda: PlacoController(
                    robot, dt=dt, reference="native", reports=False, diagnostics=False
                )
        elif name == "floor":
            out["floor"] = lambda: Floor(robot)
    return out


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


def timing_row(
    key: tuple, us: np.ndarray, families: set[str], *, solves: bool = True, **fields
) -> Row:
    """The :class:`Row` of per-step times ``us`` (µs): ``key`` = (robot, stack, support,
    levels, controller, solver); the families it enforces and those it leaves out
    (none for a row that solves nothing: ``solves=False``); ``fields``: the other
    :class:`Row` fields."""
    return Row(
        *key,
        float(np.median(us)),
        float(np.percentile(us, 90)),
        float(np.percentile(us, 99)),
        float(us.max()),
        len(us),
        families=[f for f in FAMILIES if f in families],
        missing=_missing(families) if solves else [],
        **fields,
    )


def measure_binding(
    *, scenario: str = BINDING_SCENARIO, duration: float | None = None, warmup: int = 20
) -> tuple[list[Row], str]:
    """``(rows, note)``: per-step cost where the inequalities bind. The scenario (the CoP-
    limited COG sine by default, full length unless ``duration``) runs in lockstep driven by
    hqp (robust), the others evaluated on the same states at every step (interleaved); times
    are each controller's own state-to-torque time (``Command.solve_time``, reports apart),
    the first ``warmup`` steps left out (first-use caches and QP models). ``note`` says
    on how many steps hqp left its closed-form fast path and a level was blocked."""
    from .controllers import make_controller
    from .harness import compare_runs
    from .yardstick import Yardstick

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
            missing=_missing(families),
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
        from .backend_bench import BACKENDS_SCENARIO, format_backends, measure_backends

        if robot == "g1":
            table, note = measure_backends(push=30.0)
            echo(format_backends(table, note))
            rows += table
        else:
            echo(f"backends: skipped — {BACKENDS_SCENARIO} is a G1 scenario")
    return rows


def format_table(rows: list[Row], title: str) -> str:
    """The rows as a text table; ``missing`` lists the families of :data:`FAMILIES` a row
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
    from .yardstick import REFERENCE_US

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
