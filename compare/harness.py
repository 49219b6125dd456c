"""Runs controllers on a scenario in MuJoCo and records what they do, step by step.

Two modes:

- **closed**: each controller drives its own simulation from the identical initial state and
  goal schedule. At every state of a run, the other controllers are also evaluated on that
  very state without acting ("shadows"), so each run also yields like-for-like comparisons.
- **lockstep**: one reference controller drives a single simulation; every controller is
  evaluated on each of its states.

Everything recorded is in pinocchio's convention; MuJoCo-measured accelerations come from the
``qacc`` MuJoCo integrated in the step (:attr:`Simulator.last_acceleration`).
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from scenarios.behavior import Level, Moment
from scenarios.command import Command, LevelStatus
from scenarios.contacts import Contact
from scenarios.errors import CrossWBCError
from scenarios.kinematics import Kinematics
from scenarios.logs import get_logger
from scenarios.robot import Robot
from scenarios.scenario import Scenario
from scenarios.sim import Simulator
from scenarios.stack import Stack, State
from scenarios.support import GRAVITY
from scenarios.tasks import (
    AngularMomentumTask,
    ComTask,
    EffortTask,
    GazeTask,
    ObstacleTask,
    OrientationTask,
    PoseTask,
    PositionTask,
    PostureTask,
    Task,
    TaskTerm,
)

from .behavior import Follower, PhaseRecord, normal_forces
from .controllers import (
    Controller,
    ControllerSetup,
    check_expect_names,
    describe_controller,
    make_controller,
)
from .yardstick import Yardstick, needs_yardstick

_LOG = get_logger("compare")


@dataclass
class LevelRow:
    """What the harness keeps of a controller's level at one step."""

    priority: int
    tasks: tuple[str, ...]
    rank: int
    cond_J: float
    cond_Lambda_inv: float
    feasible: bool
    near_rank_change: bool
    status: LevelStatus
    residual: float = 0.0  # ‖J q̈ + J̇ v − a_ref‖ over the level's tasks (mixed units)
    blocked_by: tuple[str, ...] = ()  # inequality rows that keep it from its optimum
    solver: str = ""
    regularization: bool = False
    exactness: str = ""  # why its point is not a well-determined optimum (LevelReport)

    @property
    def blocked(self) -> bool:
        """A task level was kept from its unconstrained optimum (relaxed by the robust
        hierarchy, or left with a residual by the strict one); level 0's relaxation is the
        step's failure (``ControllerTrack.failure``)."""
        held = self.status in (LevelStatus.BLOCKED, LevelStatus.RELAXED)
        return self.priority > 0 and (held or bool(self.blocked_by))


@dataclass
class ControllerTrack:
    """One controller's outputs along a run (driver or shadow)."""

    name: str
    tau: list[np.ndarray] = field(default_factory=list)
    qdd: list[np.ndarray] = field(default_factory=list)
    wrenches: dict[str, list[np.ndarray]] = field(default_factory=dict)
    active: list[tuple[str, ...]] = field(default_factory=list)
    levels: list[list[LevelRow]] = field(default_factory=list)
    solve_time: list[float] = field(default_factory=list)
    failure: list[str | None] = field(default_factory=list)
    predicted: dict[str, list[np.ndarray]] = field(default_factory=dict)
    setup: ControllerSetup | None = None  # its solver and settings


