"""Inequality tasks at any level (bound tasks): the spec, the analytic law leaving them out,
hqp's solvers against an independent lexicographic solve, and G1 stacks where they bind."""

from __future__ import annotations

import textwrap
from types import SimpleNamespace

import clarabel
import numpy as np
import pytest
import scipy.linalg as sla
from scipy import sparse

import analytic
import hqp
from compare.harness import compare_runs
from compare.outputs import summarize
from hqp.cascade import Cascade
from hqp.hidaqp import HierarchicalDaqp
from hqp.hierarchy import reduce
from hqp.inequalities import Inequalities
from hqp.solvers import make_backend
from scenarios import (
    Bound,
    ComTask,
    Gains,
    Kinematics,
    OrientationTask,
    PositionTask,
    PostureTask,
    Simulator,
    Stack,
    State,
    SurfaceContact,
    Target,
)
from scenarios.errors import InvalidParameter, ScenarioError
from scenarios.toml_reader import load_scenario

from .helpers import robot_named, roundoff

INF = np.inf
HAND = "right_wrist_yaw_link"
ELBOW = "right_elbow_joint"


# -- the spec ---------------------------------------------------------------------------------
def test_a_bound_task_asks_for_nothing_inside_its_interval(g1):
    kin = Kinematics(g1)
    q = g1.standing_configuration("stand")
    kin.update(q, np.zeros(g1.nv))
    z = kin.placement(g1.frame_id(HAND)).translation[2]
    above = PositionTask("above", frame=HAND, bound=Bound(lower=(-INF, -INF, z - 0.1)))
    below = PositionTask("below", frame=HAND, bound=Bound(upper=(INF, INF, z - 0.1)))
    Stack(g1, [above, below])
    inside, outside = above.evaluate(kin, 0.0), below.evaluate(kin, 0.0)
    assert inside.is_bound and above.is_bound
    assert np.all(inside.a_ref == 0) and np.all(inside.error == 0)
    assert np.allclose(outside.error, [0.0, 0.0, -0.1])  # x_des − x: 10 cm above its interval
    assert outside.x_des[2] == pytest.approx(z - 0.1)
    assert np.all(np.isneginf(outside.lower)) and outside.upper[2] == pytest.approx(z - 0.1)
    assert not ComTask("com").evaluate(kin, 0.0).is_bound


@pytest.mark.parametrize(
    ("build", "key", "expected"),
    [
        (lambda: OrientationTask("o", frame=HAND, bound=Bound(lower=(0, 0, 0))), "bound", "com, "),
        (
            lambda: PositionTask(
                "p", frame=HAND, bound=Bound(lower=(0, 0, 0)), target=Target(relative=(0, 0, 0))
            ),
            "bound",
            "no target",
        ),
        (lambda: PostureTask("p", pose="stand", bound=Bound(lower=(0,))), "bound", "no pose"),
        (lambda: Bound(lower=(0.0, np.nan)), "lower", "no NaN"),
        (lambda: Bound(lower=(1.0,), upper=(0.0,)), "upper", ">= lower"),
        (lambda: Bound(lower=(1.0,), upper=(2.0, 3.0)), "upper", "1 values"),
        (lambda: Bound(), "lower", "lower, upper or both"),
        (lambda: PositionTask("p", frame=HAND, bound=(0, 1)), "bound", "a Bound"),
    ],
)
def test_bad_bounds_are_refused_naming_the_key(build, key, expected):
    with pytest.raises(InvalidParameter) as err:
        build()
    assert err.value.key == key and expected in str(err.value)


def test_a_bound_of_the_wrong_length_is_refused_at_bind(g1):
    task = PositionTask("p", frame=HAND, bound=Bound(upper=(1.0, 2.0)))
    with pytest.raises(InvalidParameter) as err:
        Stack(g1, [task])
    assert err.value.key == "bound.upper" and "3 values" in str(err.value)


