"""Constraints as top-priority tasks (dissertation chapter 5).

* Joint limits (5.7–5.9, 5.31–5.33): each watched joint has an activation zone of width
  ``margin`` before its hard limit. When it enters the zone moving toward the limit (or lies
  beyond its lock position), it is locked at ``lock_offset`` from the hard limit by an
  attraction potential V = ‖q_c − q_lock‖² with the selection Jacobian (5.8, 5.33). A lock is
  released when the tasks below would move the joint back out of the zone (hysteresis: the
  controller checks the unlocked solution, see :class:`analytic.NullSpaceController`).
* Obstacles and self-collisions (5.10–5.13, 5.34–5.36): a 1D repulsion task along the distance
  vector, V = ‖d − d_safety‖², active while the distance is below the safety distance.

All constraint rows form level 0, above balance (p2), tasks (p3) and postures (p4) (5.6, 5.18).
Their policy is the velocity-saturated law (5.16–5.17).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from scenarios.errors import InvalidInput
from scenarios.kinematics import Kinematics
from scenarios.policies import Gains
from scenarios.tasks import JointLimitsTask, ObstacleTask, Task

from .prioritized import LevelSpec


def saturated_policy(
    error: np.ndarray, velocity: np.ndarray, kp: float, kv: float, vmax: float | None
) -> np.ndarray:
    """a_ref = −kv (ẋ − ν_v v_des), v_des = (kp/kv) e, ν_v = min(1, vmax/‖v_des‖) (5.16–5.17),
    where e = −∇V/2 is the error to the potential's minimum (task units)."""
    if kv <= 0:
        return kp * error
    v_des = (kp / kv) * error
    if vmax is not None:
        norm = float(np.linalg.norm(v_des))
        if norm > vmax:
            v_des = v_des * (vmax / norm)
    return -kv * (velocity - v_des)


@dataclass
class Lock:
    """A locked joint: actuated index, side (+1 upper limit, −1 lower) and lock position."""

    task: str
    joint: int
    name: str
    side: int
    position: float


@dataclass
class LockBook:
    """The hysteresis memory of joint locks across control steps."""

    locks: dict[tuple[str, int], Lock] = field(default_factory=dict)
    # Per watched task: (task, margin, q indices, v indices, lower, upper, upper zone start,
    # lower zone end) — constants of the robot and the task.
    _zones: dict[str, tuple] = field(default_factory=dict, repr=False)

    def clear(self) -> None:
        """Forget every lock."""
        self.locks.clear()

    def _zone_data(self, kin: Kinematics, task: JointLimitsTask) -> tuple:
        got = self._zones.get(task.name)
        if got is None or got[0] is not task or got[1] != task.margin:
            idx = task.joint_indices
            lo, hi = task.limits()
            nq_base = kin.model.nq - kin.robot.n
            nv_base = kin.model.nv - kin.robot.n
            zone = (hi - task.margin, lo + task.margin)
            got = (task, task.margin, nq_base + idx, nv_base + idx, lo, hi, *zone)
            self._zones[task.name] = got
        return got

    def update(self, kin: Kinematics, tasks: Sequence[JointLimitsTask]) -> None:
        """Activate locks of joints entering their zone (5.31): q within ``margin`` of a hard
        limit and moving toward it, or already past the lock position; drop locks of joints
        that left the zone or whose task is gone."""
        if self.locks:
            names = {t.name for t in tasks}
            for key in [k for k in self.locks if k[0] not in names]:
                del self.locks[key]
        for task in tasks:
            _, _, qi, vi, lo, hi, up_zone, lo_zone = self._zone_data(kin, task)
            q = kin.q[qi]
            # Vectorized zone test; only joints in their zone (rare) are visited in Python.
            in_up = q >= up_zone
            in_lo = q <= lo_zone
            mine = [key for key in self.locks if key[0] == task.name] if self.locks else ()
            if not (mine or in_up.any() or in_lo.any()):
                continue
            zone = in_up | in_lo
            if mine:
                pos = {int(j): k for k, j in enumerate(task.joint_indices)}
                for key in mine:
                    k = pos.get(key[1])
                    if k is not None and not zone[k]:
                        del self.locks[key]
            idx = task.joint_indices
            dq = kin.v[vi]
            for k in np.flatnonzero(zone):
                j = int(idx[k])
                key = (task.name, j)
                if key in self.locks:
                    continue
                up_lock, lo_lock = hi[k] - task.lock_offset, lo[k] + task.lock_offset
                name = kin.robot.joint_names[j]
                if in_up[k] and (dq[k] > 0 or q[k] >= up_lock):
                    self.locks[key] = Lock(task.name, j, name, +1, up_lock)
                elif in_lo[k] and (dq[k] < 0 or q[k] <= lo_lock):
                    self.locks[key] = Lock(task.name, j, name, -1, lo_lock)

    def release(self, keys: Sequence[tuple[str, int]]) -> None:
        """Unlock the given ``(task name, joint index)`` keys (hysteresis release, §5.1.2)."""
        for key in keys:
            self.locks.pop(key, None)