@dataclass
class Run:
    """A simulation driven by ``driver``; ``tracks`` holds every evaluated controller."""

    scenario: Scenario
    robot: Robot
    driver: str
    mode: str
    t: list[float] = field(default_factory=list)
    q: list[np.ndarray] = field(default_factory=list)
    v: list[np.ndarray] = field(default_factory=list)
    qdd_measured: list[np.ndarray] = field(default_factory=list)
    wrench_measured: dict[str, list[np.ndarray]] = field(default_factory=dict)
    contact_rotation: dict[str, list[np.ndarray]] = field(default_factory=dict)
    contact_origin: dict[str, list[np.ndarray]] = field(default_factory=dict)  # world, m
    a_ref: dict[str, list[np.ndarray]] = field(default_factory=dict)
    task_error: dict[str, list[np.ndarray]] = field(default_factory=dict)
    achieved: dict[str, list[np.ndarray]] = field(default_factory=dict)
    task_x: dict[str, list[np.ndarray]] = field(default_factory=dict)
    task_x_des: dict[str, list[np.ndarray]] = field(default_factory=dict)
    task_kinds: dict[str, str] = field(default_factory=dict)
    task_axes: dict[str, tuple[str, ...]] = field(default_factory=dict)  # error coordinates
    tracks: dict[str, ControllerTrack] = field(default_factory=dict)
    # or "fell", "controller error", "stopped" (by a step hook), "interrupted" (Ctrl-C)
    end: str = "completed"
    # Simulated time (s) the run ended at: after its last step, or at the step that failed.
    end_time: float | None = None
    end_message: str = ""
    mocap: list[np.ndarray] = field(default_factory=list)
    qpos: list[np.ndarray] = field(default_factory=list)
    # Per free world object: its centre in the world at each step (m).
    object_position: dict[str, list[np.ndarray]] = field(default_factory=dict)
    # Per obstacle task: MuJoCo's least sphere-to-robot distance at each step (m).
    obstacle_gap: dict[str, list[float]] = field(default_factory=dict)
    # The yardstick's step time (s) timed with each control step (compare.yardstick), when
    # the run was asked to time it; like ``solve_time``, one entry per step.
    yardstick: list[float] = field(default_factory=list)
    # The centroidal angular momentum at each step's state (kg·m²/s, world axes, about the
    # centre of mass: Kinematics.centroidal), whichever controller drove.
    angular_momentum: list[np.ndarray] = field(default_factory=list)
    # The contact frames in force at each step (the action's; unloading ones included).
    in_contact: list[tuple[str, ...]] = field(default_factory=list)
    # The actions the run went through (its behavior: compare.behavior.Follower), whole.
    phases: list[PhaseRecord] = field(default_factory=list)

    @property
    def steps(self) -> int:
        """Number of control steps recorded."""
        return len(self.t)


RANK_MARGIN = 100.0  # a singular value within this factor of the threshold is ambiguous


def near_rank_change(singular_values: np.ndarray, threshold: float) -> bool:
    """True when a singular value lies within ``RANK_MARGIN`` of the rank threshold: the
    level's rank (and with it the least-squares solution) is numerically ambiguous."""
    if threshold <= 0 or len(singular_values) == 0:
        return False
    s = np.asarray(singular_values)
    return bool(np.any((s > threshold / RANK_MARGIN) & (s < threshold * RANK_MARGIN)))


def _record(track: ControllerTrack, cmd: Command, frames: Sequence[str], terms) -> None:
    track.tau.append(np.asarray(cmd.tau, float).copy())
    track.qdd.append(np.asarray(cmd.qdd, float).copy())
    for frame in frames:  # every declared contact; zero while a phase lifts it
        w = cmd.contact_wrenches.get(frame)
        track.wrenches.setdefault(frame, []).append(
            np.zeros(6) if w is None else np.asarray(w, float).copy()
        )
    track.active.append(tuple(cmd.active))
    track.levels.append(
        [
            LevelRow(
                lv.priority,
                tuple(lv.tasks),
                int(lv.rank),
                float(lv.cond_J),
                float(lv.cond_Lambda_inv),
                bool(lv.feasible),
                near_rank_change(lv.singular_values, lv.rank_threshold),
                lv.status,
                float(np.sqrt(sum(r * r for r in lv.residuals.values()))),
                tuple(lv.blocked_by),
                lv.solver,
                lv.regularization,
                lv.exactness,
            )
            for lv in cmd.levels
        ]
    )
    track.solve_time.append(float(cmd.solve_time))
    track.failure.append(cmd.failure)
    for term in terms:
        track.predicted.setdefault(term.name, []).append(term.J @ cmd.qdd + term.drift)


def _inactive(term: TaskTerm) -> TaskTerm:
    """A task term recorded while its task is not active: every value NaN."""
    nan = np.nan
    return TaskTerm(
        term.name,
        term.J,
        np.full_like(term.drift, nan),
        np.full_like(term.a_ref, nan),
        np.full_like(term.error, nan),
        np.full_like(term.velocity, nan),
        np.full(np.shape(np.ravel(term.x)), nan),
        np.full(np.shape(np.ravel(term.x_des)), nan),
    )


