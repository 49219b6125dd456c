"""Balance: static COG control (2.88–2.91, 2.94) and dynamic balance via the ZMP (3.51–3.54,
3.60–3.67).

Static balance controls the COG with a ``scenarios.ComTask`` at the balance priority (axes
"xy" for the horizontal COG, "xyz" with its height, 2.92–2.93): J_cogH = (1/M) Σ m_i J_cogH,i
(2.88) is pinocchio's CoM Jacobian rows x, y. The task's ``law`` chooses its reference:
by default the feed-forward PD of every task, a_ref = ẍ_des + kp e + kv ė (3.45), which
tracks a moving x_des(t) without lag; ``law="pd"`` is the dissertation's law (2.89, 2.94),
a_ref = −kp (x − x_des(t)) − kv ẋ, which gives ẍ + kv ẋ + kp (x − x_des) = 0 (2.90–2.91):
the same for a goal at rest, a lagging low-pass of a moving one. Dynamic balance replaces the
reference with the ZMP law below. World frame, z up, metres, m/s², N.
"""

from __future__ import annotations

import numpy as np

from scenarios.kinematics import Kinematics
from scenarios.tasks import ComTask, TaskTerm


def zmp_from_com(
    com: np.ndarray,
    com_acceleration: np.ndarray,
    mass: float,
    normal_force: float,
    ground_height: float = 0.0,
) -> np.ndarray:
    """Horizontal ZMP from the COG motion (3.52, 3.63)::

        x_zmpH = x_cogH − M ẍ_cogH (x_cogz − x_zmpz) / f_rz

    Args:
        com: COG position (3, m, world).
        com_acceleration: COG acceleration (3 or 2; only x, y are used; m/s²).
        mass: Total mass M (kg).
        normal_force: Vertical component of the total reaction force f_rz (N, > 0).
        ground_height: x_zmpz, the height of the ground (m).

    Returns:
        (2,) ZMP x, y (m).
    """
    if normal_force <= 0:
        raise ValueError("the ZMP needs a positive vertical reaction force f_rz")
    height = float(com[2]) - ground_height
    return (
        np.asarray(com[:2], float) - mass * np.asarray(com_acceleration[:2]) * height / normal_force
    )


def zmp_reference_acceleration(
    com: np.ndarray,
    zmp_desired: np.ndarray,
    mass: float,
    normal_force: float,
    ground_height: float = 0.0,
) -> np.ndarray:
    """COG horizontal reference that places the ZMP at ``zmp_desired`` (3.51, 3.64, 3.67)::

        a_ref_cogH = f_rz / (M (x_cogz − x_zmpz)) · (x_cogH − x_zmpH_des)

    Commanding ẍ_cogH = a_ref (3.53) yields x_zmpH = x_zmpH_des (3.54).

    Args:
        com: COG position (3, m).
        zmp_desired: Desired ZMP (2, m), inside the support polygon.
        mass: M (kg).
        normal_force: f_rz (N); M·g for a robot not accelerating vertically.
        ground_height: x_zmpz (m).

    Returns:
        (2,) reference COG acceleration (m/s²).
    """
    height = float(com[2]) - ground_height
    if height <= 0:
        raise ValueError("the COG must be above the ground for the ZMP law")
    return normal_force / (mass * height) * (np.asarray(com[:2], float) - np.asarray(zmp_desired))


def support_normal_force(wrenches: dict[str, np.ndarray]) -> float:
    """f_rz: sum of the vertical components of the contact forces on the robot (N)."""
    return float(sum(w[2] for w in wrenches.values()))


class ZmpBalanceTask(ComTask):
    """Dynamic balance task: the horizontal COG with the ZMP reference (3.65–3.67).

    a_ref = f_rz / (M (x_cogz − x_zmpz)) · (x_cogH − x_zmpH_des), with f_rz = M·|g| (no
    vertical COG acceleration assumed, 3.60). Put it at the balance priority; the prioritized
    law then gives ẍ_cogH = a_ref (3.66) and the ZMP (3.63) sits at ``zmp`` (3.54).

    Args:
        name: Task name.
        zmp: Desired ZMP (x, y) in the world (m), inside the support polygon.
        ground_height: Height of the ground x_zmpz (m).
        **kwargs: As :class:`scenarios.ComTask` (priority, ...); axes are fixed to "xy".
    """

    kind = "zmp"

    def __init__(
        self, name: str, *, zmp: tuple[float, float], ground_height: float = 0.0, **kwargs
    ):
        kwargs.pop("axes", None)
        self.zmp = np.asarray(zmp, float)
        self.ground_height = float(ground_height)
        super().__init__(name, axes="xy", **kwargs)

    def evaluate(self, kin: Kinematics, t: float) -> TaskTerm:
        term = super().evaluate(kin, t)
        mass = float(sum(inertia.mass for inertia in kin.model.inertias))
        normal_force = mass * float(np.linalg.norm(kin.model.gravity.linear))
        a_ref = zmp_reference_acceleration(
            kin.com, self.zmp, mass, normal_force, self.ground_height
        )
        return TaskTerm(
            term.name,
            term.J,
            term.drift,
            a_ref,
            self.zmp - kin.com[:2],
            term.velocity,
            term.x,
            self.zmp.copy(),
        )
