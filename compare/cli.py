"""The ``crosswbc`` command line.

Exit codes: 0 success, 1 the run completed but equivalence failed on expected-equal steps,
2 bad input (one-line message on stderr).
"""

from __future__ import annotations

import argparse
import importlib.metadata
import sys
from collections.abc import Sequence
from pathlib import Path

from scenarios.errors import CrossWBCError


def _version() -> str:
    try:
        return importlib.metadata.version("crosswbc")
    except importlib.metadata.PackageNotFoundError:
        return "0+unknown"


def _cmd_list(args: argparse.Namespace) -> int:
    from scenarios.robot import available_robots
    from scenarios.scenario import library_names

    print("robots:    " + ", ".join(available_robots()))
    print("scenarios: " + ", ".join(library_names()))
    try:
        from hqp import available_solvers

        print("solvers:   " + ", ".join(available_solvers()))
    except ImportError:
        print("solvers:   (hqp not installed)")
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from PIL import Image

    from scenarios.scenario import load_scenario
    from scenarios.sim import Simulator

    from .render import FrameRenderer

    scenario = load_scenario(args.scenario)
    robot = scenario.load_robot()
    sim = Simulator(
        robot, timestep=scenario.dt, friction=scenario.friction, obstacles=scenario.obstacles
    )
    state = scenario.initial_state(robot)
    sim.reset(state.q, state.v)
    renderer = FrameRenderer(sim.model, width=args.width, height=args.height)
    image = renderer.render(sim.data.qpos, mocap_pos=list(sim.data.mocap_pos))
    renderer.close()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(out)
    print(f"{scenario.name}: initial state of {robot.name} rendered to {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="crosswbc",
        description="Whole-body torque control of humanoids: Sentis's prioritized "
        "operational-space control, analytic and hierarchical-QP, compared in MuJoCo.",
    )
    parser.add_argument("--version", action="version", version=f"crosswbc {_version()}")
    sub = parser.add_subparsers(dest="command")

    p = sub.add_parser("list", help="robots, scenarios and QP solvers available")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("show", help="render a scenario's initial state (headless MuJoCo)")
    p.add_argument("scenario", nargs="?", default="reach_gaze", help="name or FILE.toml")
    p.add_argument("--out", default="initial.png", help="PNG file to write")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.set_defaults(func=_cmd_show)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except CrossWBCError as err:
        print(f"crosswbc: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
