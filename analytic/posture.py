"""Postures in the residual redundancy (dissertation chapter 4).

A posture is the lowest level of the hierarchy; it operates in the residual null space N*_t of
all tasks (4.3), i.e. through J*_{p|t} = S_p SNs-bar N*_t, with its pseudo-inverse inertia
Φ*_{p|t}⁺ = U_r Σ_r⁻¹ U_rᵀ over the controllable directions U_r (4.23, 4.31–4.32). Both kinds
are levels of :func:`analytic.prioritized.prioritized_torques`:

* task-based postures and pose imitation, ``V = ‖q_p − q_pose‖²`` (4.10, 4.16): the
  ``scenarios.PostureTask`` with its own goal policy (low gains give compliant postures, 4.4),
  and pose switching (4.41–4.43), ``scenarios.SwitchingPostureTask`` (re-exported here);
* criteria-based postures (4.25–4.33): gradient descent on a potential, here the effort
  criterion (4.44), the ``scenarios.EffortTask`` (its gradient and descent reference are in
  :mod:`scenarios.criteria`, shared with the QP controller).
"""

from __future__ import annotations

from scenarios.tasks import SwitchingPostureTask

from .prioritized import LevelSpec

__all__ = ["SwitchingPostureTask", "posture_level"]  # the switching task is shared (scenarios)


def posture_level(name: str, priority: int, J, drift, a_ref) -> LevelSpec:
    """A posture as a level (4.25): J = S_p (joint selection, 4.16), a single task."""
    return LevelSpec(
        priority, (name,), J, drift, a_ref, rows=((name, J.shape[0]),), operational=False
    )
