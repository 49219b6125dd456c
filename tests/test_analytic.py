"""Analytic controller (Sentis): support-consistent dynamics, linearity, priority, identities.

Random states (joints within limits, any base orientation) with double support (both soles),
single support (one sole) and free flight; contacts are constraints regardless of geometry.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg as sla

import scenarios as sc
from analytic import (
    LevelSpec,
    NullSpaceController,
    NumericalFailure,
    StackMismatch,
    free_floating_inertia,
    free_floating_inverse,
    prioritized_torques,
)
from scenarios.command import LevelStatus
from scenarios.criteria import EffortCriterion
from scenarios.errors import CrossWBCError, InvalidInput

from .helpers import random_state, robot_named, roundoff

ROBOTS = ("g1", "talos")
SUPPORTS = ("double", "single", "free")
N_STATES = 20
HAND = {"g1": "right_rubber_hand", "talos": "gripper_right_base_link"}
TORSO = {"g1": "torso_link", "talos": "torso_2_link"}


def _contacts(robot, support):
    soles = list(robot.soles)
    if support == "double":
        return [sc.SurfaceContact(f) for f in soles]
    if support == "single":
        return [sc.SurfaceContact(soles[0])]
    return []


def _stack(robot, support, *, com_axes="xy", extra=()):
    hand = HAND[robot.name] if HAND[robot.name] in robot.frame_names else None
    tasks = [sc.ComTask("com", axes=com_axes, priority=1)]
    if hand is not None:
        tasks.append(
            sc.PositionTask(
                "hand", frame=hand, priority=2, target=sc.Target(relative=(0.1, 0.0, 0.05))
            )
        )
    tasks += [
        sc.OrientationTask("torso", frame=TORSO[robot.name], priority=3),
        sc.PostureTask("posture", priority=4, pose="stand"),
        *extra,
    ]
    return sc.Stack(robot, tasks, _contacts(robot, support))


def _kkt_forward(kin, Js, drift, tau):
    """Independent constrained forward dynamics: [[A, Jsᵀ],[Js, 0]] [q̈; −f] = [Sᵀτ − h; −J̇s v]
    with the classical contact drift (not pinocchio's constraintDynamics, which uses spatial
    accelerations)."""
    nv, ms = kin.M.shape[0], Js.shape[0]
    rhs = -kin.h.copy()
    rhs[nv - len(tau) :] += tau
    if ms == 0:
        return np.linalg.solve(kin.M, rhs), np.zeros(0)
    K = np.block([[kin.M, Js.T], [Js, np.zeros((ms, ms))]])
    sol = np.linalg.lstsq(K, np.concatenate([rhs, -drift]), rcond=None)[0]
    return sol[:nv], -sol[nv:]


def _mx(x) -> float:
    """max |x| (0 for empty arrays)."""
    return float(np.abs(x).max()) if np.size(x) else 0.0


def _support_residual_bound(kin, Js, qdd, drift) -> float:
    """Js q̈ + J̇s v = 0 holds to the rounding of the support projection, whose inverse is
    Λs = (Js A⁻¹ Jsᵀ)⁻¹: κ(Λs⁻¹)·ε relative to the size of the terms, ‖Js‖‖q̈‖ + ‖J̇s v‖."""
    if not Js.shape[0]:
        return 0.0
    kappa = np.linalg.cond(Js @ np.linalg.solve(kin.M, Js.T))
    size = np.linalg.norm(Js, 2) * np.linalg.norm(qdd) + np.linalg.norm(drift)
    return roundoff(kappa, n=Js.shape[0]) * size


def _states(robot, seed):
    rng = np.random.default_rng(seed)
    return [random_state(robot, rng) for _ in range(N_STATES)]


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    return robot_named(request.param)


@pytest.mark.parametrize("support", SUPPORTS)
def test_constrained_dynamics_linearity_and_kkt(robot, support):
    """With the returned τ: Js q̈ + J̇s v = 0, A q̈ + h = Sᵀτ + Jsᵀ f (1e-9), q̈ equals an
    independent KKT forward dynamics, and every full-rank level achieves a_ref (1e-8)."""
    ctrl = NullSpaceController(robot)
    stack = _stack(robot, support)
    kin = ctrl.kin
    n = robot.n
    for k, (q, v) in enumerate(_states(robot, 11)):
        cmd = ctrl.compute(sc.State(q, v, 0.01 * k), stack)
        assert cmd.tau.shape == (n,) and cmd.qdd.shape == (robot.nv,)
        assert np.all(np.isfinite(cmd.tau)) and np.all(np.isfinite(cmd.qdd))
        Js = (
            np.vstack([c.jacobian(kin) for c in stack.contacts])
            if stack.contacts
            else np.zeros((0, robot.nv))
        )
        drift = (
            np.concatenate([c.drift(kin) for c in stack.contacts])
            if stack.contacts
            else np.zeros(0)
        )
        scale = 1.0 + np.abs(kin.h).max() + np.abs(cmd.tau).max()
        assert _mx(Js @ cmd.qdd + drift) <= _support_residual_bound(kin, Js, cmd.qdd, drift)
        f = (
            np.concatenate(
                [
                    w[: c.dim]
                    for c, w in zip(stack.contacts, cmd.contact_wrenches.values(), strict=True)
                ]
            )
            if stack.contacts
            else np.zeros(0)
        )
        lhs = kin.M @ cmd.qdd + kin.h
        rhs = Js.T @ f
        rhs[6:] += cmd.tau
        assert np.abs(lhs - rhs).max() < 1e-9 * scale
        qdd_kkt, f_kkt = _kkt_forward(kin, Js, drift, cmd.tau)
        assert np.abs(qdd_kkt - cmd.qdd).max() < 1e-8 * (1 + np.abs(cmd.qdd).max())
        if Js.shape[0]:
            assert np.abs(f_kkt - f).max() < 1e-8 * (1 + np.abs(f).max())
        for level in cmd.levels:
            if level.rank == len(level.a_ref):
                err = np.abs(level.achieved - level.a_ref).max()
                assert err < 1e-8 * (1 + np.abs(level.a_ref).max()), (level.tasks, err)


@pytest.mark.parametrize("support", SUPPORTS)
def test_torque_is_minimum_norm_and_point_contacts(robot, support):
    """Γ lies in range(Φ*) (no null(Φ*) component: the minimum-norm torque of its q̈)."""
    ctrl = NullSpaceController(robot)
    stack = _stack(robot, support)
    for q, v in _states(robot, 5)[:5]:
        cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
        sup = ctrl.last_support
        P = sup.Phi_inv.basis @ sup.Phi_inv.basis.T
        assert np.abs(P @ cmd.tau - cmd.tau).max() < 1e-9 * (1 + np.abs(cmd.tau).max())
        # Any torque with the same q̈ is at least as large.
        null = np.eye(robot.n) - P
        alt = cmd.tau + null @ np.ones(robot.n)
        assert np.abs(sup.qdd(alt) - cmd.qdd).max() < 1e-8 * (1 + np.abs(cmd.qdd).max())
        assert np.linalg.norm(alt) >= np.linalg.norm(cmd.tau)


def test_point_contacts_pad_torque(robot):
    soles = list(robot.soles)
    stack = sc.Stack(
        robot,
        [sc.ComTask("com", axes="xy")],
        [sc.PointContact(soles[0]), sc.PointContact(soles[1])],
    )
    ctrl = NullSpaceController(robot)
    q, v = _states(robot, 3)[0]
    cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
    for w in cmd.contact_wrenches.values():
        assert w.shape == (6,) and np.all(w[3:] == 0.0)
    kin = ctrl.kin
    Js = np.vstack([c.jacobian(kin) for c in stack.contacts])
    drift = np.concatenate([c.drift(kin) for c in stack.contacts])
    assert _mx(Js @ cmd.qdd + drift) <= _support_residual_bound(kin, Js, cmd.qdd, drift)


@pytest.mark.parametrize("support", ("double", "single"))
def test_strict_priority(robot, support):
    """Changing a lower a_ref, or adding a lower task, changes no higher achieved ẍ (1e-9)."""
    ctrl = NullSpaceController(robot)
    stack = _stack(robot, support)
    rng = np.random.default_rng(7)
    for q, v in _states(robot, 21):
        ctrl.kin.update(q, v)
        sup = ctrl.support(stack.contacts)
        levels = ctrl.task_levels(stack, 0.0)
        base = prioritized_torques(sup, levels)
        qdd0 = sup.qdd(base.Gamma)
        for k in range(1, len(levels)):
            changed = [
                LevelSpec(
                    s.priority,
                    s.tasks,
                    s.J,
                    s.drift,
                    s.a_ref + (rng.normal(size=s.dim) * 50 if i >= k else 0),
                    rows=s.rows,
                )
                for i, s in enumerate(levels)
            ]
            qdd1 = sup.qdd(prioritized_torques(sup, changed).Gamma)
            for s in levels[:k]:
                a0, a1 = s.J @ qdd0 + s.drift, s.J @ qdd1 + s.drift
                assert np.abs(a0 - a1).max() < 1e-9 * (1 + np.abs(a0).max()), (k, s.tasks)
        # Adding a lower task (a second hand/foot-like frame) leaves the four levels alone.
        extra = sc.PoseTask(
            "head",
            frame=TORSO[robot.name],
            priority=5,
            target=sc.Target(relative=(0.0, 0.1, 0.0, 0.1, 0.0, 0.0)),
        )
        cmd_a = ctrl.compute(sc.State(q, v, 0.0), stack)
        bigger = sc.Stack(robot, (*stack.tasks, extra), stack.contacts)
        cmd_b = ctrl.compute(sc.State(q, v, 0.0), bigger)
        for la, lb in zip(cmd_a.levels, cmd_b.levels, strict=False):
            assert la.tasks == lb.tasks
            assert np.abs(la.achieved - lb.achieved).max() < 1e-9 * (1 + np.abs(la.achieved).max())


def _least_squares_lower(sup, higher, lower):
    """Independent check: the achieved lower-level acceleration must solve
    min ‖J_l q̈ + d_l − a_l‖ over torques that keep the higher levels' accelerations."""
    B, qp = sup.B, sup.qdd_passive
    Jh = np.vstack([s.J for s in higher]) @ B
    Z = sla.null_space(Jh, rcond=1e-9)
    Jl = lower.J @ B
    c = lower.J @ qp + lower.drift
    return Jl, Z, c