def test_the_equality_levels_leave_bound_tasks_out(g1):
    tasks = [
        ComTask("com", axes="xy", priority=1),
        PositionTask("above", frame=HAND, priority=2, bound=Bound(lower=(-INF, -INF, 0.5))),
        PostureTask("range", joints=[ELBOW], priority=3, bound=Bound(upper=(1.0,))),
        PostureTask("posture", priority=3),
    ]
    stack = Stack(g1, tasks)
    assert [p for p, _ in stack.levels] == [1, 2, 3]
    assert [(p, [t.name for t in ts]) for p, ts in stack.equality_levels] == [
        (1, ["com"]),
        (3, ["posture"]),
    ]
    view = stack.with_contacts([SurfaceContact(f) for f in g1.soles])
    assert view.equality_levels is stack.equality_levels


# -- scenario files ---------------------------------------------------------------------------
def _header(name: str, duration: float) -> str:
    """A G1 scenario file's top keys, standing on both feet."""
    return f"""
name = "{name}"
robot = "g1"
duration = {duration}

[[contacts]]
frame = "left_ankle_roll_link"

[[contacts]]
frame = "right_ankle_roll_link"
"""


FILE = (
    _header("bounds", 0.1)
    + """
[[tasks]]
name = "balance"
kind = "com"
axes = "xy"

[[tasks]]
name = "posture"
kind = "posture"
priority = 3

[[tasks]]
name = "hand_above_table"
kind = "position"
frame = "right_wrist_yaw_link"
priority = 2
"""
)


def _load(tmp_path, line: str):
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(FILE) + line + "\n")
    return load_scenario(path), str(path)


def test_a_scenario_file_states_a_bound(tmp_path, g1):
    scenario, _ = _load(tmp_path, "bound = { lower = [-inf, -inf, 0.65] }")
    task = scenario.build_stack(g1).task("hand_above_table")
    assert task.bound == Bound(lower=(-INF, -INF, 0.65))
    assert task.limits()[1].tolist() == [INF, INF, INF]


@pytest.mark.parametrize(
    ("line", "key", "expected"),
    [
        ("bound = { lower = [-inf, nan, 0.65] }", "tasks[2].bound.lower", "no NaN"),
        ('bound = { lower = [0, "a", 1] }', "tasks[2].bound.lower", "a list of numbers"),
        ("bound = { lower = [0.0, 0.0] }", "tasks[2].bound.lower", "3 values"),
        ("bound = { lower = [1, 1, 1], upper = [0, 2, 2] }", "tasks[2].bound.upper", ">= lower"),
        ("bound = { lowr = [1, 1, 1] }", "tasks[2].bound.lowr", "did you mean 'lower'"),
        ("bound = {}", "tasks[2].bound", "lower, upper or both"),
        ("bound = [0, 0, 1]", "tasks[2].bound", "a table"),
        (
            "bound = { lower = [0, 0, 1] }\ntarget = { relative = [0, 0, 0] }",
            "tasks[2].bound",
            "no target",
        ),
    ],
)
def test_bad_bounds_in_files_name_the_key(tmp_path, line, key, expected):
    with pytest.raises(ScenarioError) as err:
        _load(tmp_path, line)
    assert err.value.key == key and expected in str(err.value), str(err.value)


def test_kinds_without_bounds_refuse_them_in_files(tmp_path):
    text = FILE.replace('kind = "position"', 'kind = "orientation"')
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(text) + "bound = { lower = [0, 0, 0] }\n")
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    assert err.value.key == "tasks[2].bound" and "com, position and posture" in str(err.value)


# -- an independent lexicographic solve -------------------------------------------------------
def _problem(rng: np.random.Generator, n: int = 8):
    """Hard level 0 (2 equalities, 4 two- or one-sided inequalities, feasible) and 2-4
    levels of random equality rows and inequality rows, targets that conflict with them."""
    E = rng.standard_normal((2, n))
    x_feasible = rng.standard_normal(n)
    C0 = rng.standard_normal((4, n))
    y = C0 @ x_feasible
    l0, u0 = y - rng.uniform(0.1, 1, 4), y + rng.uniform(0.1, 1, 4)
    l0[rng.random(4) < 0.3] = -INF
    u0[rng.random(4) < 0.3] = INF
    levels = []
    for _ in range(rng.integers(2, 5)):
        m = int(rng.integers(0, 4))
        p = int(rng.integers(0 if m else 1, 4))
        A, b = rng.standard_normal((m, n)), 3 * rng.standard_normal(m)
        G = rng.standard_normal((p, n))
        c = G @ x_feasible + 3 * rng.standard_normal(p)
        lo, up = c - rng.uniform(0, 0.5, p), c + rng.uniform(0, 0.5, p)
        side = rng.random(p)
        lo[side < 0.3] = -INF
        up[(side >= 0.3) & (side < 0.6)] = INF
        levels.append((A, b, G, lo, up))
    return E, E @ x_feasible, C0, l0, u0, levels


