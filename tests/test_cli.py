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
