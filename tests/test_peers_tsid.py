"""The TSID benchmark peer: a skip reason without a venv, numbers with one."""

from __future__ import annotations

import math

import pytest

from compare.peers import tsid_bench
from compare.peers.tsid_bench import ENV_VAR, run_tsid_benchmark, tsid_python


def test_skip_reason_without_a_venv(monkeypatch, tmp_path):
    missing = tmp_path / "no-venv" / "bin" / "python"
    monkeypatch.setenv(ENV_VAR, str(missing))
    assert tsid_python() is None
    reason = run_tsid_benchmark("g1", steps=50)
    assert isinstance(reason, str)
    assert reason.startswith("TSID skipped") and ENV_VAR in reason

    monkeypatch.delenv(ENV_VAR)
    monkeypatch.setattr(tsid_bench, "DEFAULT_VENV", tmp_path / "absent")
    reason = run_tsid_benchmark("g1", steps=50)
    assert isinstance(reason, str) and "absent" in reason


def test_a_broken_interpreter_is_a_reason_not_a_crash(monkeypatch, tmp_path):
    fake = tmp_path / "python"
    fake.write_text("#!/bin/sh\necho 'ModuleNotFoundError: tsid' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setenv(ENV_VAR, str(fake))
    reason = run_tsid_benchmark("g1", steps=50)
    assert isinstance(reason, str) and "tsid" in reason


def test_the_script_does_not_import_crosswbc():
    text = tsid_bench.SCRIPT.read_text()
    for module in ("scenarios", "compare", "analytic", "hqp"):
        assert f"import {module}" not in text and f"from {module}" not in text


TSID_SKIP = (
    f"TSID is not set up here: set {ENV_VAR} to the python of a venv with TSID 1.7.1 "
    f"(or create the default one, {tsid_bench.DEFAULT_VENV}, with "
    "`python -c 'from compare.peers.tsid_bench import setup_tsid_venv; setup_tsid_venv()'`, "
    "a few minutes, needs PyPI)"
)


def test_tsid_benchmark_returns_timings():
    if tsid_python() is None:
        pytest.skip(TSID_SKIP)
    result = run_tsid_benchmark("g1", steps=50)
    assert isinstance(result, dict), result
    assert result["steps"] == 50 and result["failures"] == 0
    for key in ("median_us", "p90_us", "max_us"):
        assert math.isfinite(result[key]) and result[key] > 0
    assert result["median_us"] <= result["p90_us"] <= result["max_us"]
    assert result["com_error_end"] < result["com_error_start"]
