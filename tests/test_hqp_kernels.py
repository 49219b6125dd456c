"""The compiled kernels of the hqp step against their plain NumPy definitions."""

from __future__ import annotations

import numpy as np

from hqp import HQPController, HQPOptions, kernels, reduced_rows, step_rows
from hqp.families import ContactRows, StepData
from hqp.hierarchy import closed_form, closed_violation, reduce
from hqp.inequalities import Inequalities

from .helpers import roundoff
from .test_hqp import four_level_stack, standing


def _rows(rng, m, n):
    C = rng.standard_normal((m, n))
    lower = rng.standard_normal(m) - 1.0
    upper = lower + rng.uniform(0.0, 2.0, m)
    lower[::3] = -np.inf
    upper[1::4] = np.inf
    return C, lower, upper


def test_violation_is_the_relative_violation_of_the_rows():
    rng = np.random.default_rng(1)
    for m in (1, 7, 40):
        C, lower, upper = _rows(rng, m, 9)
        x = rng.standard_normal(9)
        y = C @ x
        with np.errstate(invalid="ignore"):
            worst = np.nanmax(
                np.concatenate(
                    [
                        np.where(np.isfinite(upper), (y - upper) / (1 + np.abs(upper)), -np.inf),
                        np.where(np.isfinite(lower), (lower - y) / (1 + np.abs(lower)), -np.inf),
                    ]
                )
            )
        # The rows' values C x differ by the rounding of a length-9 dot product (any order).
        tol = roundoff(n=9) * (np.abs(C) @ np.abs(x)).max()
        assert abs(reduced_rows.violation(C, lower, upper, x) - worst) <= tol
        assert (
            reduced_rows.violation(C, lower, upper, x)
            == reduced_rows.shift_inequalities(C, lower, upper, x, np.eye(9))[3]
        )
        assert (
            abs(
                reduced_rows.violation(C, lower, upper, x)
                - Inequalities(C, lower, upper, lambda: ([], [])).violation(x)
            )
            <= tol
        )
    assert reduced_rows.violation(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.ones(3)) == -np.inf


def _step(g1):
    ctrl = HQPController(g1, options=HQPOptions(diagnostics=False))
    stack = four_level_stack(g1)
    state = standing(g1)
    ctrl.compute(state, stack)
    layout = ctrl._layout(stack)
    ctrl.kin.update(state.q, state.v)
    return layout.fill(ctrl.kin, ctrl._terms(stack, state.t), state.t)


def test_the_fast_path_reads_the_closed_form_without_reducing(g1):
    step = _step(g1)
    red = reduce(step, rank_tol=1e-9)
    lean = closed_form(step, rank_tol=1e-9, reduced=False)
    assert np.array_equal(lean[0], red.x_closed)
    assert lean[4].shape[0] == 0
    assert closed_violation(step, lean[0]) == red.violation()
    again = reduce(step, rank_tol=1e-9, closed=closed_form(step, rank_tol=1e-9, reduced=True))
    assert np.array_equal(again.rows, red.rows)
    assert np.array_equal(again.ineq.C, red.ineq.C)


def test_dynamics_rows_are_the_blocks_of_level_zero():
    rng = np.random.default_rng(2)
    nv, ny, ms = 9, 5, 4
    M, h = rng.standard_normal((nv, nv)), rng.standard_normal(nv)
    K, Jc, dc = (
        rng.standard_normal((ny, nv)),
        rng.standard_normal((ms, nv)),
        rng.standard_normal(ms),
    )
    E, e = np.full((6 + ms, nv + ny), 7.0), np.zeros(6 + ms)
    E[6:, nv:] = 0.0  # never written: the contact rows have no force columns
    T, t0 = np.zeros((nv - 6, nv + ny)), np.zeros(nv - 6)
    step_rows.dynamics_rows(M, h, K, Jc, dc, E, e, T, t0)
    assert np.array_equal(E[:6], np.hstack([M[:6], -K[:, :6].T]))
    assert np.array_equal(E[6:], np.hstack([Jc, np.zeros((ms, ny))]))
    assert np.array_equal(e, np.concatenate([-h[:6], -dc]))
    assert np.array_equal(T, np.hstack([M[6:], -K[:, 6:].T]))
    assert np.array_equal(t0, h[6:])


