"""The support-consistent effort criterion (scenarios.criteria): its torques are what the
supports need against gravity, its gradients match finite differences on the manifold, and
both controllers descend it identically."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import analytic
import hqp
from scenarios import (
    ComTask,
    EffortTask,
    Gains,
    Kinematics,
    PointContact,
    PositionTask,
    Stack,
    State,
    SurfaceContact,
    Target,
)
from scenarios.criteria import EffortCriterion
from scenarios.errors import InvalidInput, ScenarioError
from scenarios.toml_reader import load_scenario

from .helpers import robot_named
from .test_scenarios import MINIMAL


def _supports(robot, kind: str):
    soles = list(robot.soles)
    if kind == "surface_point":
        return [SurfaceContact(soles[0]), PointContact(soles[1])]
    return [SurfaceContact(f) for f in soles]


def _state(robot, rng, *, tilt: float = 0.2, spread: float = 0.1):
    q = robot.standing_configuration("stand")
    q[7:] += rng.normal(scale=spread, size=robot.n)
    q[3:7] = pin.Quaternion(pin.exp3(rng.normal(scale=tilt, size=3))).coeffs()
    return q


def _kin(robot, q):
    kin = Kinematics(robot)
    kin.update(q, np.zeros(robot.nv))
    return kin


@pytest.mark.parametrize("pose", ["stand", "crouch"])
def test_support_torques_are_what_the_soles_need(pose):
    """Least-norm τ with Sᵀτ + Jsᵀf = g: the analytic law's model then predicts q̈ = 0, the
    torques equal ((S Ns)ᵀ)⁺ Nsᵀ g (in the range of S Ns, no internal-force part), and on G1
    the knee needs −11.1 N·m standing (−26.1 crouched) where S·g says 1.25 (2.7)."""
    g1 = robot_named("g1")
    contacts = _supports(g1, "double")
    q = g1.standing_configuration(pose)
    kin = _kin(g1, q)
    tau = EffortCriterion(g1, np.ones(g1.n), supports=contacts).torques(kin)
    gravity = EffortCriterion(g1, np.ones(g1.n), model="gravity").torques(kin)
    ctrl = analytic.NullSpaceController(g1)
    ctrl.kin.update(q, np.zeros(g1.nv))
    support = ctrl.support([c.bind(g1) for c in contacts])
    assert np.abs(support.qdd(tau)).max() < 1e-9
    nv, n = g1.nv, g1.n
    SNs = support.Ns[nv - n :, :]
    np.testing.assert_allclose(tau, np.linalg.pinv(SNs.T) @ support.Ns.T @ kin.gravity, atol=1e-9)
    knee = g1.joint_index("left_knee_joint")
    expected = {"stand": (-11.1, 1.25), "crouch": (-26.1, 2.7)}[pose]
    assert tau[knee] == pytest.approx(expected[0], abs=0.05)
    assert gravity[knee] == pytest.approx(expected[1], abs=0.01)


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
@pytest.mark.parametrize("support", ["double", "surface_point"])
def test_support_gradients_match_finite_differences(robot_name, support):
    """∇_q V (all nv tangent directions, base included) against central differences with
    pin.integrate; the actuated gradient γ gives the same rate along every motion the supports
    allow, and lies in the range of those motions' joint parts."""
    robot = robot_named(robot_name)
    rng = np.random.default_rng(hash((robot_name, support)) % 2**32)
    weights = rng.uniform(0.5, 1.5, robot.n)
    criterion = EffortCriterion(robot, weights, supports=_supports(robot, support))
    q = _state(robot, rng)
    kin = _kin(robot, q)
    grad = criterion.tangent_gradient(kin)
    eps = 1e-6

    def rate(dq: np.ndarray) -> float:
        up = criterion.potential(_kin(robot, pin.integrate(robot.pin_model, q, eps * dq)))
        down = criterion.potential(_kin(robot, pin.integrate(robot.pin_model, q, -eps * dq)))
        return (up - down) / (2 * eps)

    fd = np.array([rate(e) for e in np.eye(robot.nv)])
    assert np.abs(grad - fd).max() < 1e-6 * (1 + np.abs(fd).max())
    gamma = criterion.gradient(kin)
    Z = criterion.consistent_directions(kin)
    SZ = Z[robot.nv - robot.n :, :]
    for _ in range(3):
        dq = Z @ rng.normal(size=Z.shape[1])  # a motion the supports allow
        assert gamma @ dq[6:] == pytest.approx(rate(dq), rel=1e-5, abs=1e-9)
    inside = SZ @ np.linalg.lstsq(SZ, gamma, rcond=None)[0]
    assert np.abs(inside - gamma).max() < 1e-9 * (1 + np.abs(gamma).max())


