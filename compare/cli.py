"""The ``crosswbc`` command line.

Exit codes of ``crosswbc compare`` (``crosswbc compare --help`` and the README list them):

- 0: success;
- 1: the controllers disagreed on steps where they are expected to be equal;
- 2: bad input (a file, key or flag; one line on stderr, no traceback) — every command;
- 3: a claim declared in the scenario's ``[expect]`` does not hold;
- 4: a run fell though the scenario does not declare it, or every run ended in a controller
  error;
- 130: interrupted (Ctrl-C): the steps computed so far are written.

When several apply, the first of 2, 130, 4, 3, 1 is returned.

Only light modules are imported here: :func:`main` sets the process environment
(:func:`scenarios.environment.configure_environment`: single-threaded BLAS, headless GL)
before numpy and MuJoCo are first imported.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import logging
import math
import os
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import NoReturn

import scenarios.environment
from scenarios.errors import CrossWBCError, InvalidParameter

EXIT_CODES = """exit codes:
  0    success
  1    the controllers disagreed on steps where they are expected to be equal
  2    bad input: a file, key or flag (one line on stderr)
  3    a claim declared in the scenario's [expect] does not hold
  4    a run fell though the scenario does not declare it, or every run ended in a
       controller error
  130  interrupted (Ctrl-C): what was computed is written
when several apply, the first of 2, 130, 4, 3, 1 is returned"""
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".gif", ".tif", ".tiff", ".webp")


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2), like every other bad input."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


class _LogLines(logging.Handler):
    """Log records as lines on stderr, written around a live progress bar (tqdm.write)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            from tqdm import tqdm

            tqdm.write(self.format(record), file=sys.stderr)
        except Exception:
            self.handleError(record)


@contextlib.contextmanager
def _verbose(level: int) -> Iterator[None]:
    """With ``-v`` (``level`` 1) the ``crosswbc`` loggers' INFO events on stderr, with
    ``-vv`` their DEBUG lines too; for the command's duration only."""
    if not level:
        yield
        return
    logger = logging.getLogger("crosswbc")
    handler = _LogLines()
    handler.setFormatter(logging.Formatter("%(name)s: %(levelname)s: %(message)s"))
    old = logger.level
    logger.setLevel(logging.INFO if level == 1 else logging.DEBUG)
    logger.addHandler(handler)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(old)


def _version() -> str:
    try:
        return importlib.metadata.version("crosswbc")
    except importlib.metadata.PackageNotFoundError:
        return "0+unknown"


# -- argument types ----------------------------------------------------------------------------
def _int_range(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"expected an integer in {lo}–{hi}, got {value}")
        return value

    return parse


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number of seconds > 0, got {text}")
    return value


