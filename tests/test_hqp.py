"""The hierarchical QP controller: backends agree, inequalities hold, bad input is named."""

from __future__ import annotations

import copy
import functools
import warnings

import numpy as np
import pytest

import hqp
from hqp.solvers import ALONE_INACCURATE, cascade_solvers
from scenarios import (
    ComTask,
    Gains,
    JointLimitsTask,
    OrientationTask,
    PositionTask,
    PostureTask,
    Simulator,
    Stack,
    State,
    SurfaceContact,
    Target,
)
from scenarios.contacts import cop_margin, friction_usage
from scenarios.errors import InvalidInput, UnknownFrame
from scenarios.goals import Trajectory

from .helpers import limits, random_state, robot_named

warnings.filterwarnings("ignore", message="Converted matrix")

HAND = {"g1": "right_wrist_yaw_link", "talos": "arm_right_7_link"}
TORSO = {"g1": "torso_link", "talos": "torso_2_link"}
SOLVERS = cascade_solvers()  # per-level QP backends of the cascade


def four_level_stack(robot, *, friction=1.0, com=(0.0, 0.0), kp=100.0, min_force=0.0):
    """COG xy p1, right-hand position p2, torso orientation p3, posture p4, two feet."""
    tasks = [
        ComTask("com", axes="xy", priority=1, target=Target(relative=com), gains=Gains(kp=kp)),
        PositionTask(
            "hand", frame=HAND[robot.name], priority=2, target=Target(relative=(0.05, -0.05, 0.1))
        ),
        OrientationTask("torso", frame=TORSO[robot.name], priority=3),
        PostureTask("posture", priority=4, pose="stand"),
    ]
    contacts = [SurfaceContact(f, friction=friction, min_force=min_force) for f in robot.soles]
    return Stack(robot, tasks, contacts)


def standing(robot):
    return State(robot.standing_configuration("stand"), np.zeros(robot.nv), 0.0)


def rel(a, b):
    return float(np.linalg.norm(a - b) / (1.0 + np.linalg.norm(b)))


# -- backends ---------------------------------------------------------------------------------
def test_available_solvers_lists_the_hierarchical_solver_then_the_cascade_backends():
    names = hqp.available_solvers()
    assert names[0] == "hidaqp" and names[1] == "proxqp"
    assert {"quadprog", "osqp", "daqp"} <= set(names)


def test_unknown_solver_lists_the_installed_ones():
    g1 = robot_named("g1")
    with pytest.raises(hqp.SolverNotFound) as err:
        hqp.HQPController(g1, solver="gurobix")
    message = str(err.value)
    assert "gurobix" in message and "proxqp" in message and "pip install qpsolvers[" in message
    assert set(err.value.valid) == set(hqp.available_solvers())


@pytest.mark.parametrize(
    ("solver", "settings"),
    [("proxqp", {"eps_absolute": 1e-9}), ("proxqp", {"eps_abs": -1.0}), ("osqp", {"max_iter": -3})],
)
def test_bad_solver_settings_are_rejected(solver, settings):
    with pytest.raises(InvalidInput):
        hqp.HQPController(robot_named("g1"), solver=solver, solver_settings=settings)