def _cost(level, x) -> float:
    """A level's objective: squared residual of its equality rows plus the squared violation
    of its inequality rows."""
    A, b, G, lo, up = level
    r, y = A @ x - b, G @ x
    v = np.maximum(y - up, 0.0) + np.maximum(lo - y, 0.0)
    return float(r @ r + v @ v)


def _qp(H, f, C, lo, up, Eq, eq):
    """``min ½zᵀHz − fᵀz`` s.t. ``Eq z = eq``, ``lo ≤ C z ≤ up``: the equalities eliminated by
    SVD, the rest by Clarabel's interior-point method (robust on the degenerate vertices
    fixing leaves)."""
    U, S, Vt = np.linalg.svd(Eq, full_matrices=True)
    r = int(np.count_nonzero(1e-10 * S[0] < S))
    z0 = Vt[:r].T @ ((U[:, :r].T @ eq) / S[:r])
    Z = Vt[r:].T
    rows, vals = [], []  # C z ≥ v
    for i in range(C.shape[0]):
        if np.isfinite(up[i]):
            rows.append(-C[i])
            vals.append(-up[i])
        if np.isfinite(lo[i]):
            rows.append(C[i])
            vals.append(lo[i])
    Hz, fz = Z.T @ H @ Z, Z.T @ (f - H @ z0)
    if not rows:
        return z0 + Z @ np.linalg.lstsq(Hz, fz, rcond=None)[0]
    Cz, bz = np.array(rows) @ Z, np.array(vals) - np.array(rows) @ z0
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    settings.tol_ktratio = 1e-9
    settings.max_iter = 400
    for eps in (0.0, 1e-12):  # a drift along an unbounded optimal set: bound it, retry
        P = Hz + eps * max(1.0, np.abs(Hz).max(initial=0.0)) * np.eye(Hz.shape[0])
        solution = clarabel.DefaultSolver(  # −C z + s = −v, s ≥ 0
            sparse.csc_matrix(np.triu(P)),
            -fz,
            sparse.csc_matrix(-Cz),
            -bz,
            [clarabel.NonnegativeConeT(len(rows))],
            settings,
        ).solve()
        if str(solution.status) in ("Solved", "AlmostSolved"):
            break
    return z0 + Z @ np.array(solution.x)


def _equality_cascade(E, e, levels) -> tuple[np.ndarray, float]:
    """The lexicographic least squares of the hard equalities and the levels' equality rows
    alone (SVD null spaces, singular values ≤ 1e-9·‖A_k‖_F dropped, as hqp does), and the sum
    of the levels' condition numbers (what the rounding of each level's solve is amplified
    by)."""
    x = np.linalg.lstsq(E, e, rcond=None)[0]
    Z = sla.null_space(E)
    kappa = np.linalg.cond(E)
    for A, b, *_ in levels:
        if not A.shape[0] or not Z.shape[1]:
            continue
        P = A @ Z
        s = np.linalg.svd(P, compute_uv=False)
        rcond = 1e-9 * np.linalg.norm(A) / s[0]
        kept = s[s > rcond * s[0]]
        kappa += kept[0] / kept[-1] if kept.size else 0.0
        x = x + Z @ np.linalg.lstsq(P, b - A @ x, rcond=rcond)[0]
        Z = Z @ sla.null_space(P, rcond=rcond)
    return x, kappa