def axis_labels(task: Task) -> tuple[str, ...]:
    """Names of a task's error coordinates: axes (x, y, z of a COG or a momentum; a pose's x,
    y, z, rx, ry, rz), a gaze's two local axes, a posture's joints."""
    if isinstance(task, PostureTask):
        return task.joint_names
    if isinstance(task, ComTask | AngularMomentumTask | PositionTask):
        return tuple(task.axes)
    if isinstance(task, PoseTask):
        return ("x", "y", "z", "rx", "ry", "rz")
    if isinstance(task, GazeTask):
        return tuple(a for a in "xyz" if a != task.axis)
    if isinstance(task, OrientationTask):
        return ("x", "y", "z")
    return tuple(f"e{i}" for i in range(task.dim))


def _tilt_deg(q: np.ndarray) -> float:
    R = pin.Quaternion(q[3:7]).matrix()
    return float(np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))


def simulate(
    scenario: Scenario,
    *,
    driver: str,
    evaluate: Sequence[str],
    mode: str,
    solver: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    step_hook: Callable[[Simulator], bool] | None = None,
    yardstick: Yardstick | bool | None = None,
) -> Run:
    """Run ``scenario`` with ``driver`` acting and every controller in ``evaluate`` computing
    a command at each control step (the driver must be among them). ``step_hook(sim)`` is
    called after every simulation step (e.g. an interactive viewer); returning False stops
    the run (``end = "stopped"``). ``yardstick``: time the machine's yardstick
    (:mod:`compare.yardstick`; this one, or a new one when True) after the controllers at
    every control step (``Run.yardstick``); None: when a claim of the scenario on the driver's
    run is stated in it. A ``KeyboardInterrupt`` (Ctrl-C) during the steps ends the
    run with ``end = "interrupted"`` and the steps recorded so far (consistent: a step is
    recorded whole or not at all).

    Timing: the controllers are built, and their kernels compiled or loaded, before the
    first step; the objects of the setup are then frozen for the run (:func:`_freeze_setup`)
    and the garbage collector runs between the timed parts of the steps (the controllers'
    ``compute`` and the yardstick), never inside them (:func:`_collector_paused`)."""
    loop = _set_up(scenario, driver, evaluate, mode, solver, yardstick)
    run, sim, steps = loop.run, loop.sim, scenario.steps
    frozen = _freeze_setup()
    try:
        for k in range(steps):
            if not _step(loop, k):
                break
            if progress is not None:
                progress(k + 1, steps)
            if step_hook is not None and not step_hook(sim):
                run.end, run.end_time = "stopped", sim.time
                break
    except KeyboardInterrupt:  # Ctrl-C: stop cleanly and keep the steps recorded so far
        _trim_to_whole_steps(run)
        run.end, run.end_time = "interrupted", sim.time
        run.end_message = f"interrupted by the user after {run.steps} steps"
    finally:
        if frozen:
            gc.unfreeze()
    if run.end == "completed":
        run.end_time = sim.time
    loop.follower.close(run.end_time)
    run.phases = loop.follower.phases
    return run


@dataclass
class _Loop:
    """What the steps of one run share: every evaluated controller (``names``, the driver
    first) with its own stack, the harness's own view of the tasks (``probe``), the
    simulator, the kinematics of the step's state and the run being recorded."""

    scenario: Scenario
    driver: str
    names: list[str]
    controllers: dict[str, Controller]
    stacks: dict[str, Stack]
    probe: Stack
    sim: Simulator
    kin: Kinematics
    run: Run
    tracked: list[Task]  # the tasks whose coordinates are recorded at every step
    active: set[str]  # the names of the tasks the action in force keeps
    frames: list[str]  # every declared contact frame
    fids: dict[str, int]
    contacts: dict[str, Contact]  # every declared contact, bound, by frame
    obstacles: list[ObstacleTask]
    z0: float  # the initial base height (m)
    follower: Follower  # the action in force and the run's behavior
    stick: Yardstick | None
    cmds: dict[str, Command] = field(default_factory=dict)  # the last control step's commands
    stick_time: float = float("nan")  # the last control step's yardstick time (s)


