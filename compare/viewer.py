"""Interactive MuJoCo viewer driven by a controller (needs a display)."""

from __future__ import annotations

import time

from scenarios.sim import Simulator

from .harness import simulate


def run_viewer(scenario, controller: str, solver: str | None) -> None:
    """Simulate in real time in ``mujoco.viewer`` until the window closes or the scenario
    ends; the run is the harness's (phases, pushes and obstacles included)."""
    import mujoco.viewer

    shown: dict = {}

    def show(sim: Simulator) -> bool:
        if "viewer" not in shown:
            shown["viewer"] = mujoco.viewer.launch_passive(sim.model, sim.data)
            shown["wall"] = time.perf_counter() - sim.time
        viewer = shown["viewer"]
        if not viewer.is_running():
            return False
        viewer.sync()
        time.sleep(max(0.0, shown["wall"] + sim.time - time.perf_counter()))
        return True

    try:
        simulate(
            scenario,
            driver=controller,
            evaluate=[controller],
            mode="closed",
            solver=solver,
            step_hook=show,
        )
    finally:
        if "viewer" in shown:
            shown["viewer"].close()
