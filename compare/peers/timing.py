"""Per-step timing of the PlaCo peer on the standard stack (closed loop in MuJoCo).

Only :meth:`PlacoController.compute` is timed (new state → τ); the MuJoCo step is not. With
``reports=False`` the controller skips crosswbc's per-level bookkeeping, so the figure is what
PlaCo costs its users plus the adapter's thin glue; ``placo_*`` keys isolate PlaCo's own
``update_kinematics`` + ``solve``.
"""

from __future__ import annotations

import time

import numpy as np

from .stacks import standard_stack


def _stats(samples_s: list[float]) -> dict[str, float]:
    us = np.asarray(samples_s) * 1e6
    return {
        "median_us": float(np.median(us)),
        "p90_us": float(np.percentile(us, 90)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
    }


def time_placo(
    robot_name: str = "g1",
    steps: int = 2000,
    *,
    reference: str = "native",
    warmup: int = 20,
    dt: float = 0.002,
    reports: bool = False,
) -> dict:
    """Run the standard stack in closed loop and time every control step.

    Returns ``{robot, controller, reference, steps, median_us, p90_us, p99_us, max_us,
    placo_median_us, placo_p90_us, placo_max_us, failures, com_error_start, com_error_end}``.
    """
    from scenarios import Kinematics, Simulator, load_robot

    from .placo_adapter import PlacoController

    robot = load_robot(robot_name)
    stack = standard_stack(robot)
    ctrl = PlacoController(robot, dt=dt, reference=reference, diagnostics=False, reports=reports)
    sim = Simulator(robot, timestep=dt)
    sim.reset(robot.standing_configuration("stand"))
    kin = Kinematics(robot)
    com = stack.task("com")
    total, placo_only, failures, errors = [], [], 0, []
    for k in range(steps + warmup):
        state = sim.state
        t0 = time.perf_counter()
        cmd = ctrl.compute(state, stack)
        elapsed = time.perf_counter() - t0
        failures += cmd.failure is not None
        if k >= warmup:
            total.append(elapsed)
            placo_only.append(ctrl.last_timing["placo"])
        sim.step(cmd.tau)
        if k in (0, steps + warmup - 1):
            kin.update(state.q, state.v)
            errors.append(float(np.linalg.norm(com.evaluate(kin, state.t).error)))
    stats = _stats(total)
    placo = _stats(placo_only)
    return {
        "robot": robot.name,
        "controller": "placo",
        "solver": "placo DynamicsSolver",
        "reference": reference,
        "steps": steps,
        **stats,
        "placo_median_us": placo["median_us"],
        "placo_p90_us": placo["p90_us"],
        "placo_max_us": placo["max_us"],
        "failures": failures,
        "com_error_start": errors[0],
        "com_error_end": errors[-1],
    }