def _set_up(
    scenario: Scenario,
    driver: str,
    evaluate: Sequence[str],
    mode: str,
    solver: str | None,
    yardstick: Yardstick | bool | None,
) -> _Loop:
    """The run before its first step: the controllers built, every stack started on the
    initial state, the run's description (controllers' setups, task kinds and axes)."""
    check_expect_names(scenario)
    robot = scenario.load_robot()
    names = list(dict.fromkeys([driver, *evaluate]))
    controllers = {n: make_controller(n, robot, scenario, solver=solver) for n in names}
    follower = Follower(scenario, robot.mass * GRAVITY)
    stacks = {n: follower.view(scenario.build_stack(robot)) for n in names}
    probe = follower.view(scenario.build_stack(robot))  # the harness's own view of the tasks
    sim = scenario.make_simulator(robot)
    state0 = sim.state
    kin = Kinematics(robot)
    kin.update(state0.q, state0.v)
    for stack in (*stacks.values(), probe):
        stack.start(kin)
    run = Run(scenario, robot, driver, mode, tracks={n: ControllerTrack(n) for n in names})
    for n in names:
        run.tracks[n].setup = describe_controller(n, controllers[n], probe)
    run.task_kinds = {t.name: t.kind for t in probe.pool if isinstance(t, Task)}
    # Criteria (effort) have no task coordinates to track; constraints are no tasks.
    tracked = [t for t in probe.pool if isinstance(t, Task) and not isinstance(t, EffortTask)]
    run.task_axes = {t.name: axis_labels(t) for t in tracked}
    frames = [c.frame for c in scenario.contacts]
    _LOG.info("%s: %s drives (%s), evaluated: %s", scenario.name, driver, mode, ", ".join(names))
    return _Loop(
        scenario,
        driver,
        names,
        controllers,
        stacks,
        probe,
        sim,
        kin,
        run,
        tracked,
        active={t.name for t in probe.tasks},
        frames=frames,
        fids={f: robot.frame_id(f) for f in frames},
        contacts={c.frame: c.bind(robot) for c in scenario.contacts},
        # Obstacle spheres move in the world whether or not a phase watches them.
        obstacles=[t for t in (*probe.pool, *probe.items) if isinstance(t, ObstacleTask)],
        z0=float(state0.q[2]),
        follower=follower,
        stick=_yardstick(scenario, driver, yardstick),
    )


def _step(loop: _Loop, k: int) -> bool:
    """Step ``k`` of the run, recorded whole; False when it ended the run (``Run.end``)."""
    state = loop.sim.state
    loop.kin.update(state.q, state.v)
    _follow_behavior(loop, state)
    terms = _task_terms(loop, state)
    if k % loop.scenario.decimation == 0 and not _compute(loop, state):
        return False
    tau = _driver_tau(loop, state)
    if tau is None:
        return False
    _actuate(loop, state, tau)
    _record_step(loop, state, terms)
    return not _fell(loop)


def _follow_behavior(loop: _Loop, state: State) -> None:
    """At an action change (:meth:`Follower.advance`), the stacks of the action now in
    force: other contacts and tasks. Tasks that stay keep their goals; tasks that become
    active start now (anchors, trajectory time origin)."""
    run, track = loop.run, loop.run.tracks[loop.driver]
    forces = normal_forces(run.wrench_measured, run.contact_rotation)

    def moment(since: float) -> Moment:
        levels = track.levels[-1] if track.levels else []
        return Moment(
            state.t,
            since,
            lambda name: _error_and_velocity(loop, name, state.t),
            forces,
            [Level(lv.tasks, lv.cond_J, lv.feasible, lv.blocked) for lv in levels],
        )

    # Before the first command, a contact's unloading ramp starts from the robot's weight.
    commanded = normal_forces(track.wrenches, run.contact_rotation)
    weight = run.robot.mass * GRAVITY
    if not loop.follower.advance(state.t, moment, lambda f: commanded.get(f, weight)):
        return
    before = {t.name for t in loop.probe.tasks}
    loop.stacks = {n: loop.follower.view(s) for n, s in loop.stacks.items()}
    loop.probe = loop.follower.view(loop.probe)
    for stack in (*loop.stacks.values(), loop.probe):
        for task in stack.tasks:
            if task.name not in before:
                task.start(loop.kin, state.t)
    loop.active = {t.name for t in loop.probe.tasks}


