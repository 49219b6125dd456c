"""Shared fixtures (robots come from :mod:`tests.helpers`, loaded once per session)."""

from __future__ import annotations

import pytest

from scenarios import Robot

from .helpers import ROBOTS, robot_named


@pytest.fixture(params=ROBOTS)
def any_robot(request: pytest.FixtureRequest) -> Robot:
    return robot_named(request.param)


@pytest.fixture
def g1() -> Robot:
    return robot_named("g1")