@functools.cache
def _reference(robot_name: str, case: str, *, torsion: bool = True, support: bool = True):
    robot = robot_named(robot_name)
    stack = _case_stack(robot, case).with_constraints(limits(torsion=torsion, support=support))
    opts = hqp.HQPOptions(hierarchy="strict", active_set_guess=False)
    return hqp.HQPController(robot, solver="quadprog", options=opts).compute(standing(robot), stack)


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
@pytest.mark.parametrize("case", ["friction", "stiff"])
@pytest.mark.parametrize("solver", SOLVERS)
def test_backends_agree_with_the_default_fallback(solver, case, robot_name):
    """The default options (quadprog refines what the backend's active set gets wrong, the
    active-set guess is off so that the backend is called): every backend agrees."""
    robot = robot_named(robot_name)
    opts = hqp.HQPOptions(hierarchy="strict", active_set_guess=False)
    cmd = hqp.HQPController(robot, solver=solver, options=opts).compute(
        standing(robot), _case_stack(robot, case)
    )
    ref = _reference(robot_name, case)
    assert cmd.failure is None, cmd.failure
    assert rel(cmd.qdd, ref.qdd) < 1e-5 and rel(cmd.tau, ref.tau) < 1e-5


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
@pytest.mark.parametrize("case", ["friction", "stiff"])
@pytest.mark.parametrize("solver", ["hidaqp", "proxqp"])
def test_strict_hierarchy_equals_the_reference_cascade(case, robot_name, solver):
    """The one-call hierarchical solver and the cascade with its active-set guesses agree
    with the exact quadprog cascade, on the contacts' own rows. The COG level of these cases
    is beyond what the soles give: the support's rows (hqp.families.support) block it, and on
    Talos the lower levels then sit on a degenerate vertex where the one-call point is
    polished 3e-7 short of the hand level; the levels' optima with those rows are compared
    in tests/test_support.py."""
    robot = robot_named(robot_name)
    opts = hqp.HQPOptions(hierarchy="strict")
    ctrl = hqp.HQPController(robot, solver=solver, options=opts)
    cmd = ctrl.compute(
        standing(robot), _case_stack(robot, case).with_constraints(limits(support=False))
    )
    ref = _reference(robot_name, case, support=False)
    assert cmd.failure is None
    assert rel(cmd.qdd, ref.qdd) < 1e-6
    if not _degenerate_internal_forces(robot_name, case):
        assert rel(cmd.tau, ref.tau) < 1e-6


def _degenerate_internal_forces(robot_name: str, case: str) -> bool:
    """Talos's low-friction cases pin the internal forces (the ‖τ‖² level) at a degenerate
    vertex of the friction, CoP and yaw rows: the cascade's 1e-7 bound relaxation gives a
    torque-level residual of 116.5 N·m, 1e-9 gives 123.6, 1e-11 139.7 and the one-call solve
    (no relaxation) 141.0, with the same q̈ to 1e-7. Those τ are not comparable; q̈ is."""
    return robot_name == "talos" and case in ("friction", "stiff")


def _case_stack(robot, case):
    if case == "inactive":
        return four_level_stack(robot)
    if case == "friction":  # friction and CoP rows active
        return four_level_stack(robot, friction=0.3, com=(0.01, 0.0))
    return four_level_stack(robot, friction=0.1, com=(0.01, 0.0))  # "stiff"


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
@pytest.mark.parametrize("case", ["inactive", "friction", "stiff"])
@pytest.mark.parametrize("solver", SOLVERS)
def test_backends_agree(solver, case, robot_name):
    if case in ALONE_INACCURATE.get(solver, ()):
        pytest.skip(
            f"{solver} alone cannot solve the thin lower levels of this case accurately "
            "(see test_backends_agree_with_the_default_fallback)"
        )
    robot = robot_named(robot_name)
    ref = _reference(robot_name, case, torsion=False, support=False)
    # No active-set guess and no fallback: every inequality level goes to this backend. The
    # yaw rows of the wrench cone and the support's rows are off: where they meet the
    # friction and CoP rows the active set is degenerate, and only the exact refinement
    # settles the last levels (ProxQP alone stops at max_iter or 2e-2 away in ‖τ‖²; 1e-4 in
    # q̈ on Talos's stiff case with the support's rows); the default options are checked on
    # them in test_backends_agree_with_the_default_fallback.
    opts = hqp.HQPOptions(
        hierarchy="strict",
        active_set_guess=False,
        fallback_solver=None,
    )
    ctrl = hqp.HQPController(robot, solver=solver, options=opts)
    stack = _case_stack(robot, case).with_constraints(limits(torsion=False, support=False))
    cmd = ctrl.compute(standing(robot), stack)
    if case != "inactive":
        assert any(lv.method.startswith("qp") for lv in ctrl.last.levels)
    assert cmd.failure is None, cmd.failure
    assert rel(cmd.qdd, ref.qdd) < 1e-5
    if not _degenerate_internal_forces(robot_name, case):
        assert rel(cmd.tau, ref.tau) < 1e-5
    if case != "inactive" and robot_name == "g1":
        assert any("friction" in a or "cop" in a for a in cmd.active)


