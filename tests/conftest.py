"""Shared fixtures (robots come from :mod:`tests.helpers`, loaded once per session)."""

from __future__ import annotations

import scenarios.environment

# The suite is a program like the CLI: headless GL and one BLAS thread, set before numpy and
# MuJoCo load (importing the library itself sets nothing).
scenarios.environment.configure_environment()

import pytest  # noqa: E402

from scenarios import Robot  # noqa: E402

from .helpers import ROBOTS, robot_named  # noqa: E402


@pytest.fixture(params=ROBOTS)
def any_robot(request: pytest.FixtureRequest) -> Robot:
    return robot_named(request.param)


@pytest.fixture
def g1() -> Robot:
    return robot_named("g1")