def _conflict_stack(robot, support, *, with_conflicts=True):
    axes = "xyz" if support == "free" else "xy"
    tasks = [
        sc.ComTask("com", axes=axes, priority=1),
        sc.PositionTask(
            "hand", frame=HAND[robot.name], priority=2, target=sc.Target(relative=(0.1, 0.0, 0.05))
        ),
        sc.OrientationTask("torso", frame=TORSO[robot.name], priority=3),
        sc.PostureTask("posture", priority=6, pose="stand"),
    ]
    if with_conflicts:
        tasks += [
            sc.ComTask("com_dup", axes="x", priority=4, target=sc.Target(relative=(0.3,))),
            sc.ComTask(
                "com_all", axes="xyz", priority=5, target=sc.Target(relative=(0.1, -0.2, 0.05))
            ),
        ]
    return sc.Stack(robot, tasks, _contacts(robot, support))


@pytest.mark.parametrize("support", SUPPORTS)
def test_conflicting_lower_tasks_least_squares(robot, support):
    """A lower task fully (duplicated CoM x) or partly (CoM xyz under CoM xy) determined by
    higher ones gets the Euclidean least-squares acceleration; higher levels untouched; no
    huge torques (numpy's default pinv threshold would give ~1e15)."""
    ctrl = NullSpaceController(robot)
    stack = _conflict_stack(robot, support)
    plain = _conflict_stack(robot, support, with_conflicts=False)
    for q, v in _states(robot, 31)[:10]:
        state = sc.State(q, v, 0.0)
        cmd = ctrl.compute(state, stack)
        ref = ctrl.compute(state, plain)
        for name in ("com", "hand", "torso"):
            a, b = ref.level(name).achieved, cmd.level(name).achieved
            assert np.abs(a - b).max() < 1e-9 * (1 + np.abs(a).max()), name
        assert np.abs(cmd.tau).max() < 1e5
        lv_dup, lv_part = cmd.level("com_dup"), cmd.level("com_all")
        assert lv_dup.rank == 0 and not lv_dup.feasible and lv_dup.status == LevelStatus.INFEASIBLE
        com_level = cmd.level("com")
        # Fully determined: the duplicate gets what the higher level produced.
        assert abs(lv_dup.achieved[0] - com_level.achieved[0]) < 1e-8 * (
            1 + abs(com_level.achieved[0])
        )
        if support != "free":
            assert lv_part.rank == 1 and lv_part.status == LevelStatus.INFEASIBLE
            assert abs(lv_part.achieved[2] - lv_part.a_ref[2]) < 1e-8 * (1 + abs(lv_part.a_ref[2]))
        # Least squares over the torques that keep the higher levels' accelerations.
        ctrl.compute(state, stack)
        sup = ctrl.last_support
        levels = ctrl.task_levels(stack, 0.0)
        higher = [s for s in levels if s.priority < 5]
        lower = next(s for s in levels if s.priority == 5)
        Jh = np.vstack([s.J for s in higher]) @ sup.B
        Z = sla.null_space(Jh, rcond=1e-9)
        Jl = lower.J @ sup.B
        base = Jl @ cmd.tau + lower.J @ sup.qdd_passive + lower.drift
        if Z.shape[1]:
            U, sig, _ = np.linalg.svd(Jl @ Z, full_matrices=False)
            keep = sig > 1e-9 * np.linalg.norm(Jh, 2)
            r = lower.a_ref - base
            expected = base + U[:, keep] @ (U[:, keep].T @ r)
        else:
            expected = base
        assert np.abs(lv_part.achieved - expected).max() < 1e-7 * (1 + np.abs(expected).max())


