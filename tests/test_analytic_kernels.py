"""The compiled kernels of the analytic step: small dense factorizations, the certified
pseudo-inverses (same result and rank as the eigen definition), Φ*⁺ from its known null space,
failures reported instead of NaN, and the fixed layout's reuse across stack views."""

from __future__ import annotations

import numpy as np
import pytest

import scenarios as sc
from analytic import NullSpaceController, NumericalFailure, Support, kernels
from analytic.layout import StepLayout
from analytic.linalg import psd_pinv
from analytic.support import support_jacobian
from compare.peers.stacks import contacts_for, standard_stack
from compare.timing import state_sequence

from .helpers import random_state, robot_named, roundoff


def _psd(rng, m, rank, scale=1.0, spread=1e3):
    """A random m × m PSD matrix of the given rank, eigenvalues in [scale/spread, scale]."""
    Q, _ = np.linalg.qr(rng.normal(size=(m, m)))
    w = np.zeros(m)
    w[:rank] = scale * np.geomspace(1.0, 1.0 / spread, rank) if rank else []
    return (Q * w) @ Q.T


def _kept_condition(ref) -> float:
    """κ of the eigenvalues a pseudo-inverse keeps (1 when it keeps none)."""
    kept = ref.eigenvalues[: ref.rank]
    return float(kept[0] / kept[-1]) if ref.rank else 1.0


def test_dense_factorizations_match_numpy():
    rng = np.random.default_rng(0)
    for m in (1, 6, 29, 35):
        X = rng.normal(size=(m, m))
        A = X @ X.T + m * np.eye(m)
        kappa = np.linalg.cond(A)
        L = np.zeros((m, m))
        assert kernels.cholesky(A, L)
        # Factor and inverse: forward errors κ·ε; a solve's residual: backward error, no κ.
        ref = np.linalg.cholesky(A)
        assert np.abs(L - ref).max() <= roundoff(kappa, n=m) * np.abs(ref).max()
        inv = np.linalg.inv(A)
        assert (
            np.abs(kernels.chol_inverse(L) - inv).max() <= roundoff(kappa, n=m) * np.abs(inv).max()
        )
        B = rng.normal(size=(m, 7))
        X = kernels.chol_solve(L, B)
        assert np.all(np.abs(A @ X - B) <= roundoff(n=m) * (np.abs(A) @ np.abs(X)))
    A[0, 0] = -1.0
    assert not kernels.cholesky(A, np.zeros_like(A))
    assert not kernels.cholesky(np.full((3, 3), np.nan), np.zeros((3, 3)))


def test_pivoted_cholesky_and_qr_reveal_the_rank():
    rng = np.random.default_rng(1)
    # Backward errors (‖M‖ = 1, A of norm ~10): orthogonality, reconstruction and the
    # trailing Schur complement are O(n·ε) whatever the conditioning.
    M = _psd(rng, 12, 7)
    Lt, piv, r, trailing = kernels.pivoted_cholesky(M, 1e-12)
    assert r == 7 and trailing <= roundoff(n=12)
    L = Lt[:r].T
    assert np.abs(M[np.ix_(piv, piv)] - L @ L.T).max() <= roundoff(n=12)
    A = rng.normal(size=(12, 4)) @ rng.normal(size=(4, 6))  # rank 4
    norm = np.linalg.norm(A, 2)
    Q, r = kernels.householder_qr(A, 1e-9, False)
    assert r == 4 and np.abs(Q.T @ Q - np.eye(4)).max() <= roundoff(n=12)
    assert np.abs(Q @ (Q.T @ A) - A).max() <= roundoff(n=12) * norm
    N, r = kernels.householder_qr(A, 1e-9, True)
    assert N.shape == (12, 8) and np.abs(A.T @ N).max() <= roundoff(n=12) * norm
    Q, ok = kernels.orthonormal_columns(rng.normal(size=(29, 6)))
    assert ok and np.abs(Q.T @ Q - np.eye(6)).max() <= roundoff(n=29)
    assert not kernels.orthonormal_columns(A[:, :5])[1]


@pytest.mark.parametrize("rank", [0, 3, 9, 15])
def test_certified_pinv_is_the_eigen_pinv(rank):
    """The Cholesky route returns the eigen pseudo-inverse and rank whenever it answers, and
    the threshold decides like the eigen definition when an eigenvalue sits close to it."""
    rng = np.random.default_rng(rank)
    m, tol = 15, 1e-10
    for scale in (1e-3, 1.0, 1e4):
        M = _psd(rng, m, rank, scale)
        M += 1e-17 * scale * np.eye(m)  # the dropped part is not exactly zero
        ref = psd_pinv(M, scale, tol)
        J = np.sqrt(scale) * np.eye(m)  # ‖J A⁻¹ Jᵀ‖₂ = scale with A = I
        X, r, threshold, s = kernels.thresholded_pinv(M, scale, scale, J, np.eye(m), tol)
        assert r == ref.rank == rank
        # Entries of M⁺ carry κ·ε, κ = 1e3 of the kept spectrum (none kept: exactly 0).
        bound = roundoff(_kept_condition(ref), n=m) * np.abs(ref.inverse).max()
        assert np.abs(X - ref.inverse).max() <= bound
        assert threshold == pytest.approx(tol * scale)
    # An eigenvalue 3× above the threshold: the certificate cannot prove it (10× margin), the
    # eigen route keeps it; 3× below: dropped.
    Q, _ = np.linalg.qr(rng.normal(size=(m, m)))
    for factor, kept in ((3.0, m), (1 / 3, m - 1)):
        w = np.ones(m)
        w[-1] = factor * tol
        M = (Q * w) @ Q.T
        ref = psd_pinv(M, 1.0, tol)
        X, r, threshold, s = kernels.thresholded_pinv(M, 1.0, 1.0, np.eye(m), np.eye(m), tol)
        assert r == ref.rank == kept and s == pytest.approx(1.0)
        # κ = 3e9 with the small eigenvalue kept (entries then differ by ~1e-6 relative
        # between machines), 1 with it dropped.
        bound = roundoff(_kept_condition(ref), n=m) * np.abs(ref.inverse).max()
        assert np.abs(X - ref.inverse).max() <= bound