# -- the cascade ------------------------------------------------------------------------------
@pytest.mark.parametrize("robot_name", ["g1", "talos"])
def test_fast_path_equals_full_cascade(robot_name):
    """The closed-form fast path (no inequality violated) is the cascade's optimum."""
    robot = robot_named(robot_name)
    rng = np.random.default_rng(3)
    feet = [SurfaceContact(f) for f in robot.soles]
    for contacts in (feet, feet[:1], [], feet):
        q, v = random_state(robot, rng, speed=0.3)
        loose = limits(torque=False, joint_position=False)
        stack = Stack(robot, four_level_stack(robot).tasks, contacts, constraints=loose)
        fast = hqp.HQPController(robot)
        slow = hqp.HQPController(robot, options=hqp.HQPOptions(fast_path=False))
        a = fast.compute(State(q, v, 0.0), stack)
        b = slow.compute(State(q, v, 0.0), stack)
        if fast.last.path != "fast":
            continue  # an inequality is violated: both are the full cascade
        assert rel(a.qdd, b.qdd) < 1e-6
        assert rel(a.tau, b.tau) < 1e-6


def test_corner_forces_match_the_wrench_model_when_nothing_binds():
    g1 = robot_named("g1")
    stack = four_level_stack(g1)
    a = hqp.HQPController(g1).compute(standing(g1), stack)
    b = hqp.HQPController(g1, options=hqp.HQPOptions(contact_model="corners")).compute(
        standing(g1), stack
    )
    assert rel(b.qdd, a.qdd) < 1e-8
    assert rel(b.tau, a.tau) < 1e-8
    for frame in a.contact_wrenches:
        assert rel(b.contact_wrenches[frame], a.contact_wrenches[frame]) < 1e-8


def test_weighted_mode_runs_and_respects_the_cone():
    g1 = robot_named("g1")
    stack = four_level_stack(g1, friction=0.3, com=(0.01, 0.0))
    cmd = hqp.HQPController(g1, options=hqp.HQPOptions(mode="weighted")).compute(
        standing(g1), stack
    )
    assert cmd.failure is None
    _check_contacts(g1, stack, cmd)
    assert [lv.priority for lv in cmd.levels][:5] == [0, 1, 2, 3, 4]


# -- inequalities -----------------------------------------------------------------------------
def _check_contacts(robot, stack, cmd, rtol=1e-5):
    from scenarios import Kinematics

    kin = Kinematics(robot)
    st = standing(robot)
    kin.update(st.q, st.v)
    for c in stack.contacts:
        w = cmd.contact_wrenches[c.frame]
        R = kin.placement(robot.frame_id(c.frame)).rotation
        n = R[:, 2]
        fn = float(n @ w[:3])
        tol = rtol * (1.0 + abs(fn))  # the QP bounds are relaxed by ~1e-7 relative
        assert fn >= c.min_force - tol
        f_local = R.T @ w[:3]
        # Inside the 4-facet pyramid inscribed in the cone: |f_x|, |f_y| ≤ μ cos(π/4) f_n.
        limit = c.friction * np.cos(np.pi / 4) * fn
        assert abs(f_local[0]) <= limit + tol and abs(f_local[1]) <= limit + tol
        assert friction_usage(c, w, n) <= 1.0 + rtol
        assert cop_margin(c, w, R) >= -rtol


