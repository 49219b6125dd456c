"""TSID benchmark in its own virtual environment (work in progress: reports a skip reason)."""

from __future__ import annotations

from pathlib import Path


def tsid_python() -> Path | None:
    """The TSID venv's interpreter, if configured (not implemented yet)."""
    return None


def setup_tsid_venv() -> Path | None:
    """Create the TSID venv (not implemented yet)."""
    return None


def run_tsid_benchmark(robot_name: str = "g1", steps: int = 2000) -> dict | str:
    """Time TSID on the standard stack, or say why it was skipped."""
    return "TSID benchmark not implemented yet"