@pytest.mark.parametrize("support", ("double", "single", "free"))
def test_thesis_identities(robot, support):
    """Ns² = Ns (2.26), Ns A⁻¹ = A⁻¹ Nsᵀ (2.27), Ns SNs-bar = SNs-bar (2.43),
    SNs-bar S Ns = Ns (2.44), null-space commutation N*ᵀ_i N*ᵀ_j = N*ᵀ_j N*ᵀ_i (A.1)."""
    ctrl = NullSpaceController(robot, keep_null_spaces=True)
    stack = _stack(robot, support)
    nv = robot.nv
    for q, v in _states(robot, 41):
        ctrl.compute(sc.State(q, v, 0.0), stack)
        sup = ctrl.last_support
        Ns, A = sup.Ns, ctrl.kin.M
        Ainv = sup.solve(np.eye(nv))
        tol = 1e-9
        assert np.abs(Ns @ Ns - Ns).max() < tol
        assert np.abs(Ns @ Ainv - Ainv @ Ns.T).max() < tol * np.abs(Ainv).max()
        assert np.abs(Ns @ sup.SNs_bar - sup.SNs_bar).max() < tol * (1 + np.abs(sup.SNs_bar).max())
        if support != "free":  # (2.44) needs rank(Ns) <= n, i.e. a support of >= 6 rows
            SNs = Ns[nv - robot.n :]
            assert np.abs(sup.SNs_bar @ SNs - Ns).max() < 1e-8
        Ns_list = [ls.N for ls in ctrl.last_solution.levels]
        for i in range(len(Ns_list)):
            for j in range(i + 1, len(Ns_list)):
                a = Ns_list[i].T @ Ns_list[j].T
                b = Ns_list[j].T @ Ns_list[i].T
                assert np.abs(a - b).max() < 1e-8 * (1 + np.abs(a).max())
        if support == "free":
            assert np.abs(sup.SNs_bar - free_floating_inverse(A, robot.n)).max() < 1e-9
            Astar = free_floating_inertia(A, robot.n)
            assert np.abs(sup.Phi @ Astar - np.eye(robot.n)).max() < 1e-8


