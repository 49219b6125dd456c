"""Centroidal tasks: the centre of mass (:class:`ComTask`), the centroidal angular momentum
(:class:`AngularMomentumTask`) and the balance pair :func:`balance_tasks`."""

from __future__ import annotations

import numpy as np

from ..errors import InvalidParameter
from ..goals import Bound, Target, Trajectory
from ..kinematics import Kinematics
from ..policies import Gains
from ..validation import AXES, check_axes
from .base import Task, TaskTerm

# The goal policies of a COG task (ComTask's ``law``).
COM_LAWS = ("feedforward", "pd")


class ComTask(Task):
    """Centre of mass position along ``axes``, world frame (m).

    Its goal policy (``law``) is either every task's, ``"feedforward"``: a_ref = ẍ_des +
    kp e + kv ė (3.45; saturated, eqs. 3.43–3.50), which tracks a moving x_des(t) without
    lag; or the dissertation's static balance law, ``"pd"``: a_ref = −kp (x − x_des(t)) −
    kv ẋ, (2.89) for the horizontal COG and (2.94) for its height, the same policy with
    ẋ_des = ẍ_des = 0. With ẍ = a_ref (2.90) the COG then obeys ẍ + kv ẋ + kp (x − x_des(t))
    = 0 (2.91): the same as the feed-forward law for a goal at rest, a second-order low-pass
    of a moving one.

    Args:
        axes: The controlled axes, a subset of "xyz" (rows in x, y, z order).
        target, trajectory, bound: CoM coordinates on those axes (m, world).
        law: ``"feedforward"`` or ``"pd"`` (above; a bound task has no goal to track).
        priority, gains, weight: As :class:`Task` (``kp`` default 100 s⁻²).
    """

    kind = "com"
    accepts_bound = True

    def __init__(
        self,
        name: str,
        *,
        axes: str = "xyz",
        priority: int = 1,
        gains: Gains | None = None,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
        bound: Bound | None = None,
        law: str = "feedforward",
    ) -> None:
        self.axes = check_axes(name, axes)
        if law not in COM_LAWS:
            raise InvalidParameter(f"task {name!r}", "law", "one of " + ", ".join(COM_LAWS), law)
        self.law = law
        self._rows = [AXES[a] for a in self.axes]
        super().__init__(
            name,
            priority=priority,
            gains=gains,
            target=target,
            trajectory=trajectory,
            weight=weight,
            bound=bound,
        )

    @property
    def dim(self) -> int:
        return len(self._rows)

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(self.axes)

    def _reference(self, error, velocity, v_ff, a_ff):
        if self.law == "pd":  # (2.89, 2.94): no feed-forward of the goal's motion
            v_ff = a_ff = np.zeros_like(a_ff)
        return super()._reference(error, velocity, v_ff, a_ff)

    def _coordinates(self, kin):
        r = self._rows
        if r[-1] - r[0] + 1 == len(r):  # contiguous axes ("xy", "z"...): views, no gather
            r = slice(r[0], r[-1] + 1)
        return kin.Jcom[r], kin.com_drift[r], kin.com[r].copy()