def lock_rows(
    kin: Kinematics, locks: Sequence[Lock], tasks: dict[str, JointLimitsTask]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """(J_constraint (5.33), drift 0, a_ref (5.16), names) of the locked joints."""
    nv, n = kin.model.nv, kin.robot.n
    nq_base = kin.model.nq - n
    J = np.zeros((len(locks), nv))
    a = np.zeros(len(locks))
    names = []
    for r, lock in enumerate(locks):
        J[r, nv - n + lock.joint] = 1.0  # (5.8)
        g = tasks[lock.task].gains
        e = np.array([lock.position - kin.q[nq_base + lock.joint]])
        a[r] = saturated_policy(
            e, kin.v[nv - n + lock.joint : nv - n + lock.joint + 1], g.kp, g.damping, g.vmax
        )[0]
        names.append(f"{lock.task}:{lock.name}")
    return J, np.zeros(len(locks)), a, names


def obstacle_rows(
    kin: Kinematics, tasks: Sequence[ObstacleTask], t: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """(J_constraint = nᵀ J_p (5.13), d̈ drift, a_ref (5.16), names) of the robot points
    closer to an obstacle than the safety distance (5.10–5.12)."""
    rows, drifts, refs, names = [], [], [], []
    for task in tasks:
        g = task.gains
        for prox in task.proximities(kin, t):
            if prox.distance >= task.safety:
                continue
            rows.append(prox.J)
            drifts.append(prox.drift)
            e = np.array([task.safety - prox.distance])
            refs.append(saturated_policy(e, np.array([prox.rate]), g.kp, g.damping, g.vmax)[0])
            names.append(f"{task.name}:{prox.frame}")
    if not rows:
        return np.zeros((0, kin.model.nv)), np.zeros(0), np.zeros(0), []
    return np.vstack(rows), np.array(drifts), np.array(refs), names


@dataclass(frozen=True)
class SelfCollisionPair:
    """Two robot links kept apart (5.34–5.36), each approximated by a sphere about a frame.

    Attributes:
        frame_a, frame_b: Frame names (sphere centres).
        radius_a, radius_b: Sphere radii (m).
        safety: Activation/safety distance between the sphere surfaces (m).
        gains: Repulsion policy gains (5.16–5.17).
    """

    frame_a: str
    frame_b: str
    radius_a: float = 0.05
    radius_b: float = 0.05
    safety: float = 0.05
    gains: Gains = field(default_factory=lambda: Gains(kp=400.0))

    def __post_init__(self) -> None:
        if self.safety <= 0 or self.radius_a < 0 or self.radius_b < 0:
            raise InvalidInput(
                f"self-collision pair {self.frame_a}/{self.frame_b}: need safety > 0 and radii >= 0"
            )

    @property
    def name(self) -> str:
        """``self:frame_a|frame_b``, the pair's name in reports."""
        return f"self:{self.frame_a}|{self.frame_b}"


def self_collision_rows(
    kin: Kinematics, pairs: Sequence[SelfCollisionPair]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """1D repulsion rows of the pairs closer than their safety distance (5.34–5.36).

    d = ‖p_a − p_b‖ − r_a − r_b along n = (p_a − p_b)/‖p_a − p_b‖ (5.35);
    J = nᵀ (J_a − J_b) (linear rows, LOCAL_WORLD_ALIGNED; 5.36);
    d̈ = J q̈ + nᵀ(ȧ_a − ȧ_b)|_{q̈=0} + ‖ṙ_⊥‖²/‖r‖ (m/s²).
    """
    robot = kin.robot
    rows, drifts, refs, names = [], [], [], []
    for pair in pairs:
        fa, fb = robot.frame_id(pair.frame_a), robot.frame_id(pair.frame_b)
        r = kin.placement(fa).translation - kin.placement(fb).translation
        dist = float(np.linalg.norm(r))
        d = dist - pair.radius_a - pair.radius_b
        if d >= pair.safety:
            continue
        n = r / dist if dist > 1e-9 else np.array([0.0, 0.0, 1.0])
        Jr = kin.jacobian(fa)[:3] - kin.jacobian(fb)[:3]
        rel_v = Jr @ kin.v
        perp = rel_v - n * float(n @ rel_v)
        drift = float(n @ (kin.drift(fa)[:3] - kin.drift(fb)[:3])) + float(perp @ perp) / max(
            dist, 1e-9
        )
        rows.append((n @ Jr)[None, :])
        drifts.append(drift)
        g = pair.gains
        e = np.array([pair.safety - d])
        refs.append(saturated_policy(e, np.array([float(n @ rel_v)]), g.kp, g.damping, g.vmax)[0])
        names.append(pair.name)
    if not rows:
        return np.zeros((0, kin.model.nv)), np.zeros(0), np.zeros(0), []
    return np.vstack(rows), np.array(drifts), np.array(refs), names


def constraint_level(
    kin: Kinematics,
    constraints: Sequence[Task],
    book: LockBook,
    t: float,
    *,
    include_locks: bool = True,
    self_collision: Sequence[SelfCollisionPair] = (),
) -> LevelSpec | None:
    """Level 0 of (5.6, 5.18): the active joint locks (5.31–5.33), obstacle repulsions
    (5.10–5.13) and self-collision repulsions (5.34–5.36) stacked as one macro constraint
    task, or None when nothing is active."""
    locks = list(book.locks.values()) if include_locks else []
    obstacles = [c for c in constraints if isinstance(c, ObstacleTask)]
    if not (locks or obstacles or self_collision):
        return None
    limit_tasks = {c.name: c for c in constraints if isinstance(c, JointLimitsTask)}
    Jl, dl, al, nl = lock_rows(kin, locks, limit_tasks)
    Jo, do, ao, no = obstacle_rows(kin, obstacles, t)
    Jc, dc, ac, nc = self_collision_rows(kin, self_collision)
    names = nl + no + nc
    if not names:
        return None
    J = np.vstack([Jl, Jo, Jc])
    tasks = tuple(dict.fromkeys(n.split(":", 1)[0] for n in names))  # "self" for pairs
    return LevelSpec(
        priority=0,
        tasks=tasks,
        J=J,
        drift=np.concatenate([dl, do, dc]),
        a_ref=np.concatenate([al, ao, ac]),
        active=tuple(names),
        rows=tuple((n, 1) for n in names),
        operational=False,  # constraints: judged by their rank (scenarios.feasibility)
    )
