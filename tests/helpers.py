"""Helpers shared by the tests (robots loaded once, random states)."""

from __future__ import annotations

import functools

import numpy as np

from scenarios import Robot, load_robot

ROBOTS = ("g1", "talos", "talos_full")


@functools.cache
def robot_named(name: str) -> Robot:
    return load_robot(name)


def random_state(robot: Robot, rng: np.random.Generator, *, speed: float = 1.0):
    """A random (q, v) in pinocchio convention: joints within limits, any base orientation,
    the base 2–4 m above the floor (no contact)."""
    lo, hi = robot.q_min, robot.q_max
    qj = lo + (hi - lo) * rng.uniform(0.05, 0.95, robot.n)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    q = np.concatenate([rng.uniform(-1, 1, 3) + [0.0, 0.0, 3.0], quat, qj])
    v = speed * rng.normal(size=robot.nv)
    return q, v
