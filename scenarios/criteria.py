"""Criteria-based postures (dissertation §4.2): potentials whose gradient the posture descends.

The posture acceleration of a criterion ``V(q)`` is the damped gradient descent
``α_ref = −kv (q̇_p − ν ω_des)``, ``ω_des = −(kp/kv) ∇V`` (4.37–4.38).

The effort criterion (4.44) is ``V = Σᵢ wᵢ (τᵢ(q) / Γ_B,ᵢ)²`` with the boundary torques Γ_B
(the actuators' effort limits) and one of two torque models:

* ``"support"`` (the default): the torques the supports actually require against gravity,
  the least-norm τ with ``Sᵀτ + Jsᵀf = g(q)`` (the equation of motion 2.4 at rest, q̇ = q̈ =
  0). The set of such τ is one torque plus the internal-force torques, the null space of
  (S Ns)ᵀ; the least-norm one lies in the range of S Ns, where Sentis's support-consistent
  torques Γ = SNs-barᵀ(…) lie (2.40–2.45). Its gradient is taken along the motions the
  supports allow (see :meth:`EffortCriterion.gradient`).
* ``"gravity"``: ``τ = S g(q)`` as (4.45) writes it, gravity with the base held fixed, and
  its gradient with respect to the actuated joints through the analytic gravity Jacobian
  (4.49–4.52).

On G1 standing, S·g puts 1.25 N·m on each knee where the supports need −11.1 N·m (crouched:
2.7 against −26.1): S·g ignores that the feet, not the pelvis, carry the robot, so the
effort it minimizes is not the one the robot spends. Hence the default.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from .contacts import Contact
from .errors import InvalidInput
from .kinematics import Kinematics
from .robot import Robot

EFFORT_MODELS = ("support", "gravity")
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class EffortCriterion:
    """The effort potential (4.44) of one torque model and its gradient.

    It keeps its own pinocchio ``Data``: the derivative routines overwrite the velocities
    and accelerations that :class:`~scenarios.kinematics.Kinematics` reads drifts from.

    Args:
        robot: The robot.
        weights: ``w`` per actuated joint (unitless).
        model: ``"support"`` or ``"gravity"`` (module docstring).
        supports: The contacts carrying the robot (``"support"`` only; at least one).
    """

    def __init__(
        self,
        robot: Robot,
        weights: np.ndarray,
        *,
        model: str = "support",
        supports: Sequence[Contact] = (),
    ) -> None:
        if model not in EFFORT_MODELS:
            raise InvalidInput(f"effort model must be one of {EFFORT_MODELS}, got {model!r}")
        if model == "support" and not supports:
            raise InvalidInput(
                "the 'support' effort model needs the contacts that carry the robot "
                "(supports=...); use model='gravity' for S·g with the base held (4.45)"
            )
        self.robot = robot
        self.model = model
        self.weights = np.asarray(weights, float)
        self.limits = np.where(robot.effort_limit > 0, robot.effort_limit, 1.0)
        self.supports = tuple(c.bind(robot) for c in supports)
        self._fids = [robot.frame_id(c.frame) for c in self.supports]
        self._data = robot.pin_model.createData()

    # -- the model's torques ------------------------------------------------------------------
    def _support_jacobian(self, kin: Kinematics) -> np.ndarray:
        return np.vstack([c.jacobian(kin) for c in self.supports])

    def _kkt(self, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        """K = [[SᵀS, Jsᵀ], [Js, 0]] and the solution [λ; f] of K [λ; f] = [g; 0], the
        stationarity conditions of min ½‖τ‖² s.t. Sᵀτ + Jsᵀf = g (τ = S λ)."""
        nv, n = kin.model.nv, self.robot.n
        Js = self._support_jacobian(kin)
        m = Js.shape[0]
        K = np.zeros((nv + m, nv + m))
        K[nv - n : nv, nv - n : nv] = np.eye(n)
        K[:nv, nv:] = Js.T
        K[nv:, :nv] = Js
        return K, _solve(K, np.concatenate([kin.gravity, np.zeros(m)]))

    def torques(self, kin: Kinematics) -> np.ndarray:
        """τ(q) of the model (n, N·m) at the state of ``kin``."""
        n = self.robot.n
        if self.model == "gravity":
            return kin.gravity[kin.model.nv - n :].copy()
        nv = kin.model.nv
        return self._kkt(kin)[1][nv - n : nv]

    def potential(self, kin: Kinematics) -> float:
        """V = Σ wᵢ (τᵢ/Γ_B,ᵢ)² (4.44), unitless."""
        return float(np.sum(self.weights * (self.torques(kin) / self.limits) ** 2))

    # -- gradients ----------------------------------------------------------------------------
    def gradient(self, kin: Kinematics) -> np.ndarray:
        """∇V with respect to the actuated joints (n, 1/rad).

        ``"gravity"``: ∂V/∂q_a with the base held, 2 J_gᵀ diag(w/Γ_B²) g (4.49) with the
        analytic gravity Jacobian J_g (4.50–4.52, pinocchio's gravity derivatives).

        ``"support"``: the gradient along the support-consistent motions δq ∈ null(Js)
        (the only ones the controllers can make): the vector γ in the range of S Z, Z a basis
        of null(Js), with γᵀ S δq = ∇_q Vᵀ δq for every such δq, i.e.
        γ = ((S Z)⁺)ᵀ Zᵀ ∇_q V. The tangent gradient ∇_q V (:meth:`tangent_gradient`)
        includes the base, which the supports move with the joints."""
        n, nv = self.robot.n, kin.model.nv
        if self.model == "gravity":
            dg = pin.computeGeneralizedGravityDerivatives(kin.model, self._data, kin.q)
            g = kin.gravity[nv - n :]
            return 2.0 * dg[nv - n :, nv - n :].T @ (self.weights * g / self.limits**2)
        Z = self.consistent_directions(kin)
        SZ = Z[nv - n :, :]
        return np.linalg.lstsq(SZ.T, Z.T @ self.tangent_gradient(kin), rcond=None)[0]

    def consistent_directions(self, kin: Kinematics) -> np.ndarray:
        """An orthonormal basis Z (nv × (nv − rank Js)) of the motions the supports allow."""
        Js = self._support_jacobian(kin)
        _, s, Vt = np.linalg.svd(Js)
        rank = int(np.sum(s > 1e-10 * max(1.0, s[0])))
        return Vt[rank:].T

    def tangent_gradient(self, kin: Kinematics) -> np.ndarray:
        """∇_q V over all nv tangent directions (base included) of the ``"support"`` model.

        With K [λ; f] = [g; 0] (see :meth:`_kkt`), dK [λ; f] + K d[λ; f] = [dg; 0] and τ = S λ;
        the adjoint y = K⁻¹ [Sᵀ c; 0], c = 2 w τ / Γ_B², gives
        ∇V = (∂g/∂q)ᵀ y_λ − (∂(Js y_λ)/∂q)ᵀ f − (∂(Js λ)/∂q)ᵀ y_f,
        where ∂(Js u)/∂q is the frame-acceleration derivative at v = 0, a = u."""
        model, data = kin.model, self._data
        n, nv = self.robot.n, model.nv
        K, sol = self._kkt(kin)
        lam, f = sol[:nv], sol[nv:]
        tau = lam[nv - n :]
        c = np.zeros(K.shape[0])
        c[nv - n : nv] = 2.0 * self.weights * tau / self.limits**2
        y = _solve(K, c)  # K is symmetric: the adjoint system has the same matrix
        y_lam, y_f = y[:nv], y[nv:]
        dg = pin.computeGeneralizedGravityDerivatives(model, data, kin.q)
        grad = dg.T @ y_lam
        grad -= self._jacobian_derivative(kin, y_lam).T @ f
        grad -= self._jacobian_derivative(kin, lam).T @ y_f
        return grad

    def _jacobian_derivative(self, kin: Kinematics, u: np.ndarray) -> np.ndarray:
        """∂(Js(q) u)/∂q (rows of the supports × nv), LOCAL_WORLD_ALIGNED, tangent space.

        pinocchio's frame-acceleration derivative at v = 0, a = u gives the angular rows; its
        linear rows are those of the spatial acceleration, which lack ω × ∂p/∂qᵢ of the
        frame origin's (classical) velocity: column i gets (J_ω u) × J_v,i added."""
        model, data = kin.model, self._data
        pin.computeForwardKinematicsDerivatives(model, data, kin.q, np.zeros(model.nv), u)
        rows = []
        for contact, fid in zip(self.supports, self._fids, strict=True):
            D = pin.getFrameAccelerationDerivatives(model, data, fid, _LWA)[1].copy()
            J = kin.jacobian(fid)
            D[:3] += np.cross(J[3:] @ u, J[:3].T).T
            rows.append(D[: contact.dim])
        return np.vstack(rows)


def _solve(K: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """K x = rhs; least squares when K is singular (redundant support rows)."""
    try:
        return np.linalg.solve(K, rhs)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(K, rhs, rcond=None)[0]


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
