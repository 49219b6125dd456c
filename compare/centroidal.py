"""Centroidal quantities of a run: the angular momentum and how much of the support the
commanded COG acceleration asks for (:mod:`scenarios.support`).

A COG task met by whirling the limbs shows in both: the centroidal angular momentum grows, and
the COG acceleration a controller commands asks the support for more than it gives at nominal
load (usage above 1: only angular momentum or a vertical acceleration reach it).
"""

from __future__ import annotations

import numpy as np

from scenarios.contacts import Contact
from scenarios.kinematics import Kinematics
from scenarios.support import SupportGeometry, support_usage

from .harness import Run

UNIT = "kg·m²/s"


def angular_momentum(run: Run) -> np.ndarray:
    """The run's centroidal angular momentum, steps × 3 (kg·m²/s, world axes)."""
    return np.asarray(run.angular_momentum, float).reshape(-1, 3)


def momentum_summary(run: Run) -> dict:
    """``max_norm`` of |L| over the run and when (``time_of_max``, s), ``max_abs`` per world
    axis, ``rms_norm``; ``unit``. None values for a run without steps."""
    L = angular_momentum(run)
    if not len(L):
        return {"max_norm": None, "time_of_max": None, "max_abs": None, "rms_norm": None}
    norm = np.linalg.norm(L, axis=1)
    k = int(np.argmax(norm))
    return {
        "max_norm": float(norm[k]),
        "time_of_max": float(run.t[k]),
        "max_abs": np.abs(L).max(axis=0).tolist(),
        "rms_norm": float(np.sqrt(np.mean(norm**2))),
        "unit": UNIT,
    }


def support_series(run: Run, controller: str) -> np.ndarray:
    """Per step of ``run``, :func:`scenarios.support.support_usage` of the COG acceleration
    ``J_com q̈ + J̇_com v`` that ``controller`` commanded, against the full soles (CoP scale
    1) of the contacts in force: steps × 2 (ZMP, friction; NaN where the stance gives no
    region)."""
    robot = run.robot
    kin = Kinematics(robot)
    qdd = run.tracks[controller].qdd
    bound = {c.frame: c.bind(robot) for c in run.scenario.contacts}
    geometries: dict[tuple[str, ...], SupportGeometry] = {}
    out = np.full((run.steps, 2), np.nan)
    for k in range(run.steps):
        contacts: list[Contact] = [bound[f] for f in run.in_contact[k]]
        key = tuple(c.frame for c in contacts)
        if key not in geometries:
            geometries[key] = SupportGeometry(contacts, scale=1.0, facets=_DISK)
        kin.update(run.q[k], run.v[k])
        region = geometries[key].region(kin)
        if region is not None:
            acc = kin.Jcom @ qdd[k] + kin.com_drift
            out[k] = support_usage(region, kin.com, acc)
    return out


# The friction usage is read against the cone, not a pyramid: many facets (cos(π/k) ≈ 1).
_DISK = 64


def support_summary(run: Run, controller: str) -> dict:
    """``max_zmp`` and ``max_friction`` of :func:`support_series` (None without a region)
    and ``beyond``: steps where either exceeds 1."""
    s = support_series(run, controller)

    def peak(x: np.ndarray) -> float | None:
        x = x[np.isfinite(x)]
        return float(x.max()) if x.size else None

    with np.errstate(invalid="ignore"):
        beyond = int(np.sum(np.nanmax(np.where(np.isfinite(s), s, -np.inf), axis=1) > 1.0))
    return {"max_zmp": peak(s[:, 0]), "max_friction": peak(s[:, 1]), "beyond": beyond}
