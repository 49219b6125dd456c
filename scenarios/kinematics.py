"""Per-step rigid-body quantities at one state, computed once and shared by all tasks.

Frames and units: Jacobians and drifts are ``[linear; angular]`` in LOCAL_WORLD_ALIGNED at the
frame origin (m/s, rad/s per unit of ``v``); drifts ``J̇ v`` are *classical* accelerations with
``q̈ = 0`` (m/s², rad/s²). ``M`` includes rotor armature; ``h`` is Coriolis + gravity (N, N·m),
all in pinocchio's free-flyer convention.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .errors import ShapeError
from .robot import Robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Kinematics:
    """pinocchio ``Data`` kept alive across steps plus per-step caches.

    Call :meth:`update` with a new state; every accessor then reads that state.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model = robot.pin_model
        self.data = self.model.createData()
        self._zero = np.zeros(self.model.nv)
        self.q = pin.neutral(self.model)
        self.v = np.zeros(self.model.nv)
        self.M = np.zeros((self.model.nv, self.model.nv))
        self.h = np.zeros(self.model.nv)
        self._jac: dict[int, np.ndarray] = {}
        self._drift: dict[int, np.ndarray] = {}
        self._gravity: np.ndarray | None = None
        self._centroidal: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        # Flat indices of the strict lower triangle of M and of their mirrors: crba fills the
        # upper triangle only, and copying it through cached indices costs ~1 µs (np.triu ~12).
        low_i, low_j = np.tril_indices(self.model.nv, -1)
        self._lower = low_i * self.model.nv + low_j
        self._upper = low_j * self.model.nv + low_i

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Compute M, h, CoM, joint Jacobians and frame placements at ``(q, v)``."""
        model, data = self.model, self.data
        if q.shape != (model.nq,):
            raise ShapeError("q", (model.nq,), q.shape)
        if v.shape != (model.nv,):
            raise ShapeError("v", (model.nv,), v.shape)
        self.q = np.array(q, dtype=float)
        self.v = np.array(v, dtype=float)
        M = np.array(pin.crba(model, data, self.q))  # a new array each step
        flat = M.ravel()
        flat[self._lower] = flat[self._upper]
        self.M = M
        self.h = pin.nonLinearEffects(model, data, self.q, self.v).copy()
        # Second-order kinematics with q̈ = 0: data.a holds the drift accelerations.
        pin.centerOfMass(model, data, self.q, self.v, self._zero)
        pin.computeJointJacobians(model, data)
        pin.updateFramePlacements(model, data)
        self.Jcom = pin.jacobianCenterOfMass(model, data, False).copy()
        self._jac.clear()
        self._drift.clear()
        self._gravity = None
        self._centroidal = None

    # -- CoM ----------------------------------------------------------------------------------
    @property
    def com(self) -> np.ndarray:
        """CoM position (m, world)."""
        return self.data.com[0]

    @property
    def com_velocity(self) -> np.ndarray:
        """Centre-of-mass velocity (world, m/s) at the last :meth:`update`."""
        return self.data.vcom[0]

    @property
    def com_drift(self) -> np.ndarray:
        """J̇_com v (m/s², world)."""
        return self.data.acom[0]

    # -- frames -------------------------------------------------------------------------------
    def placement(self, frame_id: int) -> pin.SE3:
        """World placement of the frame ``frame_id`` (pinocchio ``SE3``, m)."""
        return self.data.oMf[frame_id]

    def jacobian(self, frame_id: int) -> np.ndarray:
        """6×nv frame Jacobian, ``[linear; angular]`` LOCAL_WORLD_ALIGNED (read-only cache)."""
        J = self._jac.get(frame_id)
        if J is None:
            J = pin.getFrameJacobian(self.model, self.data, frame_id, _LWA)
            self._jac[frame_id] = J
        return J

    def drift(self, frame_id: int) -> np.ndarray:
        """J̇ v of a frame: ``[classical linear; angular]`` acceleration at q̈ = 0."""
        a = self._drift.get(frame_id)
        if a is None:
            a = pin.getFrameClassicalAcceleration(self.model, self.data, frame_id, _LWA).vector
            self._drift[frame_id] = a
        return a

    def velocity(self, frame_id: int) -> np.ndarray:
        """Frame twist ``[linear; angular]`` (LOCAL_WORLD_ALIGNED)."""
        return pin.getFrameVelocity(self.model, self.data, frame_id, _LWA).vector

    # -- generalized forces -------------------------------------------------------------------
    @property
    def gravity(self) -> np.ndarray:
        """Generalized gravity g(q) (N, N·m)."""
        if self._gravity is None:
            self._gravity = pin.computeGeneralizedGravity(self.model, self.data, self.q).copy()
        return self._gravity

    # -- centroidal momentum ------------------------------------------------------------------
    def centroidal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A_G, Ȧ_G v, h_G)``: the centroidal momentum matrix (6 × nv), its drift (6) and
        the momentum ``h_G = A_G v`` (6), ``[linear (kg·m/s); angular (kg·m²/s)]`` about the
        centre of mass, world axes (Orin, Goswami, Lee, "Centroidal dynamics of a humanoid
        robot", Autonomous Robots 2013; pinocchio's ``ccrba`` and
        ``computeCentroidalMomentumTimeVariation`` at q̈ = 0). Computed on first use: the time
        variation reads the second-order kinematics :meth:`update` left in ``data`` (its
        velocities and accelerations at q̈ = 0, which neither ``ccrba`` nor any accessor here
        writes), without another pass over the tree."""
        if self._centroidal is None:
            model, data = self.model, self.data
            Ag = pin.ccrba(model, data, self.q, self.v).copy()
            hg = data.hg.vector.copy()
            pin.computeCentroidalMomentumTimeVariation(model, data)
            self._centroidal = (Ag, data.dhg.vector.copy(), hg)
        return self._centroidal
