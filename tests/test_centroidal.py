"""The centroidal angular momentum in the harness and its outputs: recorded at every state,
summarized per controller, plotted, and bounded by the ``angular_momentum`` claim kind; the
support usage of the commanded COG acceleration."""

from __future__ import annotations

import numpy as np
import pytest

from compare import claims as measure
from compare import plots
from compare.centroidal import angular_momentum, momentum_summary, support_series
from compare.harness import Run, compare_runs
from compare.metrics import controller_summary
from scenarios import claims as spec
from scenarios.errors import ScenarioError
from scenarios.kinematics import Kinematics
from scenarios.toml_reader import load_scenario

from .test_claims import _with_claims


@pytest.fixture(scope="module")
def swaying():
    """0.3 s of the COG-only fore-aft sway driven by hqp."""
    (run,) = compare_runs(load_scenario("cog_only_cop_limited", duration=0.3), controllers=["hqp"])
    return run


def test_the_momentum_is_recorded_at_every_state(swaying):
    L = angular_momentum(swaying)
    assert L.shape == (swaying.steps, 3)
    kin = Kinematics(swaying.robot)
    for k in (0, swaying.steps // 2, swaying.steps - 1):
        kin.update(swaying.q[k], swaying.v[k])
        np.testing.assert_array_equal(L[k], kin.centroidal()[2][3:])
    assert np.linalg.norm(L[-1]) > 0.0  # the COG has moved: so has the momentum


def test_summary_figure_and_claim_read_the_same_peak(swaying):
    c = controller_summary(swaying, "hqp")
    L = angular_momentum(swaying)
    norm = np.linalg.norm(L, axis=1)
    assert c["angular_momentum"]["max_norm"] == pytest.approx(norm.max())
    assert c["angular_momentum"]["time_of_max"] == swaying.t[int(np.argmax(norm))]
    np.testing.assert_allclose(c["angular_momentum"]["max_abs"], np.abs(L).max(axis=0))
    usage = support_series(swaying, "hqp")
    assert usage.shape == (swaying.steps, 2) and np.isfinite(usage).all()
    assert c["support_usage"]["beyond"] == 0 and c["support_usage"]["max_zmp"] <= 1.0
    assert plots.centroidal([swaying]).startswith(b"\x89PNG")
    claim = spec.AngularMomentum(controllers=("hqp",), axes="y", max=1e-6)
    ev = measure.Evidence(swaying, "hqp", np.arange(swaying.steps), [swaying], {})
    found = measure.MEASURES[claim.kind](claim, ev)
    assert found.value == pytest.approx(np.abs(L[:, 1]).max())
    assert not claim.holds(found.value) and found.detail.startswith("|L_y| at ")
    assert claim.prefix_safe and claim.expected() == "≤ 1e-06 kg·m²/s"


@pytest.mark.parametrize("axes", ["xw", "", "xx"])
def test_bad_axes_of_a_momentum_claim_name_the_key(tmp_path, axes):
    path = _with_claims(
        tmp_path,
        f'\n[[expect.claims]]\nkind = "angular_momentum"\naxes = "{axes}"\nmax = 1.0\n'
        'controllers = ["hqp"]\n',
    )
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert err.value.key == "expect.claims[0].axes"
    assert "subset of 'xyz'" in str(err.value) or "a string" in str(err.value)


def test_a_run_without_steps_has_no_peak():
    scenario = load_scenario("cog_only_cop_limited")
    empty = Run(scenario, scenario.load_robot(), "hqp", "closed")
    assert momentum_summary(empty)["max_norm"] is None
    assert angular_momentum(empty).shape == (0, 3)
