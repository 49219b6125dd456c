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

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from scenarios.constraints import ConstraintSpec, JointLimitsTask, ObstacleTask
from scenarios.enforcement import Enforcement, enforcement_of
from scenarios.kinematics import Kinematics
from scenarios.limits import ContactLimits, JointBounds, SupportRegion, TorqueLimits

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


Rows = tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]  # J, drift, a_ref, row names


def lock_rows(kin: Kinematics, locks: Sequence[Lock], tasks: dict[str, JointLimitsTask]) -> Rows:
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


def distance_rows(kin: Kinematics, items: Sequence, t: float) -> Rows:
    """(J_constraint = nᵀ J (5.13, 5.36), d̈ drift, a_ref (5.16), names) of the distances
    closer than their item's safety distance (5.10–5.12, 5.34–5.35): the watched frames of
    obstacle items and the link pairs of self-collision items (``proximities(kin, t)``)."""
    rows, drifts, refs, names = [], [], [], []
    for item in items:
        g = item.gains
        for prox in item.proximities(kin, t):
            if prox.distance >= item.safety:
                continue
            rows.append(prox.J)
            drifts.append(prox.drift)
            e = np.array([item.safety - prox.distance])
            refs.append(saturated_policy(e, np.array([prox.rate]), g.kp, g.damping, g.vmax)[0])
            names.append(f"{item.name}:{prox.frame}")
    if not rows:
        return np.zeros((0, kin.model.nv)), np.zeros(0), np.zeros(0), []
    return np.vstack(rows), np.array(drifts), np.array(refs), names


@dataclass(frozen=True)
class Lowering:
    """How the analytic law enforces one constraint type: ``rows(kin, items, book, t,
    locks)`` gives its rows of the constraint level (``locks``: whether the joint locks take
    part, :meth:`analytic.NullSpaceController` tries without them before it releases any),
    and ``prepare(kin, items, book)`` updates what the type remembers between steps."""

    rows: Callable[[Kinematics, Sequence, LockBook, float, bool], Rows]
    prepare: Callable[[Kinematics, Sequence, LockBook], None] | None = None


def _lock_level_rows(kin, items, book, t, locks) -> Rows:
    if not (locks and book.locks):
        return np.zeros((0, kin.model.nv)), np.zeros(0), np.zeros(0), []
    return lock_rows(kin, list(book.locks.values()), {c.name: c for c in items})


def distance_level_rows(kin, items, book, t, locks) -> Rows:
    """The :class:`Lowering` rows of a distance constraint type (:func:`distance_rows`)."""
    return distance_rows(kin, items, t)


# The analytic law's registry, in the order of the constraint level's rows (a module that
# adds a type registers it with register()). A type it does not lower is declined with the
# reason (scenarios.enforcement).
LOWERINGS: dict[type, Lowering] = {
    JointLimitsTask: Lowering(
        _lock_level_rows, prepare=lambda kin, items, book: book.update(kin, items)
    ),
    ObstacleTask: Lowering(distance_level_rows),
}


def register(kind: type, lowering: Lowering) -> None:
    """Make ``lowering`` the analytic law's for the constraint type ``kind`` (its rows follow
    those of the types registered before it)."""
    LOWERINGS[kind] = lowering


_NO_INEQUALITIES = (
    "the analytic law has no inequalities: its contacts are equality constraints (eq. 2.24)"
)
DECLINED: dict[type, str] = {
    ContactLimits: _NO_INEQUALITIES + " and their forces follow from the torques",
    TorqueLimits: _NO_INEQUALITIES + "; its torques (eq. 3.30) are not bounded",
    JointBounds: "the analytic law keeps joints in range by locking them (a JointLimitsTask, §5.1)",
    SupportRegion: _NO_INEQUALITIES + "; a COG goal outside the support is tracked as asked",
}


def enforcement(constraints: Sequence[ConstraintSpec]) -> Enforcement:
    """Which of ``constraints`` the analytic law enforces, and why not the others."""
    return enforcement_of(constraints, LOWERINGS, DECLINED, controller="analytic")


def _by_type(constraints: Sequence[ConstraintSpec]) -> list[tuple[Lowering, list]]:
    """Every registered lowering with the stack's items of its type (possibly none), in the
    registry's order."""
    found: dict[type, list] = {k: [] for k in LOWERINGS}
    for c in constraints:
        if type(c) in found:
            found[type(c)].append(c)
    return [(LOWERINGS[k], items) for k, items in found.items()]


def prepare_constraints(
    kin: Kinematics, constraints: Sequence[ConstraintSpec], book: LockBook
) -> None:
    """Update what the constraint types remember between steps (the joint locks, 5.31–5.33;
    a type without items forgets: the locks of a task that is gone are dropped)."""
    for lowering, items in _by_type(constraints):
        if lowering.prepare is not None:
            lowering.prepare(kin, items, book)


def constraint_level(
    kin: Kinematics,
    constraints: Sequence[ConstraintSpec],
    book: LockBook,
    t: float,
    *,
    include_locks: bool = True,
) -> LevelSpec | None:
    """Level 0 of (5.6, 5.18): the rows of every constraint item the law enforces (active
    joint locks 5.31–5.33, obstacle repulsions 5.10–5.13, self-collision repulsions
    5.34–5.36) stacked as one macro constraint task, or None when nothing is active."""
    parts = [
        lw.rows(kin, items, book, t, include_locks) for lw, items in _by_type(constraints) if items
    ]
    names = [n for part in parts for n in part[3]]
    if not names:
        return None
    tasks = tuple(dict.fromkeys(n.split(":", 1)[0] for n in names))
    return LevelSpec(
        priority=0,
        tasks=tasks,
        J=np.vstack([part[0] for part in parts]),
        drift=np.concatenate([part[1] for part in parts]),
        a_ref=np.concatenate([part[2] for part in parts]),
        active=tuple(names),
        rows=tuple((n, 1) for n in names),
        operational=False,  # constraints: judged by their rank (scenarios.feasibility)
    )