def _error_and_velocity(loop: _Loop, name: str, t: float) -> tuple[np.ndarray, np.ndarray]:
    """A tracked task's error and velocity at the step's state (what a convergence event
    reads)."""
    term = next(task for task in loop.tracked if task.name == name).evaluate(loop.kin, t)
    return term.error, term.velocity


def _task_terms(loop: _Loop, state: State) -> list[TaskTerm]:
    """Every tracked task's term at the step's state; NaN for a task the phase leaves out,
    so that the per-task series stay aligned with t."""
    return [
        term if term.name in loop.active else _inactive(term)
        for term in (task.evaluate(loop.kin, state.t) for task in loop.tracked)
    ]


def _compute(loop: _Loop, state: State) -> bool:
    """A control step: every controller's command (``loop.cmds``), then the yardstick's
    time when the run times it. False, with the run ended ``"controller error"``, when a
    controller raised: any controller failure ends the run, reported."""
    try:
        with _collector_paused():
            for n in loop.names:
                loop.cmds[n] = loop.controllers[n].compute(state, loop.stacks[n])
    except Exception as err:
        kind = "" if isinstance(err, CrossWBCError) else f"{type(err).__name__}: "
        loop.run.end, loop.run.end_time = "controller error", state.t
        loop.run.end_message = f"{n}: {kind}{err}"
        return False
    if loop.stick is not None:
        with _collector_paused():
            loop.stick_time = loop.stick.tick()
    return True


def _driver_tau(loop: _Loop, state: State) -> np.ndarray | None:
    """The driver's τ of the last control step; None, with the run ended ``"controller
    error"``, when it is not finite."""
    tau = loop.cmds[loop.driver].tau
    if not np.all(np.isfinite(tau)):
        loop.run.end, loop.run.end_time, loop.run.end_message = (
            "controller error",
            state.t,
            "non-finite tau",
        )
        return None
    return tau


def _actuate(loop: _Loop, state: State, tau: np.ndarray) -> None:
    """One simulation step under ``tau``: the obstacle spheres moved to their place at the
    step's time, the pushes active then applied to their bodies."""
    for obstacle in loop.obstacles:
        loop.sim.move_obstacle(obstacle.body, obstacle.sphere.state(state.t)[0])
    external = {
        p.body: np.concatenate([p.force, np.zeros(3)])
        for p in loop.scenario.pushes
        if p.active(state.t)
    }
    loop.sim.step(tau, external=external)


def _record_step(loop: _Loop, state: State, terms: Sequence[TaskTerm]) -> None:
    """The step's series: its state and the simulator's, the tasks' terms against the
    measured acceleration, the contacts, every controller's command and the yardstick."""
    run, sim, kin = loop.run, loop.sim, loop.kin
    measured = sim.last_acceleration
    run.t.append(state.t)
    run.q.append(state.q)
    run.v.append(state.v)
    run.qpos.append(sim.data.qpos.copy())
    run.mocap.append(sim.data.mocap_pos.copy())
    for obstacle in loop.obstacles:
        gap = sim.obstacle_distance(obstacle.body)
        run.obstacle_gap.setdefault(obstacle.name, []).append(gap)
    for obj in loop.scenario.objects:
        if obj.free:
            run.object_position.setdefault(obj.name, []).append(sim.object_position(obj.name))
    run.qdd_measured.append(measured.copy())
    run.angular_momentum.append(kin.centroidal()[2][3:].copy())
    run.in_contact.append(tuple(c.frame for c in loop.probe.contacts))
    origins = {f: kin.placement(loop.fids[f]).translation.copy() for f in loop.frames}
    for f in loop.frames:
        run.contact_rotation.setdefault(f, []).append(loop.contacts[f].rotation(kin).copy())
        run.contact_origin.setdefault(f, []).append(origins[f])
    wrenches = sim.contact_wrenches(origins)
    for frame, w in wrenches.items():
        run.wrench_measured.setdefault(frame, []).append(w)
    for term in terms:
        achieved = term.value(measured, wrenches)  # a frame touching nothing feels 0
        error = term.error if term.forces is None else term.a_ref - achieved
        run.a_ref.setdefault(term.name, []).append(term.a_ref)
        run.task_error.setdefault(term.name, []).append(error)
        run.achieved.setdefault(term.name, []).append(achieved)
        run.task_x.setdefault(term.name, []).append(np.ravel(term.x))
        run.task_x_des.setdefault(term.name, []).append(np.ravel(term.x_des))
    for n in loop.names:
        _record(run.tracks[n], loop.cmds[n], loop.frames, terms)
    if loop.stick is not None:
        run.yardstick.append(loop.stick_time)


