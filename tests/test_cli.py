"""The command line: verbs, exit codes, and the README's main command."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from compare.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_version_and_list(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert "crosswbc" in capsys.readouterr().out
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert "g1" in out and "reach_gaze" in out
    # Which backends suit a control loop where constraints bind (issue 29 §2).
    fits = dict(line.strip().split(": ", 1) for line in out.splitlines() if "control loop" in line)
    loop = fits.get("for a control loop", "").split(", ")
    assert "hidaqp" in loop and "quadprog" in loop and "osqp" not in loop


def test_bad_input_exits_2_with_one_line(capsys):
    assert main(["show", "no_such_scenario"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "unknown scenario 'no_such_scenario'" in err and "reach_gaze" in err


def test_show_renders_png(tmp_path):
    out = tmp_path / "initial.png"
    assert (
        main(["show", "balance_sine", "--out", str(out), "--width", "320", "--height", "240"]) == 0
    )
    from PIL import Image

    image = Image.open(out)
    assert image.size == (320, 240)
    assert len(set(image.getdata())) > 50  # a picture, not a blank frame


def _readme_block(marker: str) -> str:
    text = (ROOT / "README.md").read_text()
    match = re.search(rf"<!-- {marker} -->\s*```sh\n(.*?)\n```", text, re.S)
    assert match, marker
    return match.group(1).strip()


def test_readme_main_command_runs(tmp_path):
    """The README's first command (minus the venv set-up) in this interpreter: the default
    comparison, shortened to 0.3 s of simulated time to keep the suite fast."""
    command = _readme_block("main-command").split("&&")[-1].strip()
    argv = shlex.split(command)
    assert Path(argv[0]).name == "crosswbc"
    assert argv[1:] == ["compare"]  # the main job is the default comparison
    run = subprocess.run(
        [sys.executable, "-m", "compare.cli", *argv[1:], "--duration", "0.3"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert (tmp_path / "reports" / "reach_gaze" / "report.html").is_file()
    assert "AGREE" in run.stdout


def test_ci_runs_the_readme_test_command():
    assert "README.md" in (ROOT / ".ci" / "run").read_text()
    assert "pytest" in _readme_block("test-command")


def test_readme_python_example_runs(capsys):
    text = (ROOT / "README.md").read_text()
    code = re.search(r"```python\n(.*?)\n```", text, re.S).group(1)
    exec(compile(code, "README.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("NullSpaceController") and out[1].startswith("HQPController")
    # Same torques from both controllers on this problem (no inequality active).
    assert out[0].split(" ", 1)[1] == out[1].split(" ", 1)[1]


def _code(argv) -> int:
    """main's exit code, argparse's SystemExit included."""
    try:
        return main(argv)
    except SystemExit as exit_:
        return int(exit_.code or 0)


def _bad_files(tmp_path):
    junk = tmp_path / "junk.toml"
    junk.write_bytes(bytes(range(256)))
    nope = tmp_path / "nope.toml"
    nope.write_text(
        'name = "x"\nduration = 1.0\nrobot = { urdf = "nope.urdf", base_link = "pelvis" }\n'
    )
    return junk, nope


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["compare", "reach_gaze", "--duration", "inf"], "--duration"),
        (["compare", "reach_gaze", "--duration", "nan"], "--duration"),
        (["compare", "reach_gaze", "--duration", "-1"], "--duration"),
        (["compare", "reach_gaze", "--duration", "0.0001"], "at least one control step"),
        (["compare", "reach_gaze", "--duration", "1e12"], "at most 250000"),
        (["compare", "reach_gaze", "--json", "/tmp"], "--json /tmp: is a directory"),
        (["compare", "reach_gaze", "--out", "/etc/hostname"], "not a directory"),
        (["compare", "reach_gaze", "--dump", "/tmp"], "--dump /tmp: is a directory"),
        (["compare", "reach_gaze", "--controllers", "hqp,hqp"], "listed twice"),
        (["compare", "reach_gaze", "--controllers", "hqp:nope"], "unknown variant of hqp"),
        (["compare", "reach_gaze", "--controllers", ","], "no controller named"),
        (["compare", "reach_gaze", "--mode", "open"], "invalid choice"),
        (["show", "reach_gaze", "--width", "0"], "--width"),
        (["show", "reach_gaze", "--width", "-5"], "--width"),
        (["show", "reach_gaze", "--width", "20000"], "--width"),
        (["show", "reach_gaze", "--height", "tall"], "--height"),
        (["show", "reach_gaze", "--out", "x.jpgx"], "--out x.jpgx"),
        (["bench", "--steps", "0"], "--steps"),
        (["bench", "--steps", "-3"], "--steps"),
        (["bench", "--sections", "fast"], "--sections"),
        (["run", "reach_gaze", "--video", "/tmp"], "--video /tmp"),
        # Flags that would be ignored: no controller takes the backend, no run has a driver.
        (["compare", "reach_gaze", "--controllers", "analytic", "--solver", "osqp"], "--solver"),
        (["run", "reach_gaze", "--solver", "gurobi"], "only hqp takes a QP backend"),
        (["compare", "reach_gaze", "--reference", "hqp"], "only --mode lockstep"),
    ],
)
def test_bad_flags_exit_2_with_one_line(capsys, argv, message):
    assert _code(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert message in err and "Traceback" not in err


def test_bad_scenario_files_exit_2_with_one_line(tmp_path, capsys):
    for path in _bad_files(tmp_path):
        assert _code(["compare", str(path)]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and str(path) in err, err


EXPECT_NAMES = """
name = "names"
duration = 0.02

