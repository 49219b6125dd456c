"""Self-collision pairs (:mod:`scenarios.self_collision`): the distance, its Jacobian, rate and
drift against central finite differences on the manifold, and the parameters' validation.

The finite differences move along ``q(t) = q ⊕ t u`` (``pinocchio.integrate``), on which the
tangent velocity is constant: for ``u = v`` this is the motion with ``q̈ = 0``, so the second
derivative of the distance there is the drift. Each comparison's tolerance is the central
difference's error bound for this problem, truncation plus rounding (:func:`_tolerance`), with
the derivative bounds of :func:`_derivative_bounds`, not a number fitted to one machine.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from scenarios import Kinematics, Robot, Stack
from scenarios.errors import InvalidParameter, UnknownFrame
from scenarios.self_collision import CollisionPair, SelfCollision

from .helpers import random_state, robot_named, roundoff

# Frame pairs per robot: the two wrists, a hand and the trunk, a hand and the other forearm.
PAIRS = {
    "g1": [
        CollisionPair("left_wrist_yaw_link", "right_wrist_yaw_link", 0.04, 0.04),
        CollisionPair("right_rubber_hand", "torso_link", 0.05, 0.15),
        CollisionPair("left_rubber_hand", "pelvis", 0.05, 0.12),
        CollisionPair("left_rubber_hand", "right_elbow_link", 0.05, 0.0),
    ],
    "talos": [
        CollisionPair("arm_left_7_link", "arm_right_7_link", 0.06, 0.06),
        CollisionPair("gripper_right_base_link", "torso_2_link", 0.08, 0.2),
        CollisionPair("gripper_left_base_link", "base_link", 0.08, 0.15),
    ],
}
STATES = 4  # random (q, v) per robot
# The bounds stay below these (m/s per unit tangent step, m/s²), so that an error in J_d or in
# the drift's terms of that size fails: a state whose bound would blow up (centres about to
# coincide) makes the check fail, not pass vacuously.
SHARP_J, SHARP_DRIFT = 1e-6, 1e-4
SAFETY = 2.0  # factor on the truncation bound: the lever arms grow by O(h) along the step
# c_k ≥ ρ^{k−1}‖D^k‖·‖‖ at ‖x‖ = ρ, k = 2, 3, 4: the k-th derivative of s ↦ ‖x + s w‖ at s = 0
# (unit w) is at most 1, 2/√3 and 3 times ρ^{1−k} over all angles between x and w, and that
# diagonal maximum is the norm of the symmetric form (Banach 1938); 1, 3 and 15 bound them.
NORM = {2: 1.0, 3: 3.0, 4: 15.0}
H_MAX = 1e-3  # largest step the derivative bounds are taken over (s or unit tangent step)


def _spec(robot_name: str) -> tuple[Robot, SelfCollision]:
    robot = robot_named(robot_name)
    spec = SelfCollision(pairs=PAIRS[robot_name], safety=0.05)
    Stack(robot, [spec])
    return robot, spec


def _chain(kin: Kinematics, frame: int, u: np.ndarray) -> tuple[float, float, float]:
    """``(ω, V, L)`` of the frame's origin along ``q ⊕ t u``: ω = ‖u_base,ang‖ + Σ|u_j| over the
    revolute joints supporting the frame (a bound on any angular rate in the chain, rad/s), V =
    ‖u_base,lin‖ (m/s), L = the largest distance from a supporting joint to the origin (m)."""
    model = kin.model
    p = kin.placement(frame).translation
    omega = speed = lever = 0.0
    for j in model.supports[model.frames[frame].parentJoint][1:]:
        iv, kind = model.joints[j].idx_v, model.joints[j].shortname()
        if kind == "JointModelFreeFlyer":
            speed = float(np.linalg.norm(u[iv : iv + 3]))
            omega += float(np.linalg.norm(u[iv + 3 : iv + 6]))
        else:
            assert kind in ("JointModelRX", "JointModelRY", "JointModelRZ"), kind
            omega += abs(float(u[iv]))
        lever = max(lever, float(np.linalg.norm(kin.data.oMi[j].translation - p)))
    return omega, speed, lever


def _derivative_bounds(kin: Kinematics, fa: int, fb: int, u: np.ndarray, h: float):
    """Bounds on ``|f'''|`` and ``|f''''|`` on ``|t| ≤ h`` for ``f(t) = ‖r(q ⊕ t u)‖``,
    ``r = p_a − p_b``.

    A point carried by a chain of rotations has ``|p^(k)| ≤ (V + L ω) ω^{k−1}`` (k ≥ 1: each
    rotation rate ≤ ω acts on an arm ≤ L, the base's twist adds V), so ``|r^(k)| ≤ R_k`` with
    ``R_k`` the sum over both frames. Faà di Bruno with ``‖D^k‖·‖‖ ≤ c_k/ρ^{k−1}``
    (:data:`NORM`) and ``ρ ≥ ρ₀ − h R₁`` on the step gives
    ``|f'''| ≤ R₃ + 3c₂R₁R₂/ρ + c₃R₁³/ρ²`` and
    ``|f''''| ≤ R₄ + c₂(4R₁R₃ + 3R₂²)/ρ + 6c₃R₁²R₂/ρ² + c₄R₁⁴/ρ³``.
    """
    chains = [_chain(kin, f, u) for f in (fa, fb)]
    R = {k: sum((V + L * w) * w ** (k - 1) for w, V, L in chains) for k in range(1, 5)}
    rho0 = float(np.linalg.norm(kin.placement(fa).translation - kin.placement(fb).translation))
    rho = rho0 - h * R[1]
    assert rho > 0.5 * rho0, "the step reaches the coincident centres"
    c = NORM
    m3 = R[3] + 3 * c[2] * R[1] * R[2] / rho + c[3] * R[1] ** 3 / rho**2
    m4 = (
        R[4]
        + c[2] * (4 * R[1] * R[3] + 3 * R[2] ** 2) / rho
        + 6 * c[3] * R[1] ** 2 * R[2] / rho**2
        + c[4] * R[1] ** 4 / rho**3
    )
    return m3, m4, R[1]


def _tolerance(m3: float, rounding: float) -> tuple[float, float]:
    """Step and error bound of a central difference of a function with ``|g'''| ≤ m3``
    evaluated to ``± rounding``: error ≤ SAFETY·m3 h²/6 + rounding/h, least at
    ``h = (3 rounding / m3)^{1/3}``."""
    h = (3 * rounding / (SAFETY * m3)) ** (1 / 3)
    assert h <= H_MAX, h  # the bounds hold on |t| ≤ H_MAX
    return h, SAFETY * m3 * h * h / 6 + rounding / h


def _scale(kin: Kinematics, fa: int, fb: int, u: np.ndarray) -> float:
    """Magnitude (m) the rounding of a world position scales with: both origins' distances to
    the world origin plus their lever arms (an angle error ε|q| moves a point by ε|q|L)."""
    pos = sum(float(np.linalg.norm(kin.placement(f).translation)) for f in (fa, fb))
    return pos + sum(_chain(kin, f, u)[2] for f in (fa, fb))


def _states(robot, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(STATES):
        q, v = random_state(robot, rng)
        yield rng, q, v


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
def test_jacobian_and_rate_by_finite_differences(robot_name):
    """``J_d u = d/dt d(q ⊕ t u)`` for random tangent directions u, and ``ḋ = J_d v`` both as
    the derivative of d along v and as the product."""
    robot, spec = _spec(robot_name)
    model = robot.pin_model
    kin, kp, km = Kinematics(robot), Kinematics(robot), Kinematics(robot)
    for rng, q, v in _states(robot, 11):
        kin.update(q, v)
        prox = spec.proximities(kin)
        for u in (rng.normal(size=robot.nv), v):
            for i, (fa, fb) in enumerate(spec._fids):
                # Rounding of d: products along a chain of ≤ nq factors, each off by ε (Higham §3.1).
                rounding = roundoff(_scale(kin, fa, fb, u), n=model.nq)
                m3, _, _ = _derivative_bounds(kin, fa, fb, u, H_MAX)
                h, tol = _tolerance(m3, rounding)
                kp.update(pin.integrate(model, q, h * u), v)
                km.update(pin.integrate(model, q, -h * u), v)
                fd = (spec.proximities(kp)[i].distance - spec.proximities(km)[i].distance) / (2 * h)
                label = spec.labels[i]
                np.testing.assert_allclose(
                    fd, (prox[i].J @ u).item(), rtol=0, atol=tol, err_msg=label
                )
                assert tol < SHARP_J, (label, tol)
        for p in prox:
            size = float(np.abs(p.J).ravel() @ np.abs(v))
            np.testing.assert_allclose(
                p.rate, (p.J @ v).item(), rtol=0, atol=roundoff(size, n=robot.nv)
            )


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
def test_drift_by_finite_differences(robot_name):
    """With q̈ = 0 along ``q(t) = q ⊕ t v``: ``d̈ = d/dt ḋ(q(t), v)`` is the drift."""
    robot, spec = _spec(robot_name)
    model = robot.pin_model
    kin, kp, km = Kinematics(robot), Kinematics(robot), Kinematics(robot)
    for _, q, v in _states(robot, 12):
        kin.update(q, v)
        prox = spec.proximities(kin)
        for i, (fa, fb) in enumerate(spec._fids):
            _, m4, r1 = _derivative_bounds(kin, fa, fb, v, H_MAX)
            # Rounding of ḋ = nᵀ J_r v: the sum over nv columns of J_r (each off by the
            # position's rounding per unit rate) plus the direction n off by δd/ρ times |ṙ|.
            rho = float(
                np.linalg.norm(kin.placement(fa).translation - kin.placement(fb).translation)
            )
            scale = _scale(kin, fa, fb, v)
            rounding = roundoff(scale * float(np.abs(v).sum()) + r1 * scale / rho, n=model.nq)
            h, tol = _tolerance(m4, rounding)
            kp.update(pin.integrate(model, q, h * v), v)
            km.update(pin.integrate(model, q, -h * v), v)
            fd = (spec.proximities(kp)[i].rate - spec.proximities(km)[i].rate) / (2 * h)
            label = spec.labels[i]
            np.testing.assert_allclose(fd, prox[i].drift, rtol=0, atol=tol, err_msg=label)
            assert tol < SHARP_DRIFT, (label, tol)


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
def test_distance_is_centre_distance_minus_radii(robot_name):
    """``d = ‖p_a − p_b‖ − r_a − r_b`` from pinocchio's own frame placements, and the normal
    is the unit vector from b to a."""
    robot, spec = _spec(robot_name)
    model = robot.pin_model
    data = model.createData()
    kin = Kinematics(robot)
    for _, q, v in _states(robot, 13):
        kin.update(q, v)
        pin.framesForwardKinematics(model, data, q)
        for pair, p in zip(spec.pairs, spec.proximities(kin), strict=True):
            pa = data.oMf[robot.frame_id(pair.frame_a)].translation
            pb = data.oMf[robot.frame_id(pair.frame_b)].translation
            rho = float(np.linalg.norm(pa - pb))
            tol = roundoff(float(np.linalg.norm(pa) + np.linalg.norm(pb)), n=model.nq)
            assert p.frame == f"{pair.frame_a}|{pair.frame_b}"
            assert p.distance == pytest.approx(rho - pair.radius_a - pair.radius_b, rel=0, abs=tol)
            np.testing.assert_allclose(p.normal, (pa - pb) / rho, rtol=0, atol=2 * tol / rho)


def _one_line(err: pytest.ExceptionInfo) -> str:
    text = str(err.value)
    assert "\n" not in text and text
    return text


@pytest.mark.parametrize(
    "pairs",
    [[], (), "left_rubber_hand", None, [("left_rubber_hand", "pelvis")]],
    ids=["empty-list", "empty-tuple", "string", "none", "tuple-not-pair"],
)
def test_pairs_must_be_a_non_empty_list_of_pairs(pairs):
    with pytest.raises(InvalidParameter) as err:
        SelfCollision(pairs=pairs)
    assert err.value.key == "pairs"
    assert "non-empty list of CollisionPair" in _one_line(err)


def test_pair_frames_and_radii_are_checked():
    with pytest.raises(InvalidParameter) as err:
        CollisionPair("pelvis", "pelvis")
    assert err.value.key == "frame_b" and "another frame than frame_a" in _one_line(err)
    for key in ("radius_a", "radius_b"):
        for bad in (-0.01, math.nan, math.inf, True, "0.1"):
            with pytest.raises(InvalidParameter) as err:
                CollisionPair("pelvis", "torso_link", **{key: bad})
            assert err.value.key == key and ">= 0" in _one_line(err)
    assert CollisionPair("pelvis", "torso_link", 0, 0.0).radius_a == 0.0  # a point is a sphere
    with pytest.raises(InvalidParameter) as err:
        CollisionPair("", "torso_link")
    assert err.value.key == "name"
    _one_line(err)


@pytest.mark.parametrize("key", ["safety", "deceleration"])
@pytest.mark.parametrize("bad", [0.0, -0.05, math.nan, math.inf])
def test_safety_and_deceleration_must_be_positive(key, bad):
    with pytest.raises(InvalidParameter) as err:
        SelfCollision(pairs=[CollisionPair("pelvis", "torso_link")], **{key: bad})
    assert err.value.key == key and "> 0" in _one_line(err)


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
def test_unknown_frame_at_bind_names_pairs(robot_name):
    robot = robot_named(robot_name)
    good = PAIRS[robot_name][0]
    for pair in (
        CollisionPair(good.frame_a, "no_such_frame"),
        CollisionPair(good.frame_a + "x", good.frame_b),
    ):
        spec = SelfCollision(pairs=[good, pair])
        with pytest.raises(UnknownFrame) as err:
            spec.bind(robot)
        assert err.value.key == "pairs"
        _one_line(err)
        with pytest.raises(UnknownFrame) as err:
            Stack(robot, [SelfCollision(pairs=[good, pair])])
        assert err.value.key == "pairs"
        _one_line(err)
