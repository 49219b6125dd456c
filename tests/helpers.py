"""Helpers shared by the tests (robots loaded once, random states, rounding bounds)."""

from __future__ import annotations

import functools

import numpy as np

import scenarios as sc
from scenarios import Robot, load_robot

ROBOTS = ("g1", "talos", "talos_full")
EPS = float(np.finfo(np.float64).eps)


def roundoff(kappa: float = 1.0, *, n: int = 1, c: float = 10.0) -> float:
    """Relative rounding bound ``c·n·κ·ε`` of a float64 result: a factorization, solve or
    product of size ``n`` has a backward error of order n·ε, which the condition number
    ``κ`` of the quantity compared turns into its forward error (Higham, *Accuracy and
    Stability of Numerical Algorithms*, 2nd ed., §1.6, ch. 10, 19); ``c`` is the safety
    factor. A tolerance follows from the problem this way, not from one machine's rounding:
    numba compiles for the host CPU and BLAS picks its kernels by CPU, so the same code
    rounds differently elsewhere."""
    return c * n * kappa * EPS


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


def limits(
    *,
    torsion: bool = True,
    support: bool = True,
    torque: bool = True,
    joint_position: bool = True,
    joint_velocity: bool = True,
) -> tuple:
    """The default constraint items (scenarios.default_constraints) with some switched off."""
    items = [sc.ContactLimits(torsion=torsion)]
    if torque:
        items.append(sc.TorqueLimits())
    if joint_position or joint_velocity:
        items.append(sc.JointBounds(position=joint_position, velocity=joint_velocity))
    if support:
        items.append(sc.SupportRegion())
    return tuple(items)
