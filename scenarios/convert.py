"""State conversions between pinocchio's and MuJoCo's free-flyer conventions.

pinocchio: ``q = [p (world, m); quat xyzw; joints]``, ``v = [v_lin (base frame, m/s);
ω (base frame, rad/s); q̇]``. MuJoCo: ``qpos = [p; quat wxyz; joints]``,
``qvel = [v_lin (world frame); ω (base frame); q̇]``.

With R the base orientation and T = blkdiag(R, I), ``qvel = T v``. Differentiating,
``qacc = T a + c`` with the Ṫ bias ``c[0:3] = R (ω × v_lin)`` (local ω and v_lin), zero
elsewhere. Generalized forces transform with T⁻ᵀ: ``M_mj = T⁻ᵀ M T⁻¹`` and
``h_mj = T⁻ᵀ h − M_mj c``.
"""

from __future__ import annotations

import numpy as np


def quat_xyzw_to_wxyz(quat: np.ndarray) -> np.ndarray:
    return np.array([quat[3], quat[0], quat[1], quat[2]])


def quat_wxyz_to_xyzw(quat: np.ndarray) -> np.ndarray:
    return np.array([quat[1], quat[2], quat[3], quat[0]])


def quat_to_matrix_xyzw(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion stored as ``[x, y, z, w]``."""
    x, y, z, w = quat / np.linalg.norm(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def pin_to_mj_state(q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(q, v)`` in pinocchio convention → ``(qpos, qvel)`` in MuJoCo convention."""
    qpos = np.concatenate([q[:3], quat_xyzw_to_wxyz(q[3:7]), q[7:]])
    R = quat_to_matrix_xyzw(q[3:7])
    qvel = np.array(v, dtype=float, copy=True)
    qvel[:3] = R @ v[:3]
    return qpos, qvel


def mj_to_pin_state(qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(qpos, qvel)`` in MuJoCo convention → ``(q, v)`` in pinocchio convention."""
    quat = quat_wxyz_to_xyzw(qpos[3:7])
    quat /= np.linalg.norm(quat)
    q = np.concatenate([qpos[:3], quat, qpos[7:]])
    R = quat_to_matrix_xyzw(quat)
    v = np.array(qvel, dtype=float, copy=True)
    v[:3] = R.T @ qvel[:3]
    return q, v


def tdot_bias(v: np.ndarray) -> np.ndarray:
    """Local-frame part of the Ṫ v term: ``ω × v_lin`` (m/s², base frame)."""
    return np.cross(v[3:6], v[:3])


def pin_to_mj_acceleration(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """pinocchio ``a = v̇`` → MuJoCo ``qacc``: ``qacc = T a + c``, ``c[0:3] = R (ω × v_lin)``."""
    R = quat_to_matrix_xyzw(q[3:7])
    qacc = np.array(a, dtype=float, copy=True)
    qacc[:3] = R @ (a[:3] + tdot_bias(v))
    return qacc


def mj_to_pin_acceleration(qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> np.ndarray:
    """MuJoCo ``qacc`` → pinocchio ``a``: ``a = T⁻¹ (qacc − c)``."""
    q, v = mj_to_pin_state(qpos, qvel)
    R = quat_to_matrix_xyzw(q[3:7])
    a = np.array(qacc, dtype=float, copy=True)
    a[:3] = R.T @ qacc[:3] - tdot_bias(v)
    return a


def pin_to_mj_force(q: np.ndarray, f: np.ndarray) -> np.ndarray:
    """A generalized force in pinocchio coordinates → MuJoCo's: ``f_mj = T⁻ᵀ f``."""
    R = quat_to_matrix_xyzw(q[3:7])
    out = np.array(f, dtype=float, copy=True)
    out[:3] = R @ f[:3]
    return out