def _lexicographic(E, e, C0, l0, u0, levels) -> list[float]:
    """Each level's optimal objective, level by level in the full variables ``(x, v)``:
    ``min ‖A_k x − b_k‖² + ‖v‖²`` s.t. the hard rows, ``l_k ≤ G_k x + v ≤ u_k`` and the
    optimal sets of the levels above. Those are exact linear sets: on a level's optimal set
    ``A_k x`` and each slack are constant (the objective is strictly convex in them), so a
    violated row's value is fixed and a met row stays inside its interval."""
    n = E.shape[1]
    Eq, eq, hard = E, e, (C0, l0, u0)
    out = []
    for A, b, G, lo, up in levels:
        p = G.shape[0]
        M = np.zeros((A.shape[0] + p, n + p))
        M[: A.shape[0], :n], M[A.shape[0] :, n:] = A, np.eye(p)
        t = np.concatenate([b, np.zeros(p)])
        C = np.block([[hard[0], np.zeros((hard[0].shape[0], p))], [G, np.eye(p)]])
        z = _qp(
            M.T @ M,
            M.T @ t,
            C,
            np.concatenate([hard[1], lo]),
            np.concatenate([hard[2], up]),
            np.hstack([Eq, np.zeros((Eq.shape[0], p))]),
            eq,
        )
        x, v = z[:n], z[n:]
        out.append(_cost((A, b, G, lo, up), x))
        violated = np.abs(v) > 1e-9
        Eq = np.vstack([Eq, A, G[violated]])
        eq = np.concatenate([eq, A @ x, G[violated] @ x])
        hard = (
            np.vstack([hard[0], G[~violated]]),
            np.concatenate([hard[1], lo[~violated]]),
            np.concatenate([hard[2], up[~violated]]),
        )
    return out


def _reduced(E, e, C0, l0, u0, levels):
    """The problem as hqp's closed-form pass sees a step (:func:`hqp.hierarchy.reduce`)."""

    def names(m, tag):
        return lambda: (
            [f"{tag}{i}_lower" for i in range(m)],
            [f"{tag}{i}_upper" for i in range(m)],
        )

    offsets = np.cumsum([0] + [lv[0].shape[0] for lv in levels]).astype(np.int64)
    step = SimpleNamespace(
        E=E,
        e=e,
        A=np.vstack([lv[0] for lv in levels]),
        b=np.concatenate([lv[1] for lv in levels]),
        offsets=offsets,
        ineq=Inequalities(C0, l0, u0, names(C0.shape[0], "hard")),
        soft=tuple(
            Inequalities(lv[2], lv[3], lv[4], names(lv[2].shape[0], f"soft{k}_"))
            for k, lv in enumerate(levels)
        ),
        pending=-1,  # every level's rows are filled
        pending_columns=0,
        complete=lambda: None,
    )
    return reduce(step, rank_tol=1e-9)


def _solve(red, levels, solver: str) -> np.ndarray:
    kinds = ["task"] * len(levels)
    if solver == "hidaqp":
        res = HierarchicalDaqp().solve(red)
        assert res.ok, res.status
        delta, _ = red.polish(res.delta, rank_tol=1e-9)
        return red.x(delta)
    fallback = make_backend("quadprog") if solver == "proxqp" else None
    res = Cascade(make_backend(solver), fallback=fallback).solve(red, kinds)
    assert res.ok, res.failure_status
    return red.x(res.delta)


@pytest.mark.parametrize("solver", ["hidaqp", "quadprog", "proxqp"])
def test_random_hierarchies_with_inequality_levels_match_a_lexicographic_solve(solver):
    """120 random problems (a hard level 0 with inequalities, 2-4 levels mixing equality and
    inequality rows; half the levels end with violated inequality rows, most problems with
    hard rows active): every level's optimal objective agrees with the independent solve
    (measured: 9e-10 relative for each backend), the hard rows hold."""
    rng = np.random.default_rng(0)
    worst, violated_levels = 0.0, 0
    for _ in range(120):
        E, e, C0, l0, u0, levels = problem = _problem(rng)
        reference = _lexicographic(*problem)
        x = _solve(_reduced(*problem), levels, solver)
        for level, best in zip(levels, reference, strict=True):
            worst = max(worst, abs(_cost(level, x) - best) / (1.0 + best))
            _, _, G, lo, up = level
            violated_levels += bool(np.any((G @ x > up + 1e-6) | (G @ x < lo - 1e-6)))
        assert np.abs(E @ x - e).max() < 1e-9
        y = C0 @ x
        assert np.all(y <= u0 + 1e-8 * (1 + np.abs(u0))) and np.all(
            y >= l0 - 1e-8 * (1 + np.abs(l0))
        )
    assert worst < 1e-7, worst
    assert violated_levels > 100  # the inequality levels do conflict