def test_gauss_rows_are_the_transposed_factor_and_the_passive_target():
    rng = np.random.default_rng(3)
    nv, nx = 8, 11
    X = rng.standard_normal((nv, nv))
    L = np.linalg.cholesky(X @ X.T + nv * np.eye(nv))
    qp = rng.standard_normal(nv)
    A, b = np.full((nv, nx), 3.0), np.zeros(nv)
    step_rows.gauss_rows(L, qp, A, b)
    assert np.array_equal(A, np.hstack([L.T, np.zeros((nv, nx - nv))]))
    tol = roundoff(n=nv) * (np.abs(L.T) @ np.abs(qp)).max()  # a product, in any order
    assert np.abs(b - L.T @ qp).max() <= tol


def test_passive_motion_reports_an_indefinite_inertia_instead_of_nan():
    M = -np.eye(7)
    L, qdd, ok = step_rows.passive_motion(M, np.ones(7), np.ones((1, 7)), np.zeros(1))
    assert not ok
    assert np.all(np.isfinite(L)) and np.all(np.isfinite(qdd))


def test_the_filled_rows_are_their_numpy_definitions(g1):
    step = _step(g1)
    step.complete()  # the Gauss rows are filled on demand
    nv = g1.nv
    row = 0
    for shape, terms in zip(step.task_levels, step.terms, strict=True):
        for term, weight in zip(terms, shape.weights, strict=True):
            d = term.dim
            sw = np.sqrt(weight)
            assert np.array_equal(step.A[row : row + d, :nv], sw * term.J)
            assert not step.A[row : row + d, nv:].any()
            assert np.array_equal(step.b[row : row + d], sw * (term.a_ref - term.drift))
            row += d
    gauss = slice(row, row + nv)
    M = step.E[:6, :nv]
    L = step.A[gauss, :nv].T
    # A Cholesky factor reproduces M to its backward error, |ΔM| ≤ (n+1)·ε·|L||Lᵀ| (Higham,
    # Thm 10.3), and so does the product L Lᵀ formed here.
    tol = roundoff(n=nv) * (np.abs(L) @ np.abs(L.T))[:6]
    assert np.all(np.abs((L @ L.T)[:6] - M) <= tol)
    tau = slice(row + nv, row + nv + g1.n)
    assert np.array_equal(step.A[tau], step.T)
    assert np.array_equal(step.b[tau], -step.t0)


def test_finite_rows_reads_only_the_rows_asked():
    A, b = np.ones((4, 3)), np.ones(4)
    assert step_rows.finite_rows(A, b, 4)
    for bad in (np.nan, np.inf, -np.inf):
        A2, b2 = A.copy(), b.copy()
        A2[2, 1] = bad
        assert not step_rows.finite_rows(A2, b, 4)
        assert step_rows.finite_rows(A2, b, 2)  # rows 2… are not the tasks'
        b2[3] = bad
        assert not step_rows.finite_rows(A, b2, 4)
        assert step_rows.finite_rows(A, b2, 3) == bool(np.isfinite(A[:3]).all())


def _closed(step, implied, ncols, reduced=False):
    return kernels.closed_form(
        step.E, step.e, step.A, step.b, step.offsets, 1e-9, False, reduced, implied, ncols
    )


def test_an_implied_gauss_level_is_certified_without_its_rows(g1):
    step = _step(g1)  # contacts and a full posture: q̈ is decided above the Gauss level
    level = step.pending
    assert level >= 0
    lean = _closed(step, level, g1.nv)
    assert lean[-1] == 1
    step.complete()
    full = _closed(step, -1, 0)
    assert full[-1] == 0 and full[5][level] == 0  # the decomposition finds rank 0 too
    assert np.array_equal(lean[0], full[0])


def test_a_gauss_level_that_decides_motion_is_filled_and_solved():
    from scenarios import ComTask, Stack, SurfaceContact

    from .helpers import robot_named

    g1 = robot_named("g1")
    stack = Stack(
        g1, [ComTask("com", axes="xy", priority=1)], [SurfaceContact(f) for f in g1.soles]
    )
    ctrl = HQPController(g1, options=HQPOptions(diagnostics=False))
    state = standing(g1)
    ctrl.compute(state, stack)
    layout = ctrl._layout(stack)
    step = layout.fill(ctrl.kin, ctrl._terms(stack, state.t), state.t)
    assert _closed(step, step.pending, g1.nv)[-1] == 2  # the posture is free: needed
    x = closed_form(step, rank_tol=1e-9, reduced=False)[0]
    assert step.pending == -1
    assert np.array_equal(x, _closed(step, -1, 0)[0])
    assert np.all(np.isfinite(x))