def test_non_finite_input_is_a_failure_not_a_nan():
    M = np.eye(4)
    M[1, 2] = M[2, 1] = np.nan
    assert kernels.eigen_pinv(M, 1.0, 1e-10)[1] == -1
    assert kernels.thresholded_pinv(M, 1.0, 1.0, np.eye(4), np.eye(4), 1e-10)[1] == -1
    robot = robot_named("g1")
    kin = sc.Kinematics(robot)
    kin.update(robot.standing_configuration("stand"), np.zeros(robot.nv))
    Js, drift = support_jacobian(kin, contacts_for(robot, "double"))
    A = kin.M.copy()
    A[0, 0] = -1.0
    with pytest.raises(NumericalFailure, match="Cholesky"):
        Support(A, kin.h, kin.v, Js, drift, robot.n)
    with pytest.raises(NumericalFailure, match="support Jacobian"):
        Support(kin.M, kin.h, kin.v, Js * np.nan, drift, robot.n)


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
@pytest.mark.parametrize("support", ["double", "single", "free", "points"])
def test_phi_pinv_from_its_null_space_is_the_eigen_pinv(robot_name, support):
    """Φ*⁺ from the internal-force directions equals the eigen pseudo-inverse of Φ* with the
    threshold rank_tol·‖Φ*‖₂ (rank n − 6 in double support), also for redundant point
    contacts (four corners of one sole: Λs singular)."""
    robot = robot_named(robot_name)
    rng = np.random.default_rng(3)
    kin = sc.Kinematics(robot)
    points = support == "points"
    contacts = [sc.PointContact(f) for f in robot.soles] if points else contacts_for(robot, support)
    for _ in range(3):
        q, v = random_state(robot, rng, speed=0.5)
        kin.update(q, v)
        Js, drift = support_jacobian(kin, contacts)
        if points:  # a redundant stack: the same point twice
            Js, drift = np.vstack([Js, Js[:3]]), np.concatenate([drift, drift[:3]])
        sup = Support(kin.M, kin.h, kin.v, Js, drift, robot.n, spectrum=False)
        ref = psd_pinv(sup.Phi, None, sup.rank_tol)
        assert sup.Phi_inv.rank == ref.rank
        if support == "double":
            assert ref.rank == robot.n - 6
        err = np.abs(sup.Phi_inv.inverse - ref.inverse).max()
        assert err <= roundoff(_kept_condition(ref), n=robot.n) * np.abs(ref.inverse).max()


def test_layout_is_kept_for_views_and_rebuilt_on_structure_changes():
    """Stack views with the same tasks and contacts reuse the layout (and give the same
    torques as a fresh controller); a phase that drops a contact or a task gets a new one."""
    robot = robot_named("g1")
    stack = standard_stack(robot)
    state = state_sequence(robot, 3)[2]
    kin = sc.Kinematics(robot)
    kin.update(state.q, state.v)
    stack.start(kin)
    ctrl = NullSpaceController(robot)
    tau = ctrl.compute(state, stack).tau
    layout = ctrl.layout(stack)
    view = stack.with_contacts(stack.contacts).with_tasks(t.name for t in stack.pool)
    assert view is not stack and ctrl.layout(view) is layout
    assert np.array_equal(ctrl.compute(state, view).tau, tau)
    single = stack.with_contacts(stack.contacts[:1])
    assert ctrl.layout(single) is not layout and ctrl.layout(single).Js.shape[0] == 6
    fewer = stack.with_tasks(["com", "posture", "joint_limits"])
    got = ctrl.compute(state, fewer)
    assert [lv.tasks for lv in got.levels] == [("com",), ("posture",)]
    fresh = NullSpaceController(robot).compute(state, fewer)
    assert np.abs(got.tau - fresh.tau).max() <= 1e-12 * np.abs(fresh.tau).max()
    # The level specs of a layout are views of its stacked arrays, filled in place.
    layout = ctrl.layout(fewer)
    assert isinstance(layout, StepLayout)
    assert all(np.shares_memory(s.J, layout.levels.J) for s in layout.levels.specs)


def test_without_diagnostics_the_command_has_no_reports():
    robot = robot_named("g1")
    stack = standard_stack(robot)
    state = state_sequence(robot, 2)[1]
    fast = NullSpaceController(robot, diagnostics=False).compute(state, stack)
    full = NullSpaceController(robot).compute(state, standard_stack(robot))
    assert fast.levels == [] and len(full.levels) == 4
    assert np.abs(fast.tau - full.tau).max() <= 1e-12 * np.abs(full.tau).max()
    for frame, wrench in full.contact_wrenches.items():
        assert np.abs(fast.contact_wrenches[frame] - wrench).max() <= 1e-9 * (
            1 + np.abs(wrench).max()
        )