def test_the_fast_path_holds_only_inside_every_bound():
    """Where the closed-form point satisfies every row, soft ones included, it is the
    lexicographic optimum; one soft row violated there takes the step off the fast path."""
    rng = np.random.default_rng(4)
    for _ in range(30):
        E, e, C0, l0, u0, levels = _problem(rng)
        x_c = _reduced(E, e, C0, l0, u0, levels).x_closed
        # Every interval widened to hold x_c: the fast path.
        y = C0 @ x_c
        l0, u0 = np.minimum(l0, y - 0.1), np.maximum(u0, y + 0.1)
        levels = [
            (A, b, G, np.minimum(lo, G @ x_c - 0.1), np.maximum(up, G @ x_c + 0.1))
            for A, b, G, lo, up in levels
        ]
        red = _reduced(E, e, C0, l0, u0, levels)
        assert red.violation() < 0
        # Every row strictly inside its interval: the inequalities are inactive, and the
        # lexicographic optimum is the equalities' cascade, to its conditioning (an
        # interior-point reference would only agree to its own tolerance, ~1e-7 here).
        x, kappa = _equality_cascade(E, e, levels)
        assert np.abs(red.x_closed - x).max() <= roundoff(kappa, n=x.size) * np.abs(x).max()
        # One soft row of the last level that x_c misses by 1.
        A, b, G, lo, up = levels[-1]
        row = rng.standard_normal(E.shape[1])
        levels[-1] = (A, b, np.vstack([G, row]), np.append(lo, row @ x_c + 1.0), np.append(up, INF))
        red = _reduced(E, e, C0, l0, u0, levels)
        assert red.closed_violation < 0 < red.violation()


# -- G1 ---------------------------------------------------------------------------------------
def _hand_height(robot, state: State) -> float:
    kin = Kinematics(robot)
    kin.update(state.q, state.v)
    return float(kin.placement(robot.frame_id(HAND)).translation[2])


def _table_stack(robot, table: float | None, *, descent: float = -0.02) -> Stack:
    """The COM goes down (priority 1, it carries the hand down), the hand stays above a table
    plane (priority 2), the posture holds (priority 3)."""
    tasks = [
        ComTask(
            "com", axes="xyz", priority=1, target=Target(relative=(0, 0, descent)), gains=Gains(100)
        ),
        PostureTask("posture", priority=3, pose="stand"),
    ]
    if table is not None:
        bound = Bound(lower=(-INF, -INF, table))
        tasks.append(PositionTask("hand_above_table", frame=HAND, priority=2, bound=bound))
    return Stack(robot, tasks, [SurfaceContact(f) for f in robot.soles])


def _predicted_height(robot, state: State, cmd, dt: float = 0.002) -> float:
    """The hand's height after one control period (semi-implicit Euler, as the bound)."""
    kin = Kinematics(robot)
    kin.update(state.q, state.v)
    fid = robot.frame_id(HAND)
    J, drift = kin.jacobian(fid)[2], kin.drift(fid)[2]
    z, vz = kin.placement(fid).translation[2], J @ state.v
    return float(z + dt * vz + dt * dt * (J @ cmd.qdd + drift))