@pytest.mark.parametrize("contact_model", ["wrench", "corners"])
def test_low_friction_forces_stay_in_the_cone_and_higher_levels_degrade(contact_model):
    """A CoM acceleration the floor cannot provide: the unconstrained (analytic-equivalent)
    solution leaves the friction cone, the HQP keeps it and gives up on lower levels."""
    g1 = robot_named("g1")
    stack = four_level_stack(g1, friction=0.05, com=(0.02, 0.0), kp=400.0, min_force=10.0)
    free = hqp.HQPController(g1)
    unconstrained = free.compute(standing(g1), stack.with_constraints(()))
    usage = [
        friction_usage(c, unconstrained.contact_wrenches[c.frame], np.array([0.0, 0.0, 1.0]))
        for c in stack.contacts
    ]
    assert max(usage) > 1.0  # the analytic torques would slip
    ctrl = hqp.HQPController(g1, options=hqp.HQPOptions(contact_model=contact_model))
    cmd = ctrl.compute(standing(g1), stack)
    assert cmd.failure is None, cmd.failure
    assert np.all(np.isfinite(cmd.tau))
    _check_contacts(g1, stack, cmd)
    assert np.all(np.abs(cmd.tau) <= g1.effort_limit + 1e-6)
    com = cmd.level("com")
    assert com.residuals["com"] > 1e-3  # degraded, not solved exactly...
    strict = hqp.HQPController(
        g1, options=hqp.HQPOptions(contact_model=contact_model, hierarchy="strict")
    ).compute(standing(g1), stack)
    best = strict.level("com").residuals["com"]
    assert best < np.linalg.norm(com.a_ref)  # ...the strict optimum better than nothing,
    # the robust one within its tolerance of it (hqp.robust): the friction the floor gives at
    # nominal load (hqp.families.support) is far smaller than 30 % of what the COG misses.
    relaxation = hqp.HQPOptions().robust_relaxation
    assert com.residuals["com"] <= (1.0 + relaxation) * best * (1.0 + 1e-6)
    assert any("friction" in a for a in cmd.active)


def test_torque_limits_hold_when_a_task_asks_for_more():
    g1 = robot_named("g1")
    wrist = ["right_wrist_pitch_joint", "right_wrist_yaw_joint", "right_wrist_roll_joint"]
    tasks = [
        ComTask("com", axes="xy", priority=1),
        PostureTask(
            "wrist",
            joints=wrist,
            priority=2,
            target=Target(relative=(1.0, 1.0, 1.0)),
            gains=Gains(kp=1000.0),
        ),
        PostureTask("posture", priority=3, pose="stand"),
    ]
    stack = Stack(g1, tasks, [SurfaceContact(f) for f in g1.soles])
    loose = stack.with_constraints(limits(joint_position=False, joint_velocity=False))
    cmd = hqp.HQPController(g1).compute(standing(g1), loose)
    assert cmd.failure is None
    assert np.all(np.abs(cmd.tau) <= g1.effort_limit * (1 + 1e-7) + 1e-7)
    assert any(a.endswith(":tau_max") or a.endswith(":tau_min") for a in cmd.active)
    free = hqp.HQPController(g1).compute(standing(g1), stack.with_constraints(()))
    assert np.any(np.abs(free.tau) > g1.effort_limit)


def test_joint_bounds_are_viable():
    """Del Prete's bounds: from any state inside the limits, applying the upper bound keeps
    q and v inside them and decelerating at ā from there stops before the limit."""
    rng = np.random.default_rng(1)
    n = 200
    q_min, q_max, v_max = -np.ones(n), np.ones(n), 5.0 * np.ones(n)
    q = rng.uniform(-0.99, 0.99, n)
    v = rng.uniform(-3, 3, n)
    dt, a_bar = 0.002, 20.0
    lo, up, _, _ = hqp.joint_acceleration_bounds(
        q, v, q_min, q_max, v_max, dt=dt, max_deceleration=a_bar
    )
    assert np.all(lo <= up)
    for a in (lo, up):
        v1 = v + dt * a
        q1 = q + dt * v + dt * dt * a
        assert np.all(q1 <= q_max + 1e-12) and np.all(q1 >= q_min - 1e-12)
    # From a viable state (it can stop before the limit), the bound keeps it viable.
    viable = (v <= 0) | (v * v <= 2 * a_bar * (q_max - q - dt * v))
    v1 = v + dt * up
    q1 = q + dt * v + dt * dt * up
    ok = (v1 <= 0) | (v1 * v1 <= 2 * a_bar * (q_max - q1) + 1e-9)
    assert viable.sum() > 50 and np.all(ok[viable])
    assert np.all(v + dt * up <= v_max + 1e-12) and np.all(v + dt * lo >= -v_max - 1e-12)


