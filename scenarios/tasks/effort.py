"""The effort criterion: a posture whose reference descends the effort potential
(:class:`EffortTask`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..contacts import Contact
from ..criteria import EffortCriterion, gradient_descent_reference
from ..errors import InvalidInput, InvalidParameter, UnknownJoint
from ..kinematics import Kinematics
from ..policies import Gains
from ..robot import Robot
from ..validation import check_positive, joint_unit_blocks
from .base import Task, TaskTerm


class EffortTask(Task):
    """Effort minimization posture criterion (eq. 4.44–4.52): descend the effort
    ``V = Σᵢ wᵢ (τᵢ(q) / Γ_B,ᵢ)²`` (eq. 4.44; Γ_B the torque limits, w the joint weights) in
    the controllable posture directions with gain ``kp``. The torques τ(q) are those the
    ``supports`` need against gravity (``model = "support"``, the default) or ``S g(q)``
    with the base held (``"gravity"``, eq. 4.45): :class:`scenarios.criteria.EffortCriterion`.

    Its term: ``J = S`` (all actuated joints), drift 0, ``a_ref`` the damped gradient descent
    (4.37–4.38, :func:`scenarios.criteria.gradient_descent_reference`) with the gains' ``kp``,
    damping and ``vmax``, then scaled into ``amax`` (4.55–4.56); ``error`` is the descent
    direction ``−∇V`` (1/rad), ``x`` and ``x_des`` the actuated joint positions (the
    criterion has no goal value).

    Args:
        weights: ``{joint: wᵢ}`` (dimensionless, > 0); joints left out weigh 1.
        model: ``"support"`` or ``"gravity"``, the torque model τ(q) above.
        supports: The contacts carrying the robot in the ``"support"`` model (at least
            one, checked at :meth:`bind`).
        gains: ``kp`` and ``kv`` of the damped descent (4.37–4.38: ``ω_des = −(kp/kv)∇V``,
            ``kv`` in s⁻¹), ``vmax`` the bound ω_max on ``‖ω_des‖`` (rad/s, 4.57) and
            ``amax`` the bound α_max on ``‖α_des‖`` (rad/s², 4.55–4.56): the posture's
            multi-saturation law, both norms over every actuated joint.
        priority, weight: As :class:`Task` (no target, trajectory or bound: a criterion).
    """

    kind = "effort"
    joint_space = True

    def __init__(
        self,
        name: str = "effort",
        *,
        weights: Mapping[str, float] | None = None,
        priority: int = 1,
        gains: Gains | None = None,
        weight: float = 1.0,
        model: str = "support",
        supports: Sequence[Contact] = (),
    ) -> None:
        owner = f"task {name!r}"
        weights = {} if weights is None else weights
        if not isinstance(weights, Mapping) or not all(isinstance(j, str) for j in weights):
            raise InvalidParameter(owner, "weights", "a table { joint = weight }", weights)
        self.weights = {j: check_positive(owner, f"weights.{j}", w) for j, w in weights.items()}
        self.model = model
        self.supports = tuple(supports)
        self._w = np.zeros(0)
        self._criterion: EffortCriterion | None = None
        self._blocks: tuple[int, ...] = ()
        super().__init__(name, priority=priority, gains=gains, weight=weight)

    def bind(self, robot: Robot) -> None:
        self._blocks = joint_unit_blocks(robot, np.arange(robot.n))
        self._w = np.ones(robot.n)
        for joint, value in self.weights.items():
            try:
                self._w[robot.joint_index(joint)] = value
            except UnknownJoint as err:
                raise err.at(f"weights.{joint}") from None
        super().bind(robot)
        self._criterion = EffortCriterion(robot, self._w, model=self.model, supports=self.supports)

    @property
    def criterion(self) -> EffortCriterion:
        """The bound criterion (torques, potential, gradients)."""
        if self._criterion is None:
            raise InvalidInput(f"task {self.name}: criterion unknown before bind(robot)")
        return self._criterion

    def potential(self, kin: Kinematics) -> float:
        """The effort potential V (4.44) at the state of ``kin`` (unitless)."""
        return self.criterion.potential(kin)

    @property
    def dim(self) -> int:
        if self._robot is None:
            raise InvalidInput(f"task {self.name}: dimension unknown before bind(robot)")
        return self._robot.n

    @property
    def unit_blocks(self) -> tuple[int, ...]:
        if self._robot is None:
            raise InvalidInput(f"task {self.name}: joints unknown before bind(robot)")
        return self._blocks

    def start(self, kin: Kinematics, t: float = 0.0) -> None:
        """Nothing to anchor: the criterion has no goal value."""

    def evaluate(self, kin: Kinematics, t: float) -> TaskTerm:
        robot = kin.robot
        n, nv = robot.n, kin.model.nv
        grad = self.criterion.gradient(kin)
        J = np.zeros((n, nv))
        J[np.arange(n), nv - n + np.arange(n)] = 1.0
        g = self.gains
        velocity = kin.v[nv - n :].copy()
        a_ref = gradient_descent_reference(grad, velocity, g.kp, g.damping, g.vmax)
        if g.amax is not None:  # (4.55)-(4.56): α_ref = ν_a α_des, ν_a = min(1, α_max/‖α_des‖)
            norm = float(np.linalg.norm(a_ref))
            if norm > g.amax:
                a_ref = a_ref * (g.amax / norm)
        q = kin.q[kin.model.nq - n :].copy()
        return TaskTerm(self.name, J, np.zeros(n), a_ref, -grad, velocity, q, q)

    @property
    def joint_weights(self) -> np.ndarray:
        """Effort weight per actuated joint (W's diagonal, unitless)."""
        return self._w