@pytest.mark.parametrize("solver", ["hidaqp", "proxqp"])
@pytest.mark.parametrize("hierarchy", ["strict", "robust"])
def test_the_hand_stays_above_the_table_where_the_com_would_take_it_down(solver, hierarchy):
    g1 = robot_named("g1")
    state = State(g1.standing_configuration("stand"), np.zeros(g1.nv), 0.0)
    table = _hand_height(g1, state)  # the plane at the hand: it may not go down at all
    options = hqp.HQPOptions(hierarchy=hierarchy)
    ctrl = hqp.HQPController(g1, solver=solver, options=options)
    cmd = ctrl.compute(state, _table_stack(g1, table))
    assert cmd.failure is None
    assert "hand_above_table:z_lower" in cmd.active
    assert _predicted_height(g1, state, cmd) >= table - 1e-9
    report = cmd.level("hand_above_table")
    assert report.priority == 2 and report.active == ("hand_above_table:z_lower",)
    assert report.residuals["hand_above_table"] < 1e-6
    free = hqp.HQPController(g1, solver=solver, options=options).compute(
        state, _table_stack(g1, None)
    )
    assert _predicted_height(g1, state, free) < table - 1e-6  # without it the hand goes down
    # The analytic law has no inequality task: it ignores the bound.
    law = analytic.NullSpaceController(g1)
    with_bound, without = (
        law.compute(state, _table_stack(g1, table)),
        law.compute(state, _table_stack(g1, None)),
    )
    assert np.array_equal(with_bound.tau, without.tau)
    assert _predicted_height(g1, state, with_bound) < table - 1e-6
    assert [lv.tasks for lv in with_bound.levels] == [("com",), ("posture",)]


@pytest.mark.parametrize("solver", ["hidaqp", "proxqp"])
def test_a_bound_not_reached_leaves_the_analytic_law(solver):
    g1 = robot_named("g1")
    state = State(g1.standing_configuration("stand"), np.zeros(g1.nv), 0.0)
    stack = _table_stack(g1, _hand_height(g1, state) - 0.3)
    ctrl = hqp.HQPController(g1, solver=solver)
    cmd = ctrl.compute(state, stack)
    law = analytic.NullSpaceController(g1).compute(state, stack)
    assert ctrl.last.path == "fast" and cmd.active == ()
    assert np.abs(cmd.tau - law.tau).max() <= 1e-9 * max(1.0, np.abs(law.tau).max())
    assert np.abs(cmd.qdd - law.qdd).max() <= 1e-9
    without = hqp.HQPController(g1, solver=solver).compute(state, _table_stack(g1, None))
    assert np.array_equal(cmd.tau, without.tau)


def test_closed_loop_the_hand_does_not_cross_the_table():
    """MuJoCo, 0.3 s: the COM goes 6 cm down; the hand stops on a plane 1 cm under it (to
    0.1 mm: what the model's prediction misses it returns from at its PD rate), where without
    the bound it goes 4 cm below the plane."""
    g1 = robot_named("g1")
    q0 = g1.standing_configuration("stand")
    table = _hand_height(g1, State(q0, np.zeros(g1.nv), 0.0)) - 0.01
    lowest = {}
    for name, plane in (("bound", table), ("free", None)):
        sim = Simulator(g1, timestep=0.002)
        sim.reset(q0)
        stack = _table_stack(g1, plane, descent=-0.06)
        ctrl = hqp.HQPController(g1)
        seen: set[str] = set()
        heights = []
        for _ in range(150):
            cmd = ctrl.compute(sim.state, stack)
            assert cmd.failure is None
            seen.update(cmd.active)
            sim.step(cmd.tau)
            heights.append(_hand_height(g1, sim.state))
        lowest[name] = min(heights) - table
        if plane is not None:
            assert "hand_above_table:z_lower" in seen
    assert lowest["bound"] > -1e-4
    assert lowest["free"] < -0.02


@pytest.mark.parametrize("solver", ["hidaqp", "proxqp"])
def test_a_preference_that_starts_outside_its_range_returns_at_its_pd_rate(solver):
    """The elbow 0.2 rad past a preferred range's upper end, at rest: the range level asks
    ``kp·0.2`` back, not the one-period bound ``0.2/dt²`` (5·10⁴ rad/s²) that would take the
    torque limits and the posture below it."""
    g1 = robot_named("g1")
    q = g1.standing_configuration("stand")
    j = g1.joint_index(ELBOW)
    end = float(q[7 + j]) - 0.2
    kp = 50.0
    tasks = [
        ComTask("com", axes="xy", priority=1),
        PostureTask(
            "elbow_range",
            priority=2,
            joints=(ELBOW,),
            bound=Bound(lower=(-INF,), upper=(end,)),
            gains=Gains(kp),
        ),
        PostureTask("posture", priority=3, pose="stand"),
    ]
    stack = Stack(g1, tasks, [SurfaceContact(f) for f in g1.soles])
    cmd = hqp.HQPController(g1, solver=solver).compute(State(q, np.zeros(g1.nv), 0.0), stack)
    assert cmd.failure is None
    assert cmd.qdd[6 + j] == pytest.approx(-kp * 0.2, rel=1e-6)
    assert "elbow_range:right_elbow_joint_upper" in cmd.active
    assert cmd.level("elbow_range").residuals["elbow_range"] < 1e-6