def _del_prete_reference(q, v, q_min, q_max, v_max, dt, a_bar, c):
    """Del Prete's three bounds (RA-L 2018) as whole arrays: ``(candidates_lo,
    candidates_hi)``, one row per family (position, velocity, viability)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        h = c * dt * dt
        pos = ((q_min - q - dt * v) / h, (q_max - q - dt * v) / h)
        vel = ((-v_max - v) / dt, (v_max - v) / dt)
        roots = []
        for sign, D in ((1.0, q_max - q - dt * v), (-1.0, q - q_min + dt * v)):
            b = 2 * sign * dt * v + 2 * a_bar * h
            disc = b * b - 4 * dt * dt * (v * v - 2 * a_bar * D)
            root = np.where(
                disc >= 0, (-b + np.sqrt(np.maximum(disc, 0))) / (2 * dt * dt), -v / dt * sign
            )
            roots.append(np.where(np.isfinite(D), sign * root, sign * np.inf))
    return np.vstack([pos[0], vel[0], roots[1]]), np.vstack([pos[1], vel[1], roots[0]])


def test_joint_bounds_match_del_prete_s_formulas_and_name_the_binding_family():
    """The compiled bounds are the tightest of the three families (the position one where
    they conflict), and the family named is the one that binds."""
    rng = np.random.default_rng(2)
    n = 400
    q_min, q_max = -np.ones(n), np.ones(n)
    q_max[:20] = np.inf  # no upper limit
    v_max = rng.uniform(1.0, 6.0, n)
    q = rng.uniform(-1.05, 1.05, n)  # a few outside their limits: conflicting bounds
    v = rng.uniform(-6, 6, n)
    dt, a_bar, c = 0.002, 20.0, 0.5
    lo, up, fam_lo, fam_hi = hqp.joint_acceleration_bounds(
        q, v, q_min, q_max, v_max, dt=dt, max_deceleration=a_bar, position_factor=c
    )
    L, U = _del_prete_reference(q, v, q_min, q_max, v_max, dt, a_bar, c)
    want_lo, want_up = L.max(axis=0), U.min(axis=0)
    ok = want_lo <= want_up
    assert 0 < ok.sum() < n
    assert np.allclose(lo[ok], want_lo[ok], rtol=1e-12, atol=0)
    assert np.allclose(up[ok], want_up[ok], rtol=1e-12, atol=0)
    cols = np.flatnonzero(ok)
    assert np.array_equal(fam_lo[ok], np.where(np.isfinite(want_lo[ok]), L[:, ok].argmax(0), -1))
    assert np.array_equal(fam_hi[ok], np.where(np.isfinite(want_up[ok]), U[:, ok].argmin(0), -1))
    assert np.all(fam_hi[cols[cols < 20]] != 0)  # no position bound without a limit
    bad = ~ok  # position wins: one value inside the position interval
    assert (
        np.array_equal(lo[bad], up[bad]) and np.all(fam_lo[bad] == 0) and np.all(fam_hi[bad] == 0)
    )
    assert np.all(lo[bad] >= L[0, bad]) and np.all(lo[bad] <= U[0, bad])


@pytest.mark.slow
def test_closed_loop_joint_never_crosses_its_limits():
    """MuJoCo, G1 standing, the posture drives the right elbow toward 3 rad (limit 2.09)
    with a velocity limit lowered to 3 rad/s: neither limit is crossed."""
    g1 = robot_named("g1")
    robot = copy.copy(g1)
    j = robot.joint_index("right_elbow_joint")
    robot.v_max = g1.v_max.copy()
    robot.v_max[j] = 3.0
    sim = Simulator(robot, timestep=0.002)
    q0 = robot.standing_configuration("stand")
    sim.reset(q0)
    tasks = [
        ComTask("com", axes="xy", priority=1),
        PostureTask("posture", priority=2, pose={"right_elbow_joint": 3.0}, gains=Gains(kp=400.0)),
    ]
    stack = Stack(robot, tasks, [SurfaceContact(f) for f in robot.soles])
    ctrl = hqp.HQPController(robot, options=hqp.HQPOptions(dt=sim.dt))
    qs, vs, seen = [], [], set()
    for _ in range(500):
        cmd = ctrl.compute(sim.state, stack)
        assert cmd.failure is None
        seen.update(cmd.active)
        sim.step(cmd.tau)
        qs.append(sim.state.q[7 + j])
        vs.append(sim.state.v[6 + j])
    assert max(qs) <= robot.q_max[j] + 1e-6
    assert max(np.abs(vs)) <= robot.v_max[j] * 1.01
    assert max(qs) > robot.q_max[j] - 0.01  # it did get there
    assert "right_elbow_joint:position_upper" in seen
    assert any(a.startswith("right_elbow_joint:") and "upper" in a for a in seen)
    assert abs(sim.state.q[2] - q0[2]) < 0.02  # still standing


# -- failures and bad input -------------------------------------------------------------------
def test_infeasible_level_zero_raises_or_keeps_higher():
    g1 = robot_named("g1")
    stack = four_level_stack(g1, min_force=5000.0)  # 10 kN on the floor: beyond every torque
    with pytest.raises(hqp.LevelInfeasible) as err:
        hqp.HQPController(g1, on_failure="raise").compute(standing(g1), stack)
    assert err.value.level == 0 and err.value.status
    cmd = hqp.HQPController(g1).compute(standing(g1), stack)
    assert cmd.failure is not None and "level 0" in cmd.failure
    assert np.all(np.isfinite(cmd.tau)) and np.all(np.abs(cmd.tau) <= g1.effort_limit)


def test_nan_state_is_invalid_input():
    g1 = robot_named("g1")
    st = standing(g1)
    q = st.q.copy()
    q[9] = np.nan
    with pytest.raises(InvalidInput, match="NaN"):
        hqp.HQPController(g1).compute(State(q, st.v, 0.0), four_level_stack(g1))


class _NaNTrajectory(Trajectory):
    """A user trajectory that goes wrong at run time (Sine/Waypoints reject NaN up front)."""

    dim = 2

    def sample(self, t):
        return np.array([np.nan, 0.0]), np.zeros(2), np.zeros(2)


def test_nan_reference_names_the_task():
    g1 = robot_named("g1")
    tasks = [ComTask("com", axes="xy", priority=1, trajectory=_NaNTrajectory())]
    stack = Stack(g1, tasks, [SurfaceContact(f) for f in g1.soles])
    with pytest.raises(InvalidInput, match="com"):
        hqp.HQPController(g1).compute(State(standing(g1).q, standing(g1).v, 0.1), stack)


def test_stack_without_tasks_gives_the_passive_command():
    """No motion task: Γ is a sum over no level (dissertation 3.30), τ = 0, in both
    controllers (hqp's regularization levels select the passive motion)."""
    g1 = robot_named("g1")
    for tasks in ([], [JointLimitsTask()]):
        stack = Stack(g1, tasks, [SurfaceContact(f) for f in g1.soles])
        cmd = hqp.HQPController(g1).compute(standing(g1), stack)
        assert cmd.failure is None
        assert np.abs(cmd.tau).max() < 1e-9


def test_contact_frame_not_on_the_robot():
    g1 = robot_named("g1")
    with pytest.raises(UnknownFrame, match="left_ankle_roll_link"):  # the sole frames
        Stack(g1, [PostureTask("posture")], [SurfaceContact("no_such_foot")])


def test_a_stack_of_another_robot_is_a_stack_mismatch():
    from scenarios.errors import StackMismatch

    g1, talos = robot_named("g1"), robot_named("talos")
    stack = Stack(talos, [PostureTask("posture")], [SurfaceContact(f) for f in talos.soles])
    with pytest.raises(StackMismatch):
        hqp.HQPController(g1).compute(standing(g1), stack)


def test_reports_name_levels_and_never_nan():
    g1 = robot_named("g1")
    cmd = hqp.HQPController(g1).compute(standing(g1), four_level_stack(g1))
    assert cmd.failure is None
    assert [lv.priority for lv in cmd.levels] == [0, 1, 2, 3, 4, 5, 6]
    assert cmd.level("hand").rank == 3 and cmd.level("posture").rank == 15
    assert cmd.levels[-2].tasks == ("gauss_energy",) and cmd.levels[-1].tasks == ("torque",)
    for lv in cmd.levels[1:]:
        assert lv.singular_values.size and lv.rank_threshold > 0
    assert np.all(np.isfinite(cmd.tau)) and set(cmd.contact_wrenches) == set(g1.soles)
    # Holding the posture: the feet carry the weight.
    stack = Stack(g1, [PostureTask("posture")], [SurfaceContact(f) for f in g1.soles])
    cmd = hqp.HQPController(g1).compute(standing(g1), stack)
    fz = sum(w[2] for w in cmd.contact_wrenches.values())
    assert abs(fz - g1.mass * 9.81) / (g1.mass * 9.81) < 0.05


def test_obstacle_distance_is_kept():
    """The hand is driven into a sphere: the obstacle row binds and the predicted distance
    one step ahead stays above the safety margin."""
    from scenarios import Kinematics, ObstacleTask, Sphere

    g1 = robot_named("g1")
    st = standing(g1)
    kin = Kinematics(g1)
    kin.update(st.q, st.v)
    hand = kin.placement(g1.frame_id(HAND["g1"])).translation
    sphere = Sphere(centre=tuple(hand + [0.0, 0.0, 0.15]), radius=0.05)
    tasks = [
        ComTask("com", axes="xy", priority=1),
        PositionTask(
            "hand",
            frame=HAND["g1"],
            priority=2,
            target=Target(relative=(0.0, 0.0, 0.3)),
            gains=Gains(kp=400.0),
        ),
        PostureTask("posture", priority=3, pose="stand"),
        ObstacleTask("ball", frames=[HAND["g1"]], sphere=sphere, safety=0.05, deceleration=0.5),
    ]
    stack = Stack(g1, tasks, [SurfaceContact(f) for f in g1.soles])
    v = np.zeros(g1.nv)
    # A small ā: the viability bound on d̈ binds before the position one. Strict: the hand
    # level is blocked by the row, and the robust hierarchy would relax it away from the ball.
    opts = hqp.HQPOptions(hierarchy="strict")
    cmd = hqp.HQPController(g1, options=opts).compute(State(st.q, v, 0.0), stack)
    assert cmd.failure is None
    assert any(a.startswith("ball:") for a in cmd.active)
    prox = tasks[-1].proximities(kin, 0.0)[0]
    dd = float(prox.J[0] @ cmd.qdd + prox.drift)
    dt = opts.dt
    assert prox.distance + dt * prox.rate + dt * dt * dd >= 0.05 - 1e-9
    assert cmd.level("hand").residuals["hand"] > 1.0  # the hand task gives way


def test_proxqp_warm_start_modes_agree_over_steps():
    g1 = robot_named("g1")
    stack = four_level_stack(g1, friction=0.3, com=(0.01, 0.0))
    q = standing(g1).q
    out = {}
    for mode in ("projected", "previous"):
        ctrl = hqp.HQPController(g1, solver_settings={"warm_start": mode})
        cmds = []
        for k in range(3):
            v = np.zeros(g1.nv)
            v[6:] = 0.01 * k
            cmds.append(ctrl.compute(State(q, v, 0.002 * k), stack))
        out[mode] = cmds
    for a, b in zip(out["projected"], out["previous"], strict=True):
        assert a.failure is None and b.failure is None
        assert rel(a.tau, b.tau) < 1e-6
