"""Postures in the residual redundancy (dissertation chapter 4).

A posture is the lowest level of the hierarchy; it operates in the residual null space N*_t of
all tasks (4.3), i.e. through J*_{p|t} = S_p SNs-bar N*_t, with its pseudo-inverse inertia
Φ*_{p|t}⁺ = U_r Σ_r⁻¹ U_rᵀ over the controllable directions U_r (4.23, 4.31–4.32). Both kinds
are levels of :func:`analytic.prioritized.prioritized_torques`:

* task-based postures and pose imitation, ``V = ‖q_p − q_pose‖²`` (4.10, 4.16): the
  ``scenarios.PostureTask`` with its own goal policy (low gains give compliant postures, 4.4);
* criteria-based postures (4.25–4.33): gradient descent on a potential, here the effort
  criterion (4.44), the ``scenarios.EffortTask`` (its gradient and descent reference are in
  :mod:`scenarios.criteria`, shared with the QP controller).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from scenarios.errors import InvalidInput
from scenarios.kinematics import Kinematics
from scenarios.tasks import PostureTask

from .prioritized import LevelSpec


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