[[contacts]]
frame = "left_ankle_roll_link"

[[tasks]]
name = "balance"
kind = "com"

[expect]
{expect}

[[expect.claims]]
kind = "task_error"
task = "balance"
stat = "rms"
max = 0.01
controllers = {claimed}
"""


@pytest.mark.parametrize(
    ("expect", "claimed", "key", "closest"),
    [
        ('fall = ["nope"]', '["analytic"]', "expect.fall", "valid controllers: analytic, hqp"),
        ('fall = ["analytc"]', '["analytic"]', "expect.fall", "closest: analytic"),
        ("fall = false", '["hqp:bogus"]', "expect.claims[0].controllers", "hqp:strict"),
        ("fall = false", '["analytic:strict"]', "expect.claims[0].controllers", "hqp:robust"),
    ],
)
def test_unknown_controllers_in_expect_exit_2_naming_file_and_key(
    tmp_path, capsys, expect, claimed, key, closest
):
    """A misspelt controller is never run: its declared fall would become an undeclared one
    (exit 4) and its claim would go unchecked."""
    path = tmp_path / "names.toml"
    path.write_text(EXPECT_NAMES.format(expect=expect, claimed=claimed))
    assert _code(["compare", str(path), "--controllers", "analytic", "--no-render"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert str(path) in err and f"key {key!r}" in err and closest in err, err


def test_expect_accepts_every_controller_and_variant(tmp_path):
    from compare.controllers import check_expect_names, controller_names
    from scenarios.toml_reader import load_scenario

    names = controller_names()
    assert {"analytic", "hqp", "hqp:strict", "hqp:robust", "placo"} <= set(names)
    path = tmp_path / "names.toml"
    listed = "[" + ", ".join(f'"{n}"' for n in names) + "]"
    path.write_text(EXPECT_NAMES.format(expect=f"fall = {listed}", claimed=listed))
    check_expect_names(load_scenario(path))


def test_help_states_defaults_and_exit_codes(capsys):
    for argv, words in (
        (["--help"], ["exit codes", "130"]),
        (["compare", "--help"], ["exit codes", "default analytic,hqp", "default reach_gaze"]),
        (["run", "--help"], ["default analytic"]),
        (["show", "--help"], ["default ./initial.png", "default 640"]),
    ):
        assert _code(argv) == 0
        out = " ".join(capsys.readouterr().out.split())
        for word in words:
            assert word in out, (argv, word)


def test_bogus_gl_backend_is_one_line_naming_the_working_ones(tmp_path):
    env = {**__import__("os").environ, "MUJOCO_GL": "bogus"}
    run = subprocess.run(
        [sys.executable, "-m", "compare.cli", "show", "--out", str(tmp_path / "a.png")],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 2
    err = run.stderr.strip()
    assert len(err.splitlines()) == 1 and "egl" in err and "osmesa" in err, err


def test_ctrl_c_stops_cleanly_keeps_the_steps_and_exits_130(tmp_path, monkeypatch, capsys):
    from scenarios.sim import Simulator

    step = Simulator.step
    calls = {"n": 0}

    def interrupted(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 8:
            raise KeyboardInterrupt
        return step(self, *args, **kwargs)

    monkeypatch.setattr(Simulator, "step", interrupted)
    out = tmp_path / "rep"
    argv = ["compare", "reach_gaze", "--duration", "0.1", "--out", str(out), "--no-render"]
    assert main(argv) == 130
    err = capsys.readouterr().err
    assert "Traceback" not in err and "interrupted" in err
    import json

    summary = json.loads((out / "summary.json").read_text())
    assert [r["end"] for r in summary["runs"]] == ["interrupted"]  # hqp's run never started
    assert summary["runs"][0]["steps"] == 7
    assert summary["controllers"]["hqp"]["note"].startswith("evaluated on analytic's states")
    assert (out / "report.html").is_file()


def test_every_run_a_controller_error_exits_4(tmp_path, monkeypatch, capsys):
    from analytic import NullSpaceController, NumericalFailure

    def broken(self, state, stack):
        raise NumericalFailure("Γ")

    monkeypatch.setattr(NullSpaceController, "compute", broken)
    argv = ["compare", "reach_gaze", "--controllers", "analytic", "--duration", "0.02"]
    assert main([*argv, "--out", str(tmp_path), "--no-render"]) == 4


def test_exit_code_precedence():
    from compare.outputs import exit_code

    def summary(ends, *, meant=False, claims=(), disagree=0):
        return {
            "runs": [
                {"driver": f"c{i}", "end": e, "fall_meant": meant} for i, e in enumerate(ends)
            ],
            "claims": [{"holds": h} for h in claims],
            "pairs": [{"disagree": disagree}],
        }

    assert exit_code(summary(["completed", "completed"])) == 0
    assert exit_code(summary(["completed", "completed"], disagree=3)) == 1
    assert exit_code(summary(["completed"], claims=[True, False], disagree=3)) == 3
    assert exit_code(summary(["fell", "completed"], claims=[False], disagree=3)) == 4
    assert exit_code(summary(["fell", "completed"], meant=True)) == 0
    assert exit_code(summary(["controller error", "controller error"])) == 4
    assert exit_code(summary(["controller error", "completed"])) == 0
    assert exit_code(summary(["interrupted"], claims=[False])) == 130


def test_progress_prints_lines_without_a_terminal():
    import io

    from compare.progress import Progress

    buf = io.StringIO()
    progress = Progress(buf, interval=0.0)
    for k in range(1, 51):
        progress("analytic", k, 50)
    progress.close()
    lines = buf.getvalue().splitlines()
    assert lines and "\r" not in buf.getvalue()
    assert lines[-1].startswith("analytic") and "100%" in lines[-1]
    quiet = io.StringIO()
    short = Progress(quiet)  # shorter than the interval: nothing printed
    for k in range(1, 11):
        short("hqp", k, 10)
    assert quiet.getvalue() == ""


@pytest.mark.parametrize(("fall", "code"), [("false", 4), ('["analytic"]', 0)])
def test_a_fall_the_scenario_does_not_declare_exits_4(tmp_path, monkeypatch, fall, code):
    import compare.harness

    from .test_scenarios import MINIMAL

    monkeypatch.setattr(compare.harness, "_tilt_deg", lambda q: 90.0)  # every step "falls"
    path = tmp_path / "s.toml"
    path.write_text(MINIMAL.replace("[[contacts]]", f"[expect]\nfall = {fall}\n\n[[contacts]]"))
    argv = ["compare", str(path), "--controllers", "analytic", "--duration", "0.01"]
    assert main([*argv, "--out", str(tmp_path / "r"), "--no-render"]) == code