def test_both_controllers_descend_the_support_effort_identically():
    """The criterion is shared: the analytic law and the QP cascade (no inequality) give the
    same command with the support effort as a posture."""
    g1 = robot_named("g1")
    contacts = _supports(g1, "double")
    rng = np.random.default_rng(5)

    def stack():
        return Stack(
            g1,
            [
                ComTask("com", axes="xy", priority=1, target=Target(relative=(0.01, 0.0))),
                PositionTask(
                    "hand",
                    frame="right_rubber_hand",
                    priority=2,
                    target=Target(relative=(0.05, 0, 0)),
                ),
                EffortTask(
                    "effort", priority=3, gains=Gains(kp=2000.0, kv=20.0), supports=contacts
                ),
            ],
            contacts,
        )

    ana = analytic.NullSpaceController(g1)
    cascade = hqp.HQPController(g1)
    for _ in range(3):
        state = State(
            _state(g1, rng, tilt=0.05, spread=0.05), rng.normal(scale=0.3, size=g1.nv), 0.0
        )
        a, h = ana.compute(state, stack()), cascade.compute(state, stack().with_constraints(()))
        assert h.failure is None
        assert np.abs(a.tau - h.tau).max() < 1e-6 * (1 + np.abs(a.tau).max())


def test_effort_acceleration_saturation_scales_the_descent():
    """amax is α_max of (4.55)-(4.56): α_ref = ν_a α_des with ν_a = min(1, α_max/‖α_des‖),
    the direction kept; below the bound the reference is unchanged."""
    g1 = robot_named("g1")
    contacts = _supports(g1, "double")
    rng = np.random.default_rng(7)
    kin = Kinematics(g1)
    kin.update(_state(g1, rng, tilt=0.0, spread=0.1), rng.normal(scale=0.5, size=g1.nv))

    def a_ref(amax):
        gains = Gains(kp=2000.0, kv=20.0, vmax=30.0, amax=amax)
        task = EffortTask("effort", gains=gains, supports=contacts)
        task.bind(g1)
        return task.evaluate(kin, 0.0).a_ref

    free = a_ref(None)
    norm = float(np.linalg.norm(free))
    capped = a_ref(0.5 * norm)
    assert np.linalg.norm(capped) == pytest.approx(0.5 * norm, rel=1e-12)
    assert np.allclose(capped, 0.5 * free, rtol=1e-12, atol=0.0)
    assert np.array_equal(a_ref(2.0 * norm), free)


def test_effort_models_and_supports_are_checked(tmp_path):
    g1 = robot_named("g1")
    with pytest.raises(InvalidInput, match="needs the contacts"):
        EffortTask("effort").bind(g1)
    with pytest.raises(InvalidInput, match="one of"):
        EffortTask("effort", model="spent", supports=_supports(g1, "double")).bind(g1)
    EffortTask("effort", model="gravity").bind(g1)  # S·g needs no supports
    base = MINIMAL + '\n[[tasks]]\nname = "effort"\nkind = "effort"\npriority = 2\n'
    for extra, key in (('model = "spent"', "model"), ('supports = ["right_foot"]', "supports")):
        path = tmp_path / "effort.toml"
        path.write_text(base + extra + "\n")
        with pytest.raises(ScenarioError) as err:
            load_scenario(path)
        assert err.value.key == f"tasks[1].{key}"
    path.write_text(base)
    task = load_scenario(path).build_stack(g1).task("effort")
    assert task.model == "support" and [c.frame for c in task.supports] == ["left_ankle_roll_link"]
