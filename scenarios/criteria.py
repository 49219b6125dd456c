"""Criteria-based postures (dissertation §4.2): potentials whose gradient the posture descends.

The posture acceleration of a criterion ``V(q)`` is the damped gradient descent
``α_ref = −kv (q̇_p − ν ω_des)``, ``ω_des = −(kp/kv) ∇V`` (4.37–4.38). The effort criterion
(4.44) is ``V = Σᵢ wᵢ (gᵢ / Γ_B,ᵢ)²`` with the actuated gravity torques ``g`` and the
boundary torques ``Γ_B`` (the actuators' effort limits); its gradient uses the analytic
gravity Jacobian ``∂g/∂q`` (4.50–4.52, pinocchio's gravity derivatives).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .kinematics import Kinematics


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