def _elbow_stack(robot, *, range_priority: int) -> Stack:
    """The elbow asked 0.3 rad up (priority 2); a range preference that stops it where it is
    (``range_priority``); COM and posture."""
    q = robot.pose("stand")[robot.joint_index(ELBOW)]
    tasks = [
        ComTask("com", axes="xy", priority=1),
        PostureTask(
            "elbow", joints=[ELBOW], priority=2, target=Target(relative=(0.3,)), gains=Gains(100)
        ),
        PostureTask(
            "elbow_range",
            joints=[ELBOW],
            priority=range_priority,
            bound=Bound(lower=(-INF,), upper=(q,)),
        ),
        PostureTask("posture", priority=4, pose="stand"),
    ]
    return Stack(robot, tasks, [SurfaceContact(f) for f in robot.soles])


@pytest.mark.parametrize("solver", ["hidaqp", "proxqp"])
def test_a_joint_range_preference_gives_way_to_a_higher_task(solver):
    g1 = robot_named("g1")
    state = State(g1.standing_configuration("stand"), np.zeros(g1.nv), 0.0)
    j = 6 + g1.joint_index(ELBOW)
    strict = hqp.HQPOptions(hierarchy="strict")
    soft = hqp.HQPController(g1, solver=solver, options=strict)
    cmd = soft.compute(state, _elbow_stack(g1, range_priority=3))
    assert cmd.failure is None
    assert cmd.qdd[j] == pytest.approx(30.0, rel=1e-6)  # the elbow task is met (kp · 0.3)
    assert cmd.level("elbow").residuals["elbow"] < 1e-6
    assert "elbow_range:right_elbow_joint_upper" in cmd.active
    assert cmd.level("elbow_range").residuals["elbow_range"] == pytest.approx(30.0, rel=1e-6)
    # Robust: the range level is blocked through its bound alone, so nothing is relaxed.
    robust = hqp.HQPController(g1, solver=solver).compute(state, _elbow_stack(g1, range_priority=3))
    assert np.array_equal(robust.tau, cmd.tau)
    # Above the elbow task the same preference holds it (0 rad/s² at the range's end, from rest).
    held = hqp.HQPController(g1, solver=solver, options=strict).compute(
        state, _elbow_stack(g1, range_priority=1)
    )
    assert held.qdd[j] <= 1e-6
    assert held.level("elbow").residuals["elbow"] > 29.0


TABLE = (
    _header("table", 0.3)
    + """
[[tasks]]
name = "balance"
kind = "com"
target = { relative = [0.0, 0.0, -0.02] }

[[tasks]]
name = "hand_above_table"
kind = "position"
frame = "right_wrist_yaw_link"
priority = 2
bound = { lower = [-inf, -inf, 0.702] }   # 5 mm under the standing hand

[[tasks]]
name = "posture"
kind = "posture"
priority = 3
pose = "stand"
"""
)


def test_the_verdict_names_the_bound_row_where_it_binds(tmp_path):
    """Lockstep on hqp's states: before the hand reaches the plane both controllers agree;
    once the row binds the steps are not expected equal, and the reason names it."""
    path = tmp_path / "table.toml"
    path.write_text(textwrap.dedent(TABLE))
    runs = compare_runs(
        load_scenario(path), controllers=["analytic", "hqp"], mode="lockstep", reference="hqp"
    )
    pair = summarize(runs, ["analytic", "hqp"])["pairs"][0]
    assert runs[0].end == "completed", runs[0].end_message
    assert "hand_above_table:z_lower active (hqp)" in pair["reasons"], pair["reasons"]
    assert 0 < pair["expected_equal_steps"] < pair["steps_compared"]
    assert pair["disagree"] == 0