def test_the_contact_families_in_one_call_write_what_each_writes_alone(g1):
    for model in ("wrench", "corners"):
        ctrl = HQPController(g1, options=HQPOptions(diagnostics=False, contact_model=model))
        stack = four_level_stack(g1)
        state = standing(g1)
        ctrl.compute(state, stack)
        layout = ctrl._layout(stack)
        step = layout.fill(ctrl.kin, ctrl._terms(stack, state.t), state.t)
        data = StepData(
            ctrl.kin,
            0.0,
            layout.blocks,
            step.rotations,
            step.T,
            step.t0,
            layout.scale,
            np.array(step.rotations),
        )
        families = [
            (f, rows)
            for f, rows in zip(layout.families, layout._family_rows, strict=True)
            if isinstance(f, ContactRows)
        ]
        assert families
        for family, rows in families:
            C = np.zeros_like(step.ineq.C[rows])
            family.fill(data, C, None, None)
            assert np.array_equal(C, step.ineq.C[rows])
            R = np.array(step.rotations)
            assert np.allclose(R, layout._rotations, rtol=0, atol=0)


def test_inverse_frobenius_is_the_norm_of_the_inverse_and_rejects_singular_factors():
    rng = np.random.default_rng(4)
    for k in (1, 6, 18):
        T = np.tril(rng.standard_normal((k, k))) + 3 * np.eye(k)
        for lower, M in ((True, T), (False, np.ascontiguousarray(T.T))):
            expected = np.linalg.norm(np.linalg.inv(M))
            tol = roundoff(np.linalg.cond(M), n=k) * expected  # an inverse: κ·ε
            assert abs(kernels._inverse_frobenius(M, lower) - expected) <= tol
    S = np.tril(np.ones((4, 4)))
    S[2, 2] = 0.0
    assert not 1.0 / kernels._inverse_frobenius(S, True) > 0.0  # never certifies a rank


def test_the_closed_form_rows_of_a_full_rank_level_are_its_own(g1):
    step = _step(g1)
    out = closed_form(step, rank_tol=1e-9, reduced=True)
    x0, B0 = out[1], out[2]
    first = slice(step.offsets[0], step.offsets[1])  # W = I, Q = I: R = A B₀
    assert out[5][0] == first.stop - first.start
    tol = roundoff(n=B0.shape[0]) * (np.abs(step.A[first]) @ np.abs(B0))  # a product
    assert np.all(np.abs(out[4][first] - step.A[first] @ B0) <= tol)
    assert np.all(np.isfinite(x0))


def test_a_level_left_out_is_the_closed_form_without_its_rows(g1):
    """``closed_levels`` on the step's elimination with level k skipped equals the closed form
    of the step with level k's rows zeroed (the robust hierarchy's relaxed levels), and the
    reduced hierarchy built from it is the one ``reduce`` builds of that step."""
    from dataclasses import replace

    from hqp.hierarchy import reduce_without

    step = _step(g1)
    step.complete()
    red = reduce(step, rank_tol=1e-9)
    none = Inequalities(np.zeros((0, step.nx)), np.zeros(0), np.zeros(0), lambda: ([], []))
    for k in range(len(step.levels) - 1):
        rows = slice(step.offsets[k], step.offsets[k + 1])
        A, b = step.A.copy(), step.b.copy()
        A[rows], b[rows] = 0.0, 0.0
        zeroed = replace(step, A=A, b=b)
        want = reduce(zeroed, rank_tol=1e-9)
        got = reduce_without(red, step, k, none, rank_tol=1e-9)
        assert got.ranks[k] == 0 and np.array_equal(got.ranks, want.ranks)
        assert np.allclose(got.x_closed, want.x_closed, rtol=0, atol=1e-12)
        assert np.allclose(got.rows, want.rows, rtol=0, atol=1e-12)
        assert np.allclose(got.ineq.lower, want.ineq.lower, rtol=0, atol=1e-10)
        assert np.array_equal(got.ineq.C, red.ineq.C)
        assert got.scales[k] == 0.0 and np.array_equal(
            np.delete(got.scales, k), np.delete(red.scales, k)
        )
        if k == 0:
            assert not np.allclose(got.x_closed, red.x_closed)  # the level mattered
    # Rows added to level 0 are written in δ about the new point, after the step's own.
    C = step.A[:3]
    box = Inequalities(C, C @ red.x_closed - 1.0, C @ red.x_closed + 1.0, lambda: (["a"] * 3,) * 2)
    got = reduce_without(red, step, 0, box, rank_tol=1e-9)
    m = step.ineq.size
    assert got.ineq.size == m + 3 and got.ineq.lower_names[m:] == ["a"] * 3
    assert np.allclose(got.ineq.C[m:], C @ red.B0, rtol=0, atol=1e-12)
    assert np.allclose(got.ineq.upper[m:], box.upper - C @ got.x_closed, rtol=0, atol=1e-10)


