"""docs/loop.md: the user's own control loops, run as they are written there, and what they
print checked against what the page says."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def example(name: str, file: str = "docs/loop.md") -> str:
    """The Python block after ``<!-- example: NAME -->`` in ``file``."""
    text = (ROOT / file).read_text()
    match = re.search(rf"<!-- example: {re.escape(name)} -->\s*```python\n(.*?)\n```", text, re.S)
    assert match, f"{file}: no example {name!r}"
    return match.group(1)


def run(name: str, capsys, file: str = "docs/loop.md") -> str:
    exec(compile(example(name, file), f"{file}:{name}", "exec"), {"__name__": f"example_{name}"})
    return capsys.readouterr().out


def number(pattern: str, out: str) -> float:
    match = re.search(pattern, out)
    assert match, (pattern, out)
    return float(match.group(1))


def test_the_reach_follows_its_moving_goal(capsys):
    out = run("reach", capsys)
    assert number(r"the goal moved (\d+) mm", out) == pytest.approx(100.0, abs=1.0)  # t advances
    assert number(r"rms ([\d.]+) mm", out) < 10.0  # the hand follows it
    assert number(r"base at ([\d.]+) m", out) > 0.7  # standing


def test_the_foot_lifts_after_the_weight_shift(capsys):
    out = run("foot-lift", capsys)
    assert number(r"right foot at z = (\d+) mm", out) == pytest.approx(85.0, abs=5.0)
    carried, weight, commanded = (
        float(x) for x in re.search(r"carries (\d+) N of (\d+) N \(commanded (\d+) N", out).groups()
    )
    assert carried == pytest.approx(weight, rel=0.02) and commanded == pytest.approx(
        weight, rel=0.02
    )
    assert number(r"right sole (-?\d+) N", out) == 0.0


def test_the_scenario_loop_follows_its_phases(capsys):
    out = run("scenario", capsys)
    assert "hand_hold" in out and "right_hand" not in out.splitlines()[0]  # the 0.45 s phase
    assert "right_elbow_joint" in out  # the elbow is locked (fig. 5.4)


def test_the_readme_loop_runs(capsys):
    out = run("readme-loop", capsys, file="README.md")
    assert number(r"swung (\d+) mm", out) > 50.0  # t advances: the goal moves ±5 cm
    assert number(r"within ([\d.]+) mm", out) < 3.0  # and the hand follows it