def _output_file(path: str | None, flag: str, suffixes: Sequence[str] = ()) -> Path | None:
    """Check before any work that ``path`` can be written as a file."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise CrossWBCError(f"{flag} {path}: is a directory; give a file name")
    if suffixes and p.suffix.lower() not in suffixes:
        raise CrossWBCError(f"{flag} {path}: expected a file ending in {', '.join(suffixes)}")
    _creatable(p.parent, flag, path)
    return p


def _output_dir(path: Path, flag: str) -> Path:
    if path.exists() and not path.is_dir():
        raise CrossWBCError(f"{flag} {path}: exists and is not a directory")
    _creatable(path, flag, str(path))
    return path


def _creatable(folder: Path, flag: str, path: str) -> None:
    """The nearest existing ancestor of ``folder`` is a writable directory."""
    probe = folder.resolve()
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise CrossWBCError(f"{flag} {path}: {probe} is not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise CrossWBCError(f"{flag} {path}: {probe} is not writable")


def _write_error(flag: str, path: object, err: OSError) -> CrossWBCError:
    return CrossWBCError(f"{flag} {path}: cannot write ({err.strerror or err})")


# -- commands ----------------------------------------------------------------------------------
def _cmd_list(args: argparse.Namespace) -> int:
    from scenarios.robot import available_robots
    from scenarios.toml_reader import library_names

    from .controllers import DEFAULT_SOLVER, REGISTRY, spec_grammar

    print("robots:      " + ", ".join(available_robots()))
    print("scenarios:   " + ", ".join(library_names()))
    print("controllers: " + ", ".join(spec_grammar(name) for name in REGISTRY))
    for name, kind in REGISTRY.items():
        if kind.hierarchies:
            print(
                f"  {name} HIERARCHY: {', '.join(kind.hierarchies)} (default: the scenario's "
                f"[{name}] hierarchy)"
            )
        if kind.takes_solver:
            print(
                f"  {name} SOLVER: one of the solvers below (default: --solver, else "
                f"{DEFAULT_SOLVER}); e.g. {name}:strict:quadprog, {name}:quadprog,{name}"
            )
    try:
        from hqp import available_solvers
        from hqp.solvers import loop_fit

        names = available_solvers()
        print("solvers:     " + ", ".join(names))
        fits: dict[str, list[str]] = {}
        for name in names:
            fits.setdefault(loop_fit(name), []).append(name)
        for fit, members in fits.items():
            print(f"  {fit}: {', '.join(members)}")
        print("  (per-step cost where constraints bind: docs/equivalence.md)")
    except ImportError:
        print("solvers:     (hqp not installed)")
    return 0


def _load(args: argparse.Namespace):
    """The scenario of the command, its ``--duration`` override applied."""
    from scenarios.toml_reader import load_scenario

    scenario = load_scenario(args.scenario)
    if getattr(args, "duration", None) is not None:
        try:
            scenario = scenario.with_duration(args.duration)
        except InvalidParameter as err:
            raise CrossWBCError(
                f"--duration {args.duration:g}: expected {err.expected} for {scenario.name}"
            ) from None
    return scenario


def _cmd_show(args: argparse.Namespace) -> int:
    from .render import FrameRenderer, load_mujoco

    out = _output_file(args.out, "--out", IMAGE_SUFFIXES) or Path("initial.png")
    load_mujoco()
    from PIL import Image

    scenario = _load(args)
    robot = scenario.load_robot()
    sim = scenario.make_simulator(robot)
    renderer = FrameRenderer(
        sim.model, width=args.width, height=args.height, base_height=float(sim.data.qpos[2])
    )
    try:
        image = renderer.render(sim.data.qpos, mocap_pos=list(sim.data.mocap_pos))
    finally:
        renderer.close()
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        Image.fromarray(image).save(out)
    except OSError as err:
        raise _write_error("--out", out, err) from None
    print(f"{scenario.name}: initial state of {robot.name} rendered to {out}")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from .controllers import check_solver, parse_controllers
    from .render import load_mujoco

    controllers = parse_controllers(args.controllers)
    check_solver(args.solver, controllers)
    if args.reference is not None and args.mode != "lockstep":
        raise CrossWBCError(
            f"--reference {args.reference}: only --mode lockstep has one driving controller"
        )
    if args.reference is not None and args.reference not in controllers:
        raise CrossWBCError(f"--reference {args.reference} is not among --controllers")
    json_path = _output_file(args.json, "--json", (".json",))
    dump_path = _output_file(args.dump, "--dump", (".npz",))
    load_mujoco()
    scenario = _load(args)
    out_dir = _output_dir(Path(args.out or Path("reports") / scenario.name), "--out")

    from .harness import compare_runs
    from .outputs import exit_code, summarize, write_dump, write_json
    from .progress import Progress
    from .report import write_report

    progress = Progress()
    try:
        runs = compare_runs(
            scenario,
            controllers=controllers,
            mode=args.mode,
            reference=args.reference,
            solver=args.solver,
            progress=progress,
        )
    finally:
        progress.close()
    summary = summarize(runs, controllers)
    try:
        if json_path is not None:
            write_json(summary, json_path)
        write_json(summary, out_dir / "summary.json")
        if dump_path is not None:
            write_dump(runs, controllers, dump_path)
        html_path, md_path = write_report(runs, summary, out_dir, render=not args.no_render)
    except OSError as err:
        raise _write_error("output", err.filename, err) from None
    print(md_path.read_text())
    print(f"report: {html_path}")
    code = exit_code(summary)
    if code == EXIT_INTERRUPTED:
        print("crosswbc: interrupted; the steps computed so far are written", file=sys.stderr)
    return code


def _cmd_run(args: argparse.Namespace) -> int:
    from .controllers import check_solver, parse_controllers
    from .render import load_mujoco

    (controller,) = parse_controllers([args.controller])
    check_solver(args.solver, [controller])
    video = _output_file(args.video, "--video", (".mp4", ".gif"))
    json_path = _output_file(args.json, "--json", (".json",))
    load_mujoco()
    scenario = _load(args)
    if args.viewer:
        return _viewer(scenario, controller, args.solver)
    from .harness import simulate
    from .progress import Progress

    progress = Progress()
    try:
        run = simulate(
            scenario,
            driver=controller,
            evaluate=[controller],
            mode="closed",
            solver=args.solver,
            progress=lambda k, n: progress(controller, k, n),
        )
    finally:
        progress.close()
    print(
        f"{scenario.name} with {controller}: {run.end} after {run.steps} steps"
        + (f" ({run.end_message})" if run.end_message else "")
    )
    if json_path is not None:
        from .outputs import run_summary, write_json

        try:
            write_json(run_summary(run), json_path)
        except OSError as err:
            raise _write_error("--json", json_path, err) from None
        print(f"json: {json_path}")
    if video is not None and run.steps:
        from .video import write_video

        try:
            print(f"video: {write_video(run, video)}")
        except OSError as err:
            raise _write_error("--video", video, err) from None
    return EXIT_INTERRUPTED if run.end == "interrupted" else 0


def _viewer(scenario, controller: str, solver: str | None) -> int:
    if not os.environ.get("DISPLAY") and os.environ.get("MUJOCO_GL") in ("egl", "osmesa"):
        raise CrossWBCError("--viewer needs a display (DISPLAY is not set); use --video FILE.mp4")
    from .viewer import run_viewer

    run_viewer(scenario, controller, solver)
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import SECTIONS, machine, run_benchmark, write_json

    json_path = _output_file(args.json, "--json", (".json",))
    sections = [s.strip() for s in args.sections.split(",") if s.strip()]
    unknown = [s for s in sections if s not in SECTIONS]
    if unknown or not sections:
        raise CrossWBCError(
            f"--sections {args.sections!r}: expected a comma-separated subset of "
            + ", ".join(SECTIONS)
        )
    print(f"machine: {machine()}")
    rows = run_benchmark(robot=args.robot, stack=args.stack, steps=args.steps, sections=sections)
    if json_path is not None:
        try:
            write_json(rows, json_path)
        except OSError as err:
            raise _write_error("--json", json_path, err) from None
        print(f"json: {json_path}")
    return 0


# -- parser ------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    """The ``crosswbc`` argument parser (every command, its flags and its help)."""
    formatter = argparse.RawDescriptionHelpFormatter
    parser = _Parser(
        prog="crosswbc",
        description="Whole-body torque control of humanoids: Sentis's prioritized "
        "operational-space control, analytic and hierarchical-QP, compared in MuJoCo.",
        epilog=EXIT_CODES,
        formatter_class=formatter,
    )
    parser.add_argument("--version", action="version", version=f"crosswbc {_version()}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    verbose = _verbose_parent()
    _add_list_parser(sub)
    _add_show_parser(sub)
    _add_compare_parser(sub, formatter, verbose)
    _add_run_parser(sub, verbose)
    _add_bench_parser(sub)
    _add_sweep_parser(sub, formatter)
    return parser


def _verbose_parent() -> argparse.ArgumentParser:
    """The ``-v/--verbose`` flag the commands that run controllers share (a parent parser)."""
    verbose = argparse.ArgumentParser(add_help=False)
    verbose.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=0,
        help="log the controllers' events on stderr: relaxed, unsolved, rank-deficient or "
        "flagged levels and fallbacks, each when it begins and ends (-vv: every step of them)",
    )
    return verbose


def _add_list_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("list", help="robots, scenarios, controllers and QP solvers available")
    p.set_defaults(func=_cmd_list)


def _add_show_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("show", help="render a scenario's initial state (headless MuJoCo)")
    p.add_argument(
        "scenario", nargs="?", default="reach_gaze", help="name or FILE.toml (default reach_gaze)"
    )
    p.add_argument(
        "--out",
        default="initial.png",
        help="image file to write (.png, .jpg, ...; default ./initial.png)",
    )
    size = _int_range(16, 4096)
    p.add_argument("--width", type=size, default=640, help="pixels, 16–4096 (default 640)")
    p.add_argument("--height", type=size, default=480, help="pixels, 16–4096 (default 480)")
    p.set_defaults(func=_cmd_show)


def _add_compare_parser(
    sub: argparse._SubParsersAction,
    formatter: type[argparse.HelpFormatter],
    verbose: argparse.ArgumentParser,
) -> None:
    p = sub.add_parser(
        "compare",
        help="run controllers on a scenario and compare them",
        epilog=EXIT_CODES,
        formatter_class=formatter,
        parents=[verbose],
    )
    p.add_argument(
        "scenario", nargs="?", default="reach_gaze", help="name or FILE.toml (default reach_gaze)"
    )
    p.add_argument(
        "--controllers",
        default="analytic,hqp",
        help="comma-separated specs, each once: NAME[:HIERARCHY][:SOLVER], e.g. "
        "hqp:strict:quadprog or hqp:quadprog,hqp (crosswbc list; default analytic,hqp)",
    )
    p.add_argument(
        "--solver",
        default=None,
        help="QP backend of each hqp spec that names none (default hidaqp; crosswbc list "
        "names them)",
    )
    p.add_argument(
        "--mode",
        choices=["closed", "lockstep"],
        default="closed",
        help="closed: each controller drives its own run; lockstep: one drives (default closed)",
    )
    p.add_argument(
        "--reference", default=None, help="the driving controller in lockstep (default the first)"
    )
    p.add_argument(
        "--duration", type=_seconds, default=None, help="seconds (default: the scenario's)"
    )
    p.add_argument("--json", default=None, help="write the JSON summary to FILE.json too")
    p.add_argument(
        "--dump", default=None, help="write per-step arrays to FILE.npz (docs/outputs.md)"
    )
    p.add_argument("--out", default=None, help="report folder (default reports/<scenario>)")
    p.add_argument("--no-render", action="store_true", help="skip the keyframe renders")
    p.set_defaults(func=_cmd_compare)


def _add_run_parser(sub: argparse._SubParsersAction, verbose: argparse.ArgumentParser) -> None:
    p = sub.add_parser("run", help="run one controller on a scenario", parents=[verbose])
    p.add_argument("scenario", help="name or FILE.toml")
    p.add_argument(
        "--controller",
        default="analytic",
        help="controller spec NAME[:HIERARCHY][:SOLVER] (default analytic)",
    )
    p.add_argument(
        "--solver",
        default=None,
        help="QP backend of an hqp spec that names none (default hidaqp; crosswbc list names them)",
    )
    p.add_argument(
        "--duration", type=_seconds, default=None, help="seconds (default: the scenario's)"
    )
    p.add_argument("--video", default=None, help="write an MP4 (or GIF) of the run")
    p.add_argument(
        "--json",
        default=None,
        help="write how the run ended, its phases and contact switches to FILE.json",
    )
    p.add_argument("--viewer", action="store_true", help="interactive MuJoCo viewer")
    p.set_defaults(func=_cmd_run)


def _add_bench_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="per-step cost of the controllers and their peers")
    p.add_argument(
        "--robot", choices=["g1", "talos", "talos_full"], default="g1", help="(default g1)"
    )
    p.add_argument("--stack", choices=["standard"], default="standard", help="(default standard)")
    p.add_argument(
        "--steps",
        type=_int_range(1, 1_000_000),
        default=300,
        help="timed steps per configuration (default 300)",
    )
    p.add_argument(
        "--sections",
        default="standard,levels,robots,support,binding",
        help="comma-separated subset of standard, levels, robots, support, binding, backends "
        "(default all but backends: every QP backend on a pushed run, about a minute)",
    )
    p.add_argument("--json", default=None, help="write the rows to FILE.json")
    p.set_defaults(func=_cmd_bench)


# -- sweep -------------------------------------------------------------------------------------
SWEEP_EXIT_CODES = """exit codes:
  0    every run finished (falls and failed claims are results, in the rows)
  2    bad input: the sweep file, a generated scenario, a flag (one line on stderr)
  4    a run raised or its worker died (recorded in its row; the sweep went on)
  130  interrupted (Ctrl-C): the rows of the runs that finished are written"""
EXIT_RUN_FAILED = 4


def _cmd_sweep(args: argparse.Namespace) -> int:
    from .render import load_mujoco

    if args.workers is not None and args.scheduler is not None:
        raise CrossWBCError("--workers and --scheduler: give one (a scheduler has its workers)")
    load_mujoco()
    from .progress import Progress
    from .sweep import load_sweep, run_sweep

    sweep = load_sweep(args.file)
    specs = sweep.runs()  # every generated scenario validated before anything runs
    out = _output_dir(Path(args.out or Path("reports") / "sweeps" / sweep.name), "--out")
    progress = Progress(unit="run")
    try:
        result = run_sweep(
            sweep,
            specs=specs,
            out=out,
            workers=args.workers,
            scheduler=args.scheduler,
            resume=args.resume,
            progress=lambda k, n: progress(f"sweep {sweep.name}", k, n),
        )
    except OSError as err:
        raise _write_error("--out", err.filename or out, err) from None
    finally:
        progress.close()
    print(result.summary.read_text())
    print(
        f"{sweep.name}: {result.run} runs on {result.workers} workers in "
        f"{result.wall_time:.1f} s, {result.skipped} already on disk; "
        f"{len(result.failed)} did not finish"
    )
    print(f"report: {result.report}")
    if result.interrupted:
        print("crosswbc: interrupted; the rows of the finished runs are written", file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_RUN_FAILED if result.failed else 0


def _add_sweep_parser(
    sub: argparse._SubParsersAction, formatter: type[argparse.HelpFormatter]
) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a grid of scenario variants, controllers and backends on Dask",
        epilog=SWEEP_EXIT_CODES,
        formatter_class=formatter,
    )
    p.add_argument("file", help="FILE.toml, or a library sweep's name (docs/sweeps.md)")
    p.add_argument(
        "--workers",
        type=_int_range(1, 4096),
        default=None,
        help="worker processes of the local cluster (default: one per core)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        help="run on an existing cluster: its scheduler's address, tcp://host:port",
    )
    p.add_argument(
        "--out", default=None, help="folder of the rows and reports (default reports/sweeps/<name>)"
    )
    p.add_argument("--resume", action="store_true", help="skip the runs already in --out")
    p.set_defaults(func=_cmd_sweep)


def _to_stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    scenarios.environment.configure_environment()  # before numpy and MuJoCo load
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if getattr(args, "func", None) is None:
            parser.print_help()
            return 0
        from scenarios import compiled

        # A first run compiles the controllers' kernels before its first step: say so.
        with compiled.announce(_to_stderr), _verbose(getattr(args, "verbose", 0)):
            return int(args.func(args))
    except CrossWBCError as err:
        print(f"crosswbc: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("crosswbc: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