def test_the_levels_above_reduced_alone_are_those_of_the_whole_step(g1):
    """``reduce_above(step, k)`` (the robust hierarchy's screen of a step expected blocked):
    the pass is in level order, so the levels before k get the rows, ranks and elimination
    ``reduce`` gives them in the whole step; the levels from k on are left out and the Gauss
    level is not filled for it. The relaxed hierarchy built on it is the one built on the
    whole step's ``reduce``: it certifies the unfilled Gauss level without its rows."""
    from hqp.hierarchy import reduce_above, reduce_without

    step = _step(g1)
    assert step.pending >= 0  # the Gauss level is filled on demand
    none = Inequalities(np.zeros((0, step.nx)), np.zeros(0), np.zeros(0), lambda: ([], []))
    gauss = step.pending
    tops = {k: reduce_above(step, k, rank_tol=1e-9) for k in range(1, gauss + 1)}
    relaxed_pending = reduce_without(tops[2], step, 0, none, rank_tol=1e-9)
    assert step.pending == gauss, "neither pass needed the Gauss level's rows"
    tops[gauss + 1] = reduce_above(step, gauss + 1, rank_tol=1e-9)  # fills it
    assert step.pending == -1
    whole = reduce(step, rank_tol=1e-9)
    for k, top in tops.items():
        rows = slice(0, step.offsets[k])
        assert np.array_equal(top.B0, whole.B0) and np.array_equal(top.x0, whole.x0)
        assert np.array_equal(top.ineq.C, whole.ineq.C)
        assert np.array_equal(top.ranks[:k], whole.ranks[:k]) and not top.ranks[k:].any()
        assert not top.soft_counts[k:].any()
        assert np.allclose(top.rows[rows], whole.rows[rows], rtol=0, atol=1e-13)
        assert np.array_equal(top.scales[:k], whole.scales[:k])
    relaxed = reduce_without(whole, step, 0, none, rank_tol=1e-9)
    assert np.array_equal(relaxed_pending.ranks, relaxed.ranks)
    assert np.allclose(relaxed_pending.x_closed, relaxed.x_closed, rtol=0, atol=1e-12)
    assert np.allclose(relaxed_pending.rows, relaxed.rows, rtol=0, atol=1e-12)


def test_the_unpivoted_lq_defers_a_dependent_row_and_the_rank_is_still_found():
    """A row in the span of the rows above gives a pivot ``|L_kk|`` ≈ 0: the unpivoted LQ
    defers it after the others (its certificate could not hold, σ_min ≤ |L_kk|), where it
    is the trailing block, as small as the pivoted factorization's stop asks; the rank is
    found from that one factorization, with ``P ≈ Q T Z[:, :k]ᵀ``."""
    rng = np.random.default_rng(5)
    P = rng.standard_normal((5, 7))
    P[2] = 0.5 * P[0] - 2.0 * P[1]
    A = P.copy()
    _, perm, k, trailing = kernels._lq(A, False, 1e-8)
    backward = roundoff(n=7) * np.linalg.norm(P, 2)  # a factorization's backward error
    assert k == 4 and perm[-1] == 2 and trailing <= backward
    assert kernels._lq(P.copy(), False, 0.0)[2] == 5  # drop 0: the whole factorization
    k, Q, T, lower, Zf, tau, certified = kernels._decompose(P, 1e-9 * np.linalg.norm(P))
    assert k == 4 and certified and not lower
    Zk, _ = kernels._row_space(Zf, tau, certified, k, 7)
    assert np.abs(Q @ T @ Zk.T - P).max() <= backward
