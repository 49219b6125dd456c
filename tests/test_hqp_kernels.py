"""The compiled kernels of the hqp step against their plain NumPy definitions."""

from __future__ import annotations

import numpy as np

from hqp import HQPController, HQPOptions, kernels
from hqp.hierarchy import closed_form, closed_violation, reduce
from hqp.inequalities import Inequalities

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
        assert abs(kernels.violation(C, lower, upper, x) - worst) <= 1e-15 * (1 + abs(worst))
        assert (
            kernels.violation(C, lower, upper, x)
            == kernels.shift_inequalities(C, lower, upper, x, np.eye(9))[3]
        )
        assert abs(
            kernels.violation(C, lower, upper, x)
            - Inequalities(C, lower, upper, lambda: ([], [])).violation(x)
        ) <= 1e-15 * (1 + abs(worst))
    assert kernels.violation(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.ones(3)) == -np.inf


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
