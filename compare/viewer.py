"""Interactive MuJoCo viewer driven by a controller (needs a display)."""

from __future__ import annotations

import time

from scenarios.kinematics import Kinematics

from .controllers import make_controller


def run_viewer(scenario, controller: str, solver: str | None) -> None:
    """Simulate in real time in ``mujoco.viewer`` until the window closes or time runs out."""
    import mujoco.viewer

    robot = scenario.load_robot()
    ctrl = make_controller(controller, robot, scenario, solver=solver)
    stack = scenario.build_stack(robot)
    sim = scenario.make_simulator(robot)
    state = sim.state
    kin = Kinematics(robot)
    kin.update(state.q, state.v)
    stack.start(kin)
    with mujoco.viewer.launch_passive(sim.model, sim.data) as viewer:
        while viewer.is_running() and sim.time < scenario.duration:
            started = time.perf_counter()
            sim.step(ctrl.compute(sim.state, stack).tau)
            viewer.sync()
            time.sleep(max(0.0, scenario.dt - (time.perf_counter() - started)))