def test_free_flight_com_uncontrollable(robot):
    """No contacts: the CoM accelerates with gravity for any torque (J_com S̄ = 0) and the
    CoM task is reported infeasible (rank 0) instead of being inverted."""
    ctrl = NullSpaceController(robot)
    stack = _stack(robot, "free", com_axes="xyz")
    rng = np.random.default_rng(3)
    g = robot.pin_model.gravity.linear
    for q, v in _states(robot, 51):
        cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
        kin = ctrl.kin
        lvl = cmd.level("com")
        assert (
            lvl.rank == 0
            and not lvl.feasible
            and lvl.status == LevelStatus.INFEASIBLE
            and "rank 0" in lvl.note
        )
        assert np.abs(lvl.achieved - g).max() < 1e-9
        for _ in range(3):
            tau = rng.normal(size=robot.n) * 50
            qdd = ctrl.last_support.qdd(tau)
            acc = kin.Jcom @ qdd + kin.com_drift
            assert np.abs(acc - g).max() < 1e-8
        assert np.abs(kin.Jcom @ ctrl.last_support.SNs_bar).max() < 1e-10


def test_macro_task_and_effort_gradient(robot):
    """The S·g effort gradient (4.44–4.52, analytic gravity Jacobian) matches finite
    differences taken with pin.integrate; the effort posture is a level like any other."""
    ctrl = NullSpaceController(robot)
    kin = ctrl.kin
    w = np.linspace(0.5, 1.5, robot.n)
    criterion = EffortCriterion(robot, w, model="gravity")
    q, v = _states(robot, 61)[0]
    kin.update(q, v)
    grad = criterion.gradient(kin)
    eps = 1e-6
    fd = np.zeros(robot.n)
    for j in range(robot.n):
        dv = np.zeros(robot.nv)
        dv[6 + j] = eps
        kp = sc.Kinematics(robot)
        kp.update(pin.integrate(robot.pin_model, q, dv), v)
        km = sc.Kinematics(robot)
        km.update(pin.integrate(robot.pin_model, q, -dv), v)
        fd[j] = (criterion.potential(kp) - criterion.potential(km)) / (2 * eps)
    assert np.abs(grad - fd).max() < 1e-5 * (1 + np.abs(fd).max())
    effort = sc.EffortTask(
        "effort", priority=4, gains=sc.Gains(kp=5.0), supports=_contacts(robot, "double")
    )
    stack = sc.Stack(robot, [sc.ComTask("com", axes="xy"), effort], _contacts(robot, "double"))
    cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
    assert cmd.level("effort").rank == robot.n - 6 - 2
    assert np.all(np.isfinite(cmd.tau))


