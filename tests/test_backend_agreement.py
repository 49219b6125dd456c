"""Every QP backend gives the same command on states where the inequalities bind (issue 29
§2, issue 23's exactness target).

The states come from a pushed G1 run (closed loop in MuJoCo, the default controller driving),
from a COG asked beyond what the soles' CoP allows (the robust hierarchy relaxes it, as in
``cop_limited_cog``), and from Talos on low-friction floors. On each, every backend evaluates
the same state sequence; its torques must agree with the exact quadprog cascade to
``max(1e-6, 10·n·ε·κ)`` relative — ``κ`` the condition number the certificate reads from
the rows that fix the optimum (:mod:`hqp.certificate`) — or one of the two certificates
must name why its point is not a well-determined optimum (a reason code can test). Where the
default one-call solver's polished point is not certified it falls back to the cascade and
says so, so every level's residual of its reports agrees with the cascade's as well.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from pathlib import Path

import numpy as np
import pytest

import hqp
from compare.timing import state_sequence
from hqp.certificate import REASONS, WARNINGS
from scenarios import (
    ComTask,
    Gains,
    Kinematics,
    OrientationTask,
    PositionTask,
    PostureTask,
    Stack,
    State,
    SurfaceContact,
    Target,
    balance_tasks,
)
from scenarios.toml_reader import load_scenario

from .helpers import robot_named

warnings.filterwarnings("ignore", message="Converted matrix")
warnings.filterwarnings("ignore", message="OSQP exited")

REFERENCE = "quadprog"
# OSQP (first order) takes 10-100 times longer than the others where constraints bind
# (docs/equivalence.md): its cases run with the slow ones.
BACKENDS = [
    pytest.param(name, marks=pytest.mark.slow) if name == "osqp" else name
    for name in hqp.available_solvers()
    if name != REFERENCE
]
_EPS = float(np.finfo(float).eps)


@dataclasses.dataclass
class Case:
    """A robot, a stack factory (a fresh stack per controller) and a state sequence."""

    robot: object
    stack: object
    states: list[State]


@functools.cache
def _pushed() -> Case:
    """G1 pushed at the torso (the ``push`` scenario, 30 N from the first step): the
    default controller drives MuJoCo; the states where a QP ran, every third."""
    sc = load_scenario("push")
    push = dataclasses.replace(sc.pushes[0], force=(30.0, 0.0, 0.0), start=0.0)
    sc = dataclasses.replace(sc, pushes=(push,))
    robot = sc.load_robot()

    def stack():
        st = sc.build_stack(robot)
        kin = Kinematics(robot)
        kin.update(state0.q, state0.v)
        st.start(kin)
        return st

    sim = sc.make_simulator(robot)
    state0 = sim.state
    ctrl = hqp.HQPController(robot, options=hqp.HQPOptions(dt=sc.dt, diagnostics=False))
    driven, binding = stack(), []
    for _ in range(150):
        state = sim.state
        cmd = ctrl.compute(state, driven)
        if ctrl.last.path != "fast":
            binding.append(state)
        wrench = {p.body: np.concatenate([p.force, np.zeros(3)]) for p in sc.pushes}
        sim.step(cmd.tau, external=wrench)
    return Case(robot, stack, binding[::3])


@functools.cache
def _pushed_late() -> Case:
    """The library's ``push`` at 30 N, from its own start (1 s, after standing): the binding
    states of its first 0.4 s, every third. Here the exact torque level sits at a vertex of
    nearly opposite wrench-cone rows, where a KKT test's multipliers reach 10¹³ and their
    rounding could certify a one-call point four times worse (issue 29 §2: up to 8 N·m)."""
    sc = load_scenario("push")
    push = dataclasses.replace(sc.pushes[0], force=(30.0, 0.0, 0.0))
    sc = dataclasses.replace(sc, pushes=(push,))
    robot = sc.load_robot()
    sim = sc.make_simulator(robot)
    state0 = sim.state

    def stack():
        st = sc.build_stack(robot)
        kin = Kinematics(robot)
        kin.update(state0.q, state0.v)
        st.start(kin)
        return st

    ctrl = hqp.HQPController(robot, options=hqp.HQPOptions(dt=sc.dt, diagnostics=False))
    driven, binding = stack(), []
    end = push.start + 0.4
    while sim.state.t < end:
        state = sim.state
        cmd = ctrl.compute(state, driven)
        if state.t >= push.start and ctrl.last.path != "fast":
            binding.append(state)
        wrench = {
            p.body: np.concatenate([p.force, np.zeros(3)]) for p in sc.pushes if p.active(state.t)
        }
        sim.step(cmd.tau, external=wrench)
    return Case(robot, stack, binding[::3])


@functools.cache
def _cop_limited() -> Case:
    """G1 with its COG asked 4–8 cm ahead (the CoP rows block the balance level, which the
    robust hierarchy relaxes), a hand and a posture below, on moving states."""
    robot = robot_named("g1")
    shifts = np.linspace(0.04, 0.08, 4)

    def stack(shift):
        return Stack(
            robot,
            [
                *balance_tasks(priority=1, target=Target(relative=(shift, 0.0, 0.0))),
                PositionTask(
                    "hand",
                    frame="right_rubber_hand",
                    priority=2,
                    target=Target(relative=(0.05, 0.0, 0.05)),
                ),
                PostureTask("posture", priority=3, gains=Gains(kp=30.0)),
            ],
            contacts=[SurfaceContact(frame) for frame in robot.soles],
        )

    states = state_sequence(robot, 60, seed=3)[::5]
    return Case(robot, lambda: [stack(s) for s in shifts], states)


@functools.cache
def _talos_low_friction() -> Case:
    """Talos with COG, hand, torso and posture levels on floors of μ = 0.3 and 0.1 (friction,
    CoP and yaw rows meet at degenerate vertices), on moving states."""
    robot = robot_named("talos")

    def stack(mu):
        tasks = [
            ComTask("com", axes="xy", priority=1, target=Target(relative=(0.01, 0.0))),
            PositionTask(
                "hand",
                frame="arm_right_7_link",
                priority=2,
                target=Target(relative=(0.05, -0.05, 0.1)),
            ),
            OrientationTask("torso", frame="torso_2_link", priority=3),
            PostureTask("posture", priority=4, pose="stand"),
        ]
        return Stack(robot, tasks, [SurfaceContact(f, friction=mu) for f in robot.soles])

    states = state_sequence(robot, 40, seed=5)[::5]
    return Case(robot, lambda: [stack(0.3), stack(0.1)], states)


CASES = {
    "pushed_g1": _pushed,
    "pushed_g1_late": _pushed_late,
    "cop_limited_g1": _cop_limited,
    "talos_low_friction": _talos_low_friction,
}


def _run(case: Case, solver: str):
    """Each stack of the case evaluated on the whole state sequence by one controller (its
    warm starts carried from state to state): ``[(command, step result)]``."""
    stacks = case.stack()
    out = []
    for stack in stacks if isinstance(stacks, list) else [stacks]:
        ctrl = hqp.HQPController(case.robot, solver=solver)
        for state in case.states:
            cmd = ctrl.compute(state, stack)
            out.append((cmd, ctrl.last))
    return out


@functools.cache
def _commands(case_name: str, solver: str):
    return _run(CASES[case_name](), solver)


def _named_reason(*results) -> str:
    """The first named reason one of the step results gives for a point that is not a
    well-determined optimum (empty when both are)."""
    for res in results:
        cert = res.certificate
        if cert is None:
            continue
        bad = cert.first_failure
        if bad is not None:
            assert bad.reason in REASONS
            return bad.reason
        warn = cert.first_warning
        if warn is not None:
            assert warn.warning in WARNINGS
            return warn.warning
    return ""


def _tolerance(n: int, *results) -> float:
    """Relative agreement expected of two exact points: 1e-6, or ``10·n·ε·κ`` where the
    rows that fix the optimum are worse conditioned."""
    kappa = max(res.certificate.kappa for res in results if res.certificate is not None)
    return max(1e-6, 10.0 * n * _EPS * kappa)


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


@pytest.mark.parametrize("case_name", list(CASES))
@pytest.mark.parametrize("solver", BACKENDS)
def test_every_backend_gives_the_exact_cascade_s_torques(case_name, solver):
    ref = _commands(case_name, REFERENCE)
    got = _commands(case_name, solver)
    n = CASES[case_name]().robot.nv
    qp_steps = sum(res.path != "fast" for _, res in ref)
    assert qp_steps >= len(ref) // 2, "the states must make the inequalities bind"
    explained = []
    for (cmd, res), (cmd_ref, res_ref) in zip(got, ref, strict=True):
        rel = _relative(cmd.tau, cmd_ref.tau)
        if rel <= _tolerance(n, res, res_ref):
            continue
        reason = _named_reason(res, res_ref)
        assert reason, (
            f"{solver} differs from {REFERENCE} by {rel:.2g} relative in τ and both points "
            f"are certified well-determined optima ({res.certificate.describe()}; "
            f"{res_ref.certificate.describe()})"
        )
        explained.append(reason)
    # The named reasons are the exception (ill-conditioned vertices), not a blanket excuse.
    assert len(explained) <= max(1, len(ref) // 10), explained


@pytest.mark.parametrize("case_name", list(CASES))
def test_the_one_call_solver_meets_every_level_of_the_exact_cascade(case_name):
    """hidaqp's level residuals (task units) agree with the exact cascade's on every step,
    or its certificate or the cascade's names why not; a polished point it cannot certify
    is replaced by the cascade's, and its level-0 report says so."""
    ref = _commands(case_name, REFERENCE)
    got = _commands(case_name, "hidaqp")
    fallbacks, explained = 0, []
    for (cmd, res), (cmd_ref, res_ref) in zip(got, ref, strict=True):
        fallbacks += bool(res.fallback)
        if res.fallback:
            assert "exact cascade" in cmd.levels[0].note and res.path == "cascade"
        elif res.certificate is not None and not res.certificate.ok:
            # It kept a point it could not certify: only where the cascade cannot either.
            assert not res_ref.certificate.ok, (
                f"hidaqp kept a point it could not certify ({res.certificate.describe()}) "
                "where the exact cascade certifies its own"
            )
        for level, level_ref in zip(cmd.levels[1:], cmd_ref.levels[1:], strict=True):
            for task, value in level_ref.residuals.items():
                if abs(level.residuals[task] - value) <= 1e-6 * (1.0 + value):
                    continue
                reason = _named_reason(res, res_ref)
                assert reason, (
                    f"level {level.priority} ({task}): hidaqp {level.residuals[task]:.9g} "
                    f"against the exact cascade's {value:.9g}, both certified"
                )
                explained.append(reason)
    assert len(explained) <= max(1, len(ref) // 10), explained
    assert fallbacks < len(got), "the one-call solver must certify most of its answers itself"


def test_a_point_off_the_optimum_is_not_certified(g1):
    """The certificate is no rubber stamp: the exact optimum moved along the free
    directions of its first level fails that level's KKT test, named."""
    from hqp.certificate import NOT_STATIONARY, certify
    from hqp.hierarchy import reduce

    case = _cop_limited()
    stack = case.stack()[-1]
    ctrl = hqp.HQPController(g1, solver=REFERENCE, options=hqp.HQPOptions(hierarchy="strict"))
    for state in case.states:
        ctrl.compute(state, stack)
        if ctrl.last.path != "fast" and ctrl.last.certificate.ok:
            break
    layout = ctrl._layout(stack)
    step = layout.fill(ctrl.kin, ctrl._terms(stack, state.t), state.t)
    red = reduce(step, rank_tol=ctrl.options.rank_tol)
    delta = red.B0.T @ (ctrl.last.x - red.x_closed)
    tol = ctrl.options.feasibility_tol
    assert certify(red, delta, feasibility_tol=tol).ok
    R = red.level_rows(0)
    worse = delta + 1e-3 * R.T @ np.ones(R.shape[0])  # along the level's rows: off its optimum
    cert = certify(red, worse, feasibility_tol=np.inf)  # feasibility aside
    assert not cert.ok and cert.first_failure.reason == NOT_STATIONARY


@pytest.mark.parametrize("case_name", list(CASES))
def test_no_backend_is_lexicographically_better_than_the_default(case_name):
    """The optimal value of each level is unique even where its point is not, so the default
    and the exact cascade must reach the same level objectives (sums of squared task
    residuals), level after level, to 1e-6 relative — a "weakly active rows" or "near a rank change" warning excuses nothing here;
    only a level whose test fails (hidaqp then falls back, and says so) may differ, by the
    levels below it."""
    ref = _commands(case_name, REFERENCE)
    got = _commands(case_name, "hidaqp")
    for step, ((cmd, res), (cmd_ref, res_ref)) in enumerate(zip(got, ref, strict=True)):
        for level, level_ref in zip(cmd.levels[1:], cmd_ref.levels[1:], strict=True):
            mine = sum(r * r for r in level.residuals.values())  # the level's objective
            exact = sum(r * r for r in level_ref.residuals.values())
            if abs(mine - exact) <= 1e-6 * (1.0 + exact):
                continue
            failed = [c.first_failure for c in (res.certificate, res_ref.certificate) if c]
            assert any(f is not None for f in failed), (
                f"step {step}, level {level.priority} {level.tasks}: hidaqp {mine:.9g} "
                f"against the exact cascade's {exact:.9g} "
                f"({'better' if mine < exact else 'worse'}), and both certified: "
                f"{res.certificate.describe()}; {res_ref.certificate.describe()}"
            )
            break  # the levels below a differing one may differ as well


def test_huge_multipliers_certify_nothing():
    """The reduced problem of the library push at 30 N, t = 1.162 s, where hidaqp's polished
    point (reduced torque residual 98.6) was certified although the exact cascade's (10.8)
    is better:
    multipliers of 4e13 on nearly opposite wrench-cone rows had made the KKT tolerance 25.
    The certificate now refuses it, naming why, and still certifies the exact point."""
    from types import SimpleNamespace

    from hqp.certificate import ILL_CONDITIONED, certify

    data = np.load(Path(__file__).parent / "data" / "certificate_wrench_vertex.npz")
    red = SimpleNamespace(  # the arrays of an hqp.hierarchy.Reduced that certify reads
        ineq=SimpleNamespace(C=data["C"], lower=data["lower"], upper=data["upper"]),
        soft_stack=SimpleNamespace(
            C=data["G"],
            lower=data["g_lower"],
            upper=data["g_upper"],
            offsets=data["bound_offsets"],
            counts=data["bound_counts"],
        ),
        **{k: data[k] for k in ("rows", "targets", "offsets", "ranks", "thresholds")},
    )

    def level(k):
        start, rank = data["offsets"][k], data["ranks"][k]
        return data["rows"][start : start + rank], data["targets"][start : start + rank]

    def cost(delta, k):
        R, t = level(k)
        return float(np.linalg.norm(R @ delta - t))

    red.level_rows = lambda k: level(k)[0]  # the hqp.hierarchy.Reduced accessor

    one_call, exact = data["one_call"], data["cascade"]
    last = len(data["ranks"]) - 1
    for k in range(last):  # the same levels above ...
        assert abs(cost(one_call, k) - cost(exact, k)) <= 1e-6 * (1.0 + cost(exact, k))
    assert cost(one_call, last) > 2.0 * cost(exact, last)  # ... and a worse torque level
    refused = certify(red, one_call, feasibility_tol=1e-9)
    assert not refused.ok and refused.first_failure.reason == ILL_CONDITIONED
    assert refused.first_failure.level == last
    assert certify(red, exact, feasibility_tol=1e-9).ok


def test_the_active_set_method_does_not_stop_on_an_ill_conditioned_vertex():
    """The torque level of the library push at 30 N, t = 1.236 s, in the cascade's reduced
    coordinates: the exact active-set method had stopped at a vertex of six working rows, two
    of them nearly dependent (σ_min 1.6e-8), whose multipliers of 6e10 hid a wrong sign of
    -2.8e3 in their rounding: residual 106.7, where a feasible point (hidaqp's, certified)
    reaches 4.50. The KKT test on every active row now sends it on to the optimum."""
    from hqp.active_set import solve_lsi

    d = np.load(Path(__file__).parent / "data" / "lsi_wrench_vertex.npz")
    P, r, C, lower, upper = d["P"], d["r"], d["C"], d["lower"], d["upper"]
    better = d["feasible"]
    y = C @ better
    slack = 1e-9 * (1.0 + np.abs(np.nan_to_num(upper)))
    assert np.all(~np.isfinite(upper) | (y <= upper + slack))
    assert np.all(~np.isfinite(lower) | (y >= lower - slack))
    res = solve_lsi(P, r, C, lower, upper, start=d["start"], scale=(d["scale_lo"], d["scale_up"]))
    assert res.ok, res.status
    reached, known = np.linalg.norm(P @ res.w - r), np.linalg.norm(P @ better - r)
    assert reached <= known * (1.0 + 1e-6), (reached, known)


def _saved_differing():
    """The reduced problems of the library push at 30 N (``crosswbc bench --sections
    backends``) on steps where a backend's τ differs from the default's by more than 1e-6
    relative: the default's point and the differing backend's, both in the default's
    reduced coordinates."""
    from types import SimpleNamespace

    data = np.load(Path(__file__).parent / "data" / "backends_push_differing.npz")
    count = len({key.split("_", 1)[0] for key in data.files})
    for j in range(count):
        d = {key.split("_", 1)[1]: data[key] for key in data.files if key.startswith(f"s{j}_")}
        red = SimpleNamespace(  # the arrays of an hqp.hierarchy.Reduced that certify reads
            ineq=SimpleNamespace(C=d["C"], lower=d["lower"], upper=d["upper"]),
            soft_stack=SimpleNamespace(
                C=d["G"],
                lower=d["g_lower"],
                upper=d["g_upper"],
                offsets=d["bound_offsets"],
                counts=d["bound_counts"],
            ),
            **{k: d[k] for k in ("rows", "targets", "offsets", "ranks", "thresholds")},
        )
        red.level_rows = functools.partial(_level_rows, d)
        yield pytest.param(red, d, id=f"t={float(d['t']):.3f}")


def _level_rows(d, k):
    start = d["offsets"][k]
    return d["rows"][start : start + d["ranks"][k]]


def _level_cost(red, d, k, delta) -> float:
    """Level k's objective at ``delta``: its reduced rows' squared residual and its soft
    rows' squared excess (as hqp.hierarchy.Reduced.level_cost, squared)."""
    R = red.level_rows(k)
    t = d["targets"][d["offsets"][k] : d["offsets"][k] + d["ranks"][k]]
    cost = float(np.sum((R @ delta - t) ** 2))
    b0, bk = d["bound_offsets"][k], d["bound_counts"][k]
    if bk:
        z = d["G"][b0 : b0 + bk] @ delta
        up, lo = d["g_upper"][b0 : b0 + bk], d["g_lower"][b0 : b0 + bk]
        cost += float(np.sum(np.maximum(z - up, 0.0) ** 2 + np.maximum(lo - z, 0.0) ** 2))
    return cost


@pytest.mark.parametrize(("red", "data"), list(_saved_differing()))
def test_a_differing_step_names_the_level_where_the_solutions_part(red, data):
    """Issue 29 §2's contract on the states where it is hardest: where a backend's τ differs
    from the default's by more than 1e-6 relative, the default's certificate (as its level
    reports show it, diagnostics on) names a level at or above the one where the two points
    part — the first whose objective differs by more than 1e-6 relative, else the last — and
    why (a reason or warning code can test) — unless the other point violates the hard rows
    (a point off the feasible set parts from every optimum, and its own level-0 report says
    it is infeasible). A lexicographic level's optimal value is unique (Escande, Mansard,
    Wieber 2014), so two feasible, certified, well-determined points cannot part: a step
    with no such word is a defect."""
    from compare.backend_bench import AGREEMENT
    from hqp.certificate import certify

    mine, other = data["default"], data["other"]
    assert float(data["tau_rel"]) > AGREEMENT  # a step where the backends part
    levels = [k for k in range(len(data["ranks"])) if data["ranks"][k] or data["bound_counts"][k]]
    parting = levels[-1]
    for k in levels:
        a, b = _level_cost(red, data, k, mine), _level_cost(red, data, k, other)
        if abs(a - b) > AGREEMENT * (1.0 + a):
            parting = k
            break
    cert = certify(red, mine, feasibility_tol=1e-9, conditioning=True)
    named = [c for c in cert.levels if c.level <= parting and (c.reason or c.warning)]
    named = [c.reason or c.warning for c in named]
    if cert.violation > cert.feasibility_tol:
        named.append("infeasible")
    assert all(word in REASONS + WARNINGS for word in named)
    if not named:  # the default is a well-determined optimum: the other is off the set
        theirs = certify(red, other, feasibility_tol=1e-9)
        assert theirs.violation > theirs.feasibility_tol, (
            f"the points part at level {parting}, the default's is a certified, "
            f"well-determined optimum ({cert.describe()}) and the other is feasible "
            f"({theirs.describe()})"
        )


def test_a_backend_s_point_off_the_feasible_set_is_pulled_back():
    """Where a level below the first binding one keeps a backend's point it cannot make
    exact (push 30 N, t = 1.366 s: quadprog's relaxed retry at the torque level violated a
    hard row by 6.2e-8 relative, reported "solved"), the cascade returns the farthest point
    toward it from the level's feasible start where every row holds, and the violation."""
    from hqp.cascade import _LevelQP, _pulled_back

    C = np.eye(2)
    lower, upper = np.full(2, -1.0), np.full(2, 1.0)
    scale = (np.full(2, 2.0), np.full(2, 2.0))  # 1 + |bound|
    level = _LevelQP(
        np.eye(2),
        np.zeros(2),
        None,
        None,
        C,
        lower,
        upper,
        lower,
        upper,
        None,
        None,
        scale,
        np.zeros(2),
    )
    inside = np.array([0.5, -0.99])
    w, over = _pulled_back(level, inside, 1e-9)
    assert over == 0.0 and np.array_equal(w, inside)
    w, over = _pulled_back(level, np.array([2.0, 0.5]), 1e-9)
    assert np.all(np.abs(C @ w) <= 1.0 + 2e-9)
    assert np.allclose(w, [1.0, 0.25], rtol=1e-8)  # on the segment, at the bound
    assert over == pytest.approx((2.0 - 1.0) / 2.0, rel=1e-8)