def _fell(loop: _Loop) -> bool:
    """Whether the robot fell in the step (base below 60 % of its initial height, or tilted
    past 45°): the run then ends ``"fell"``."""
    q_next = loop.sim.state.q
    if q_next[2] < 0.6 * loop.z0 or _tilt_deg(q_next) > 45.0:
        loop.run.end, loop.run.end_time = "fell", loop.sim.time
        loop.run.end_message = f"base height {q_next[2]:.2f} m, tilt {_tilt_deg(q_next):.0f} deg"
        return True
    return False


def _freeze_setup() -> bool:
    """Move every object alive after the setup (models, controllers, compiled kernels) out
    of the collector's reach for the run (``gc.freeze``, no collection: cyclic garbage among
    them waits for the end of the run): they live as long as the run, and the collections of
    the run then scan only what its steps allocate. False (nothing frozen) when something
    else froze objects already."""
    if gc.get_freeze_count():
        return False
    gc.freeze()
    return True


@contextlib.contextmanager
def _collector_paused() -> Iterator[None]:
    """No garbage collection inside a timed part of a step: a collection that the harness's
    recordings trigger would otherwise count as the solve time of whichever step allocates
    at that moment. The collector runs at the harness's next allocation instead, outside
    the timed part (as :mod:`timeit` keeps it out of its timings)."""
    if not gc.isenabled():
        yield
        return
    gc.disable()
    try:
        yield
    finally:
        gc.enable()


def _yardstick(
    scenario: Scenario, driver: str, wanted: Yardstick | bool | None
) -> Yardstick | None:
    """The run's yardstick, or None when not wanted."""
    if wanted is False or (wanted is None and not needs_yardstick(scenario, driver)):
        return None
    return wanted if isinstance(wanted, Yardstick) else Yardstick()


def _series(obj) -> list[list]:
    """Every per-step list of a :class:`Run` or :class:`ControllerTrack`."""
    out = []
    for value in vars(obj).values():
        if isinstance(value, list):
            out.append(value)
        elif isinstance(value, dict):
            out += [v for v in value.values() if isinstance(v, list)]
    return out


def _trim_to_whole_steps(run: Run) -> None:
    """Cut every series to the steps recorded in full (an interrupt may land mid-step)."""
    series = _series(run) + [s for track in run.tracks.values() for s in _series(track)]
    # A series the run was not asked to record (the yardstick) stays empty: not a step count.
    whole = min((len(s) for s in series if s), default=0)
    for s in series:
        del s[whole:]


def compare_runs(
    scenario: Scenario,
    *,
    controllers: Sequence[str] = ("analytic", "hqp"),
    mode: str = "closed",
    reference: str | None = None,
    solver: str | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    yardstick: Yardstick | bool | None = None,
) -> list[Run]:
    """The runs of a comparison: one per controller (closed) or one (lockstep). After a run
    that was interrupted (Ctrl-C), the remaining ones are not started. ``yardstick``: as
    :func:`simulate`."""
    if mode not in ("closed", "lockstep"):
        raise CrossWBCError(f"mode must be 'closed' or 'lockstep', got {mode!r}")
    drivers = list(controllers) if mode == "closed" else [reference or controllers[0]]
    runs = []
    for driver in drivers:

        def report(k: int, n: int, driver=driver) -> None:
            if progress is not None:
                progress(driver, k, n)

        runs.append(
            simulate(
                scenario,
                driver=driver,
                evaluate=controllers,
                mode=mode,
                solver=solver,
                progress=report,
                yardstick=yardstick,
            )
        )
        if runs[-1].end == "interrupted":
            break
    return runs
