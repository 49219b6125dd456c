"""Every library scenario proves what it claims: its ``[[expect.claims]]`` hold in closed-loop
runs of both controllers.

The default suite runs each scenario for its ``short_duration`` (the claims that fit in it are
checked; prefix-safe ones over what was run) and requires that the short form still checks
claims of its own, not only the implicit ones. The ``slow`` tests run the full durations and
require every claim to apply and hold. Both read the claims from the scenario files, so they
check whatever the files say after a change.

Solve-time claims (``kind = "solve_time"``) are left to ``crosswbc compare`` and
``crosswbc bench``: speed is measured by commands that print numbers on a quiet machine, not
by tests that a loaded CI runner would fail by chance.
"""

from __future__ import annotations

import pytest

from compare.claims import ClaimResult, evaluate_claims
from compare.harness import compare_runs
from scenarios.toml_reader import library_names, load_scenario

CONTROLLERS = ["analytic", "hqp"]


def _results(name: str, *, short: bool) -> list[ClaimResult]:
    scenario = load_scenario(name)
    if short:
        scenario = load_scenario(name, duration=scenario.expect.short_duration)
    runs = compare_runs(scenario, controllers=CONTROLLERS)
    return [r for r in evaluate_claims(runs, CONTROLLERS) if r.claim.kind != "solve_time"]


def _report(results: list[ClaimResult]) -> str:
    return "\n".join(
        f"{r.holds!s:5} {r.controller}: {r.claim.describe()} expected {r.claim.expected()}, "
        f"measured {r.measured} ({r.detail})"
        for r in results
    )


def test_every_library_scenario_declares_claims_and_a_short_form():
    for name in library_names():
        expect = load_scenario(name).expect
        assert expect.claims, name
        assert expect.short_duration is not None, name
        assert expect.short_duration <= expect.horizon, name
        for claim in expect.claims:
            assert set(claim.controllers) <= set(CONTROLLERS), (name, claim)


@pytest.mark.parametrize("name", library_names())
def test_short_form_shows_the_claims(name):
    results = _results(name, short=True)
    assert not [r for r in results if r.holds is False], _report(results)
    checked = [r for r in results if not r.implicit and r.holds is not None]
    assert checked, f"{name}: the short form checks none of its own claims\n" + _report(results)


@pytest.mark.slow
@pytest.mark.parametrize("name", library_names())
def test_full_length_run_holds_every_claim(name):
    results = _results(name, short=False)
    assert all(r.holds is True for r in results), _report(results)
