"""Postures in the residual redundancy (dissertation chapter 4).

A posture is the lowest level of the hierarchy; it operates in the residual null space N*_t of
all tasks (4.3), i.e. through J*_{p|t} = S_p SNs-bar N*_t, with its pseudo-inverse inertia
Φ*_{p|t}⁺ = U_r Σ_r⁻¹ U_rᵀ over the controllable directions U_r (4.23, 4.31–4.32). Both kinds
are levels of :func:`analytic.prioritized.prioritized_torques`:

* task-based postures and pose imitation, ``V = ‖q_p − q_pose‖²`` (4.10, 4.16): the
  ``scenarios.PostureTask`` with its own goal policy (low gains give compliant postures, 4.4);
* criteria-based postures (4.25–4.33): gradient descent ``α_ref = −kv(q̇_p − ν ω_des)``,
  ``ω_des = −(kp/kv) ∇V`` (4.37–4.38); here the effort criterion (4.44) with the analytic
  gravity Jacobian ∂g/∂q (4.50–4.52, pinocchio's gravity derivatives).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

from scenarios.errors import InvalidInput
from scenarios.kinematics import Kinematics
from scenarios.tasks import EffortTask, PostureTask

from .prioritized import LevelSpec


def effort_potential(kin: Kinematics, weights: np.ndarray, limits: np.ndarray) -> float:
    """Effort potential V = Σ_i w_i g_i(q)² / Γ_B,i² (4.44), unitless.

    Args:
        kin: Kinematics at the current state (g(q) is read from it).
        weights: w_i per actuated joint.
        limits: Boundary torques Γ_B,i (N·m), the actuators' effort limits.
    """
    g = kin.gravity[kin.model.nv - len(weights) :]
    return float(np.sum(weights * (g / limits) ** 2))


def effort_gradient(kin: Kinematics, weights: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """∇V of (4.44) with respect to the actuated joints (n, 1/rad).

    Uses the analytic gravity Jacobian J_g = ∂g/∂q (4.50–4.52) from
    ``pinocchio.computeGeneralizedGravityDerivatives`` (tangent-space derivative): only its
    actuated rows/columns enter, ∇V = 2 J_gᵀ diag(w/Γ_B²) g.
    """
    model, data = kin.model, kin.data
    n = len(weights)
    dg = pin.computeGeneralizedGravityDerivatives(model, data, kin.q)
    g = kin.gravity[model.nv - n :]
    Jg = dg[model.nv - n :, model.nv - n :]
    return 2.0 * Jg.T @ (weights * g / limits**2)


def gradient_descent_reference(
    gradient: np.ndarray, velocity: np.ndarray, kp: float, kv: float, vmax: float | None
) -> np.ndarray:
    """α_ref = −kv (q̇_p − ν_v ω_des), ω_des = −(kp/kv)∇V, ν_v = min(1, ω_max/‖ω_des‖)
    (4.37–4.38), rad/s²."""
    if kv <= 0:
        return -kp * gradient
    w_des = -(kp / kv) * gradient
    if vmax is not None:
        norm = float(np.linalg.norm(w_des))
        if norm > vmax:
            w_des = w_des * (vmax / norm)
    return -kv * (velocity - w_des)


def effort_level_rows(
    kin: Kinematics, task: EffortTask
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(J, J̇v, α_ref) of the effort-minimization posture (4.25–4.33 with 4.44).

    J = S (all actuated joints, n × nv), drift 0, α_ref from :func:`gradient_descent_reference`
    with the task's ``kp`` (step gain), damping ``kv`` and ``vmax``. Boundary torques are the
    robot's effort limits; weights are ``task.joint_weights``.
    """
    robot = kin.robot
    n, nv = robot.n, kin.model.nv
    limits = np.where(robot.effort_limit > 0, robot.effort_limit, 1.0)
    grad = effort_gradient(kin, task.joint_weights, limits)
    J = np.zeros((n, nv))
    J[np.arange(n), nv - n + np.arange(n)] = 1.0
    gains = task.gains
    a_ref = gradient_descent_reference(grad, kin.v[nv - n :], gains.kp, gains.damping, gains.vmax)
    return J, np.zeros(n), a_ref


def posture_level(name: str, priority: int, J, drift, a_ref) -> LevelSpec:
    """A posture as a level (4.25): J = S_p (joint selection, 4.16), a single task."""
    return LevelSpec(priority, (name,), J, drift, a_ref, rows=((name, J.shape[0]),))


class SwitchingPostureTask(PostureTask):
    """Pose imitation with switching between reference poses (4.41–4.43).

    The potential is V_pose_i = ‖q − q_pose_i‖² (4.41, 4.42) for the pose selected at each
    evaluation by ``rule(kin) -> pose name`` (e.g. the upright pose while the hand target is
    high, the crouching pose below a threshold height). Poses are the robot's named poses
    (``robot.poses``) over the task's joints (rad).

    Args:
        name: Task name.
        poses: Names of the candidate poses (e.g. ``("stand", "crouch")``).
        rule: Chooses the active pose from the current kinematics.
        **kwargs: As :class:`scenarios.PostureTask` (joints, priority, gains...).
    """

    def __init__(
        self, name: str, *, poses: Sequence[str], rule: Callable[[Kinematics], str], **kwargs
    ) -> None:
        if not poses:
            raise InvalidInput(f"task {name}: needs at least one pose")
        self.poses = tuple(poses)
        self.rule = rule
        self.active_pose = self.poses[0]
        self._pose_vectors: dict[str, np.ndarray] = {}
        super().__init__(name, pose=self.poses[0], **kwargs)

    def bind(self, robot) -> None:
        super().bind(robot)
        self._pose_vectors = {p: robot.pose(p)[self.joint_indices] for p in self.poses}

    def evaluate(self, kin: Kinematics, t: float):
        choice = self.rule(kin)
        if choice not in self._pose_vectors:
            raise InvalidInput(
                f"task {self.name}: rule chose pose {choice!r}; candidates: {', '.join(self.poses)}"
            )
        self.active_pose = choice
        self._anchor = self._pose_vectors[choice]
        return super().evaluate(kin, t)
