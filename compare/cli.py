"""The ``crosswbc`` command line.

Exit codes: 0 success, 1 the run completed but equivalence failed on expected-equal steps,
2 bad input (one-line message on stderr), 3 a claim of the scenario (``[[expect.claims]]``)
does not hold. When several apply, the first of 2, 3, 1 is returned.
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

    from .render import FrameRenderer

    scenario = load_scenario(args.scenario)
    robot = scenario.load_robot()
    sim = scenario.make_simulator(robot)
    renderer = FrameRenderer(sim.model, width=args.width, height=args.height)
    image = renderer.render(sim.data.qpos, mocap_pos=list(sim.data.mocap_pos))
    renderer.close()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(out)
    print(f"{scenario.name}: initial state of {robot.name} rendered to {out}")
    return 0


class _Progress:
    """A one-line progress bar on stderr, for terminals only."""

    def __init__(self) -> None:
        self.enabled = sys.stderr.isatty()
        self._last = -1

    def __call__(self, label: str, k: int, n: int) -> None:
        if not self.enabled or n < 500:
            return
        pct = int(100 * k / n)
        if pct != self._last:
            self._last = pct
            bar = "#" * (pct // 4)
            end = "\n" if k == n else ""
            print(f"\r{label:>10} [{bar:<25}] {pct:3d}%", end=end, file=sys.stderr, flush=True)


def _controllers(text: str) -> list[str]:
    from .controllers import controller_factory

    names = [c.strip() for c in text.split(",") if c.strip()]
    for name in names:
        controller_factory(name)  # unknown names fail before anything is simulated
    if not names:
        raise CrossWBCError("--controllers needs at least one name")
    return names


def _cmd_compare(args: argparse.Namespace) -> int:
    from scenarios.scenario import load_scenario

    from .harness import compare_runs
    from .outputs import claims_failed, equivalence_failed, summarize, write_dump, write_json
    from .report import write_report

    scenario = load_scenario(args.scenario, duration=args.duration)
    controllers = _controllers(args.controllers)
    if args.reference is not None and args.reference not in controllers:
        raise CrossWBCError(f"--reference {args.reference} is not among --controllers")
    runs = compare_runs(
        scenario,
        controllers=controllers,
        mode=args.mode,
        reference=args.reference,
        solver=args.solver,
        progress=_Progress(),
    )
    summary = summarize(runs, controllers)
    out_dir = Path(args.out or Path("reports") / scenario.name)
    if args.json:
        write_json(summary, args.json)
    write_json(summary, out_dir / "summary.json")
    if args.dump:
        write_dump(runs, controllers, args.dump)
    html_path, md_path = write_report(runs, summary, out_dir, render=not args.no_render)
    print(md_path.read_text())
    print(f"report: {html_path}")
    if claims_failed(summary):
        return 3
    return 1 if equivalence_failed(summary) else 0


def _cmd_run(args: argparse.Namespace) -> int:
    from scenarios.scenario import load_scenario

    from .harness import simulate

    scenario = load_scenario(args.scenario, duration=args.duration)
    _controllers(args.controller)
    if args.viewer:
        return _viewer(scenario, args.controller, args.solver)
    run = simulate(
        scenario,
        driver=args.controller,
        evaluate=[args.controller],
        mode="closed",
        solver=args.solver,
        progress=lambda k, n: _Progress()(args.controller, k, n),
    )
    print(
        f"{scenario.name} with {args.controller}: {run.end} after {run.steps} steps"
        + (f" ({run.end_message})" if run.end_message else "")
    )
    if args.video:
        from .video import write_video

        path = write_video(run, args.video)
        print(f"video: {path}")
    return 0


def _viewer(scenario, controller: str, solver: str | None) -> int:
    import os

    if not os.environ.get("DISPLAY") and os.environ.get("MUJOCO_GL") in ("egl", "osmesa"):
        raise CrossWBCError("--viewer needs a display (DISPLAY is not set); use --video FILE.mp4")
    from .viewer import run_viewer

    run_viewer(scenario, controller, solver)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import machine, run_benchmark, write_json

    print(f"machine: {machine()}")
    sections = [s.strip() for s in args.sections.split(",") if s.strip()]
    rows = run_benchmark(robot=args.robot, stack=args.stack, steps=args.steps, sections=sections)
    if args.json:
        write_json(rows, args.json)
        print(f"json: {args.json}")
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

    p = sub.add_parser("compare", help="run controllers on a scenario and compare them")
    p.add_argument("scenario", nargs="?", default="reach_gaze", help="name or FILE.toml")
    p.add_argument("--controllers", default="analytic,hqp", help="comma-separated names")
    p.add_argument("--solver", default=None, help="QP backend of hqp (default proxqp)")
    p.add_argument("--mode", choices=["closed", "lockstep"], default="closed")
    p.add_argument("--reference", default=None, help="the driving controller in lockstep")
    p.add_argument("--duration", type=float, default=None, help="override, seconds")
    p.add_argument("--json", default=None, help="write the JSON summary here too")
    p.add_argument("--dump", default=None, help="write per-step arrays to FILE.npz")
    p.add_argument("--out", default=None, help="report folder (default reports/<scenario>)")
    p.add_argument("--no-render", action="store_true", help="skip the keyframe renders")
    p.set_defaults(func=_cmd_compare)

    p = sub.add_parser("run", help="run one controller on a scenario")
    p.add_argument("scenario", help="name or FILE.toml")
    p.add_argument("--controller", default="analytic")
    p.add_argument("--solver", default=None)
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--video", default=None, help="write an MP4 (or GIF) of the run")
    p.add_argument("--viewer", action="store_true", help="interactive MuJoCo viewer")
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("bench", help="per-step cost of the controllers and their peers")
    p.add_argument("--robot", choices=["g1", "talos", "talos_full"], default="g1")
    p.add_argument("--stack", choices=["standard"], default="standard")
    p.add_argument("--steps", type=int, default=300, help="timed steps per configuration")
    p.add_argument("--sections", default="standard,levels,robots,support")
    p.add_argument("--json", default=None, help="write the rows as JSON")
    p.set_defaults(func=_cmd_bench)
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
