"""The yaw rows of a sole's contact wrench cone against its definition: four corner forces."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

from scenarios.contacts import SurfaceContact, torsion_usage, yaw_rows
from scenarios.robot import Sole

SOLE = Sole("foot", x=(-0.05, 0.12), y=(-0.03, 0.025), z=-0.03)
MU = 0.4
CONTACT = SurfaceContact("foot", friction=MU, sole=SOLE)


def _skew(p):
    return np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])


def _corner_forces_exist(w, R) -> bool:
    """LP: corner forces in the square pyramids |f_x|, |f_y| ≤ μ f_z (sole frame) whose
    resultant, world-aligned at the frame origin, is ``w``."""
    P = SOLE.corners()
    A_eq = np.zeros((6, 12))
    for i in range(4):
        A_eq[:3, 3 * i : 3 * i + 3] = R
        A_eq[3:, 3 * i : 3 * i + 3] = R @ _skew(P[i])
    pyramid = np.array([[1, 0, -MU], [-1, 0, -MU], [0, 1, -MU], [0, -1, -MU], [0, 0, -1]])
    A_ub = np.kron(np.eye(4), pyramid)
    res = linprog(
        np.zeros(12), A_ub=A_ub, b_ub=np.zeros(20), A_eq=A_eq, b_eq=w, bounds=(None, None)
    )
    return res.status == 0


def _other_rows_hold(w, R) -> bool:
    """Friction and CoP rows (the rest of the cone), at the sole centre in the sole frame."""
    f = R.T @ w[:3]
    c = np.array([np.mean(SOLE.x), np.mean(SOLE.y), SOLE.z])
    tau = R.T @ w[3:] - np.cross(c, f)
    X, Y = np.ptp(SOLE.x) / 2, np.ptp(SOLE.y) / 2
    return bool(
        abs(f[0]) <= MU * f[2]
        and abs(f[1]) <= MU * f[2]
        and abs(tau[0]) <= Y * f[2]
        and abs(tau[1]) <= X * f[2]
    )


@pytest.mark.parametrize("seed", range(3))
def test_yaw_rows_are_the_corner_force_cone(seed):
    """On wrenches that pass the friction and CoP rows, the yaw rows hold exactly when corner
    forces exist (Caron et al. 2015), for a tilted sole off the frame origin; the torsion
    usage is ≤ 1 on the same wrenches."""
    rng = np.random.default_rng(seed)
    R = pin.rpy.rpyToMatrix(*rng.uniform(-0.4, 0.4, 3))
    G = yaw_rows(SOLE, R, MU)
    P = SOLE.corners()
    checked = {True: 0, False: 0}
    for _ in range(400):
        # Resultants of random corner forces, then a random yaw moment on top: both sides of
        # the yaw bounds are sampled.
        fz = rng.uniform(0.0, 100.0, 4)
        ft = rng.uniform(-MU, MU, (4, 2)) * fz[:, None]
        F = np.column_stack([ft, fz])
        w = np.concatenate([R @ F.sum(0), R @ sum(np.cross(P[i], F[i]) for i in range(4))])
        w[3:] += R[:, 2] * rng.normal(0.0, 2.0)
        if not _other_rows_hold(w, R):
            continue
        inside = bool(np.all(G @ w <= 1e-9 * (1 + np.abs(w).max())))
        margin = np.max(G @ w)
        if abs(margin) < 1e-6:  # on the boundary: the LP's tolerance decides
            continue
        assert inside == _corner_forces_exist(w, R), (margin, w)
        assert (torsion_usage(CONTACT, w, R) <= 1.0) == inside
        checked[inside] += 1
    assert checked[True] > 20 and checked[False] > 20