def test_errors(robot):
    ctrl = NullSpaceController(robot)
    other = robot_named("talos" if robot.name == "g1" else "g1")
    stack = sc.Stack(other, [sc.ComTask("com")], [])
    q, v = _states(robot, 71)[0]
    with pytest.raises(StackMismatch):
        ctrl.compute(sc.State(q, v, 0.0), stack)
    with pytest.raises(CrossWBCError):
        ctrl.compute(sc.State(q * np.nan, v, 0.0), _stack(robot, "double"))
    with pytest.raises(InvalidInput):
        NullSpaceController(robot, cond_cutoff=0.5)
    with pytest.raises(InvalidInput):
        NullSpaceController(robot, feasibility="both")
    # A non-finite reference never comes back as a NaN torque.
    ctrl.kin.update(q, v)
    sup = ctrl.support([])
    J = ctrl.kin.Jcom
    bad = LevelSpec(1, ("com",), J, np.zeros(3), np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(NumericalFailure, match="level 1"):
        prioritized_torques(
            sup,
            [LevelSpec(1, ("hand",), np.eye(robot.nv)[6:9], np.zeros(3), np.array([np.nan, 0, 0]))],
        )
    assert bad.dim == 3


def _lexicographic_gauss(sup, levels, A):
    """Independent reference: lexicographic least squares over τ, level by level, then the
    Gauss acceleration energy (q̈ − q̈_p)ᵀ A (q̈ − q̈_p), then ‖τ‖² (null-space method with
    truncated SVDs). Returns τ."""
    n = sup.n
    B, qp = sup.B, sup.qdd_passive
    tau = np.zeros(n)
    Z = np.eye(n)

    def lstsq_step(M, r, scale):
        U, s, Vt = np.linalg.svd(M, full_matrices=True)
        rank = int(np.count_nonzero(s > 1e-8 * scale)) if s.size else 0
        w = Vt[:rank].T @ ((U[:, :rank].T @ r) / s[:rank])
        return w, Vt[rank:].T

    for s in levels:
        M = s.J @ B @ Z
        r = s.a_ref - s.drift - s.J @ (qp + B @ tau)
        w, Zk = lstsq_step(M, r, np.linalg.norm(s.J @ sup.Ainv, 2))  # unconstrained scale
        tau = tau + Z @ w
        Z = Z @ Zk
        if Z.shape[1] == 0:
            return tau
    L = np.linalg.cholesky(A)
    G = L.T @ B  # ‖G τ‖² = Gauss energy of the torque-driven acceleration
    w, Zk = lstsq_step(G @ Z, -G @ tau, np.linalg.norm(G, 2))
    tau = tau + Z @ w
    Z = Z @ Zk
    return tau - Z @ (Z.T @ tau)  # minimum ‖τ‖ in what is left


@pytest.mark.parametrize("support", SUPPORTS)
def test_matches_lexicographic_gauss_then_min_torque(robot, support):
    """Sentis's Γ equals the cascade 'levels → Gauss energy → ‖τ‖²' (FACTS.md, theory
    checks): same τ and q̈, including rank-deficient (conflicting) lower levels."""
    ctrl = NullSpaceController(robot)
    stack = _conflict_stack(robot, support)
    for q, v in _states(robot, 81)[:10]:
        cmd = ctrl.compute(sc.State(q, v, 0.0), stack)
        sup = ctrl.last_support
        levels = ctrl.task_levels(stack, 0.0)
        tau_ref = _lexicographic_gauss(sup, levels, ctrl.kin.M)
        scale = 1 + np.abs(tau_ref).max()
        assert np.abs(cmd.tau - tau_ref).max() < 1e-9 * scale  # measured ≤ 6e-12
        # q̈ = B τ + q̈_passive for both: they differ by B Δτ, plus the products' rounding.
        qdd_ref = sup.qdd(tau_ref)
        B = np.abs(sup.B)
        terms = B @ np.abs(tau_ref) + np.abs(sup.qdd_passive)
        bound = B @ np.abs(cmd.tau - tau_ref) + roundoff(n=robot.n) * terms
        assert np.all(np.abs(cmd.qdd - qdd_ref) <= bound)