class AngularMomentumTask(Task):
    """Centroidal angular momentum ``k_G`` along ``axes`` (kg·m²/s, about the centre of mass,
    world axes): a momentum (velocity-level) task. Its rows are those of the centroidal
    momentum matrix, ``k_G = A_G,k v`` and ``k̇_G = A_G,k q̈ + Ȧ_G,k v`` (N·m; Orin, Goswami,
    Lee, Autonomous Robots 2013), and its policy is first-order: ``k̇_ref = k̇_des + kp (k_des −
    k_G)``, ``kp`` the damping rate (1/s). The goal is ``k_des = 0`` (momentum damping, as in
    the momentum-based balance of Lee and Goswami, Autonomous Robots 2012) unless a target
    says otherwise; a trajectory offsets it over time (its velocity is the feed-forward k̇_des).

    Paired with the COG it keeps a balance task from spinning the upper body for the last
    fraction of a COG acceleration the contacts cannot give (:func:`balance_tasks`).
    ``TaskTerm.x`` is ``k_G``, ``velocity`` is ``k_G`` too (``J v``) and ``error`` is
    ``k_des − k_G``.

    Args:
        axes: The controlled axes of ``k_G``, a subset of "xyz".
        gains: ``kp`` is the damping rate (1/s), default 10; ``kv`` is not used.
        target, trajectory: ``k_des`` on those axes (kg·m²/s, world axes); default 0.
        priority, weight: As :class:`Task`. ``bound`` is refused (no interval of momentum).
    """

    kind = "angular_momentum"

    def __init__(
        self,
        name: str,
        *,
        axes: str = "xyz",
        priority: int = 1,
        gains: Gains | None = None,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
        bound: Bound | None = None,
    ) -> None:
        self.axes = check_axes(name, axes)
        self._rows = [3 + AXES[a] for a in self.axes]
        super().__init__(
            name,
            priority=priority,
            gains=Gains(kp=10.0) if gains is None else gains,
            target=target,
            trajectory=trajectory,
            weight=weight,
            bound=bound,
        )

    @property
    def dim(self) -> int:
        return len(self._rows)

    def _coordinates(self, kin):
        Ag, drift, h = kin.centroidal()
        r = self._rows
        return Ag[r], drift[r], h[r].copy()

    def _anchor_from(self, kin: Kinematics) -> np.ndarray:
        if self.target is None:
            return np.zeros(self.dim)
        if self.target.absolute is not None:
            return self.target.values
        return self._coordinates(kin)[2] + self.target.values

    def evaluate(self, kin: Kinematics, t: float) -> TaskTerm:
        if self._anchor is None:
            self.start(kin)
        J, drift, k = self._coordinates(kin)
        offset, k_dot_des, _ = self._trajectory(t)
        k_des = self._desired(offset)
        error = k_des - k
        a_ref = k_dot_des + self.gains.kp * error
        return TaskTerm(self.name, J, drift, a_ref, error, k, k, k_des)


def balance_tasks(
    *,
    priority: int = 1,
    com_kp: float = 400.0,
    momentum_kp: float = 10.0,
    target: Target | None = None,
    trajectory: Trajectory | None = None,
    weight: float = 1.0,
    bound: Bound | None = None,
) -> list[Task]:
    """The recommended balance level: the COG (``ComTask`` on x, y and z: over the feet,
    eq. 2.88, at its height) and centroidal angular-momentum damping
    (:class:`AngularMomentumTask`), at one priority — the six rows of the centroidal
    dynamics, i.e. the total contact wrench.

    A COG acceleration beyond what the contacts allow (friction, CoP) can then neither be
    bought with more normal force (a vertical COM acceleration) nor by spinning the upper body:
    the level is blocked, and the robust hierarchy (:mod:`hqp.robust`) relaxes it instead of
    letting it take the posture. With ``axes="xy"`` alone, G1 on a μ = 0.08 floor flails
    (posture RMS 2–4 rad) in both hierarchies.

    Args:
        priority: The level's priority (both tasks).
        com_kp: The COG's stiffness (s⁻², ``kv = 2√kp``).
        momentum_kp: The angular-momentum damping rate (1/s).
        target, trajectory, bound, weight: The ``ComTask``'s (CoM x, y, z in m, world).

    Returns:
        ``[ComTask("balance"), AngularMomentumTask("momentum")]``.
    """
    return [
        ComTask(
            "balance",
            axes="xyz",
            priority=priority,
            gains=Gains(kp=com_kp),
            target=target,
            trajectory=trajectory,
            weight=weight,
            bound=bound,
        ),
        AngularMomentumTask("momentum", priority=priority, gains=Gains(kp=momentum_kp)),
    ]
