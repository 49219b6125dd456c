"""The support region (scenarios.support) and hqp's support rows (hqp.families.support): what
a flat stance gives the COG at nominal load, the ZMP and capture-point rows on its edges, and a
COG task that asks for more being blocked by them instead of met through the centroidal
angular momentum."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

import analytic
import hqp
from hqp.families.base import StepData
from hqp.families.support import SupportLimits
from hqp.layout import StepLayout
from scenarios import (
    AngularMomentumTask,
    ComTask,
    Gains,
    OrientationTask,
    PointContact,
    PostureTask,
    Stack,
    State,
    SurfaceContact,
    Target,
    balance_tasks,
)
from scenarios.errors import InvalidInput
from scenarios.kinematics import Kinematics
from scenarios.limits import ContactLimits, SupportRegion, default_constraints
from scenarios.support import GRAVITY, MAX_TILT, SupportGeometry, nominal_zmp, support_usage

from .helpers import limits, robot_named

TORSO = {"g1": "torso_link", "talos": "torso_2_link"}


def _kin(robot, q=None, v=None) -> Kinematics:
    kin = Kinematics(robot)
    kin.update(
        robot.standing_configuration("stand") if q is None else q,
        np.zeros(robot.nv) if v is None else v,
    )
    return kin


def _soles(robot, frames=None, **kw):
    return [SurfaceContact(f, **kw).bind(robot) for f in (frames or robot.soles)]


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_the_polygon_is_the_hull_of_the_scaled_soles(name):
    robot = robot_named(name)
    kin = _kin(robot)
    contacts = _soles(robot)
    region = SupportGeometry(contacts, scale=0.8, facets=4).region(kin)
    corners = []
    for c in contacts:
        M = kin.placement(robot.frame_id(c.frame))
        corners.append(M.translation + c.sole.scaled(0.8).corners() @ M.rotation.T)
    P = np.vstack(corners)
    hull = ConvexHull(P[:, :2])
    assert len(region.vertices) == len(hull.vertices)
    np.testing.assert_allclose(
        sorted(map(tuple, region.vertices)), sorted(map(tuple, P[hull.vertices, :2])), atol=1e-12
    )
    # Counter-clockwise with outward normals: every corner inside every edge.
    assert np.all(region.normals @ P[:, :2].T <= region.offsets[:, None] + 1e-12)
    area = 0.5 * np.sum(np.cross(region.vertices, np.roll(region.vertices, -1, axis=0)))
    assert area == pytest.approx(hull.volume, rel=1e-12)
    assert region.height == pytest.approx(P[:, 2].mean(), abs=1e-12)


def test_friction_facets_merge_by_direction_and_keep_the_smallest_mu():
    g1 = robot_named("g1")
    kin = _kin(g1)
    left, right = g1.soles
    contacts = [SurfaceContact(left, friction=0.5).bind(g1), SurfaceContact(right).bind(g1)]
    region = SupportGeometry(contacts, scale=1.0, facets=4).region(kin)
    assert len(region.directions) == 4  # parallel soles: one set of facets
    np.testing.assert_allclose(region.friction, 0.5 * np.cos(np.pi / 4))


def test_no_region_on_a_tilted_contact_or_without_area():
    g1 = robot_named("g1")
    q = g1.standing_configuration("stand")
    tilt = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, MAX_TILT + 0.05, 0.0))
    q[3:7] = (tilt * pin.Quaternion(q[3:7])).coeffs()
    contacts = _soles(g1)
    assert SupportGeometry(contacts, scale=0.8, facets=4).region(_kin(g1, q)) is None
    points = [PointContact(f).bind(g1) for f in g1.soles]  # two points: a segment
    assert SupportGeometry(points, scale=0.8, facets=4).region(_kin(g1)) is None
    assert SupportGeometry([], scale=0.8, facets=4).region(_kin(g1)) is None


def test_usage_is_one_on_the_edge_of_the_polygon():
    g1 = robot_named("g1")
    kin = _kin(g1)
    region = SupportGeometry(_soles(g1), scale=1.0, facets=64).region(kin)
    com = kin.com
    w2 = GRAVITY / (com[2] - region.height)
    # The ZMP on the midpoint of each edge.
    for i in range(len(region.vertices)):
        p = 0.5 * (region.vertices[i] + region.vertices[(i + 1) % len(region.vertices)])
        acc = np.concatenate([w2 * (com[:2] - p), [0.0]])
        np.testing.assert_allclose(nominal_zmp(region, com, acc), p, atol=1e-12)
        assert support_usage(region, com, acc)[0] == pytest.approx(1.0, abs=1e-9)
    acc = np.array([0.5 * GRAVITY * np.cos(np.pi / 64), 0.0, 0.0])  # half of μ = 1
    assert support_usage(region, com, acc)[1] == pytest.approx(0.5, rel=1e-12)


def _rows(robot, kin, stack, options=None):
    """The support family's rows at the state of ``kin`` (on q̈: the first nv columns)."""
    options = options or hqp.HQPOptions()
    layout = StepLayout(robot, stack.contacts, stack.levels, stack.constraints, options)
    (family,) = [f for f in layout.families if isinstance(f, SupportLimits)]
    rot = [kin.placement(robot.frame_id(c.frame)).rotation for c in stack.contacts]
    step = StepData(kin, 0.0, layout.blocks, rot, layout._T, layout._t0, robot.mass, np.array(rot))
    C = np.zeros((family.rows, layout.nx))
    lower, upper = np.zeros(family.rows), np.zeros(family.rows)
    family.fill(step, C, lower, upper)
    return family, C[:, : robot.nv], lower, upper


def _cog_stack(robot, contacts=None, **com):
    tasks = [ComTask("com", axes="xy", priority=1, **com), PostureTask("posture", priority=2)]
    return Stack(robot, tasks, contacts if contacts is not None else _soles(robot))


@pytest.mark.parametrize("speed", [0.0, 0.3])
def test_the_edge_rows_put_the_zmp_and_the_capture_point_on_the_edge(speed):
    """At its lower bound an edge row's COG acceleration puts the nominal ZMP (3.63) on the
    edge; at its upper bound the capture point is on it one control period later (the
    integrator of the simulation: semi-implicit Euler)."""
    g1 = robot_named("g1")
    v = np.zeros(g1.nv)
    v[0] = speed  # the base moving forward: so does the COG
    kin = _kin(g1, v=v)
    stack = _cog_stack(g1)
    family, C, lower, upper = _rows(g1, kin, stack)
    margin = SupportRegion().scale
    region = SupportGeometry(
        stack.contacts, scale=ContactLimits().cop_scale * margin, facets=4, friction_scale=margin
    ).region(kin)
    m = len(region.offsets)
    drift = kin.com_drift[:2]
    x, xd = kin.com[:2], kin.com_velocity[:2]
    w = region.omega(kin.com)
    dt = hqp.HQPOptions().dt
    for i in range(m):
        n = region.normals[i]
        np.testing.assert_allclose(C[i], n @ kin.Jcom[:2], atol=1e-14)
        acc = lower[i] + n @ drift  # n·ẍ at the bound
        p = x - acc * n / w**2  # the ZMP of that acceleration along n
        assert n @ p == pytest.approx(region.offsets[i], abs=1e-12)
        acc = upper[i] + n @ drift
        if upper[i] > lower[i]:
            xd_next = n @ xd + dt * acc
            x_next = n @ x + dt * xd_next
            assert x_next + xd_next / w == pytest.approx(region.offsets[i], abs=1e-9)
    assert np.all(np.isinf(lower[m:]))  # unused edge rows and the facets: no lower bound
    names = family.names()
    assert [n for n in names[0] if n] == [
        f"support:zmp_{d}" for d in ("y_min", "x_max", "y_max", "x_min")
    ]
    assert "support:friction_x_max" in names[1] and "support:capture_x_max" in names[1]


def test_a_capture_point_outside_leaves_the_zmp_on_the_edge():
    g1 = robot_named("g1")
    v = np.zeros(g1.nv)
    v[0] = 2.0  # the capture point far ahead of the toes
    kin = _kin(g1, v=v)
    family, _, lower, upper = _rows(g1, kin, _cog_stack(g1))
    front = [i for i, n in enumerate(family.names()[0]) if "zmp_x_max" in n]
    assert front and all(upper[i] == lower[i] for i in front)


def test_the_rows_come_with_a_horizontal_cog_task_that_leaves_a_channel_open():
    g1 = robot_named("g1")
    applies = SupportLimits.applies
    posture = PostureTask("posture", priority=3)
    assert applies([(1, [ComTask("c", axes="xy")]), (2, [posture])])
    assert applies([(1, [ComTask("c", axes="xyz")]), (2, [posture])])  # L is free
    assert applies([(1, [ComTask("c", axes="xy"), AngularMomentumTask("m")])])  # z is free
    assert not applies([(1, balance_tasks()), (2, [posture])])  # the six centroidal rows
    assert not applies(
        [(1, [AngularMomentumTask("m"), ComTask("z", axes="z")]), (2, [ComTask("c", axes="xy")])]
    )
    assert not applies([(1, [ComTask("z", axes="z")]), (2, [posture])])  # no horizontal COG
    assert not applies([(1, [posture])])
    layout = StepLayout(
        g1, _soles(g1), [(1, balance_tasks())], default_constraints(), hqp.HQPOptions()
    )
    assert not any(isinstance(f, SupportLimits) for f in layout.families)


def _blocked_step(robot, support: bool, *, friction=1.0):
    """One step of a COG task asking for 2.5 m/s² forward (more than the soles' CoP gives
    at G1's height: about 1 m/s²), torso and posture below it, standing still."""
    tasks = [
        ComTask(
            "com",
            axes="xy",
            priority=1,
            target=Target(relative=(0.025, 0.0)),
            gains=Gains(kp=100.0),
        ),
        OrientationTask("torso", frame=TORSO[robot.name], priority=2),
        PostureTask("posture", priority=3, pose="stand"),
    ]
    stack = Stack(
        robot, tasks, _soles(robot, friction=friction), constraints=limits(support=support)
    )
    ctrl = hqp.HQPController(robot)
    state = State(robot.standing_configuration("stand"), np.zeros(robot.nv), 0.0)
    cmd = ctrl.compute(state, stack)
    kin = _kin(robot)
    Ag, dAg, _ = kin.centroidal()
    return cmd, kin, Ag @ cmd.qdd + dAg


@pytest.mark.parametrize("name", ["g1", "talos"])
def test_a_cog_task_beyond_the_support_is_blocked_not_met_through_the_momentum(name):
    """The issue's hypothesis at one step: without the support rows the COG level is met
    (residual ≈ 0) although the CoP is at the soles' edge — through a rate of angular momentum
    and a vertical acceleration; with them the level is blocked by the ZMP rows, and the
    commanded COG acceleration is what the support gives at nominal load."""
    robot = robot_named(name)
    free, _, rate_free = _blocked_step(robot, False)
    com = free.level("com")
    assert com.residuals["com"] < 1e-6 * np.linalg.norm(com.a_ref)  # met ...
    assert any("cop_x" in a for a in free.active)  # ... with the CoP at the edge ...
    # ... by a pitch rate of angular momentum (N·m) and a vertical one of linear momentum (N).
    assert abs(rate_free[4]) > 10.0 and abs(rate_free[2]) > 0.1 * robot.mass * GRAVITY
    cmd, kin, _ = _blocked_step(robot, True)
    com = cmd.level("com")
    assert com.residuals["com"] > 0.1 * np.linalg.norm(com.a_ref)  # blocked ...
    # ... by the ZMP at the heels (a forward acceleration puts it behind the COG).
    assert any(r.startswith("support:zmp_x_min") for r in com.blocked_by)
    region = SupportGeometry(
        [SurfaceContact(f).bind(robot) for f in robot.soles], scale=0.8, facets=4
    ).region(kin)
    acc = kin.Jcom @ cmd.qdd + kin.com_drift
    assert support_usage(region, kin.com, acc)[0] <= 1.0 + 1e-6


def test_where_nothing_binds_the_rows_change_nothing():
    """Standing, small COG offsets: the rows are inactive, hqp with them equals the analytic
    law (and hqp without them) to rounding."""
    g1 = robot_named("g1")
    rng = np.random.default_rng(3)
    state = State(g1.standing_configuration("stand"), np.zeros(g1.nv), 0.0)
    for _ in range(5):
        target = Target(relative=tuple(rng.uniform(-0.002, 0.002, 2)))
        ana = analytic.NullSpaceController(g1).compute(state, _cog_stack(g1, target=target))
        on = hqp.HQPController(g1).compute(state, _cog_stack(g1, target=target))
        off = hqp.HQPController(g1).compute(
            state, _cog_stack(g1, target=target).with_constraints(limits(support=False))
        )
        assert not [a for a in on.active if a.startswith("support:")]
        np.testing.assert_allclose(on.tau, off.tau, atol=1e-9)
        scale = max(1.0, np.abs(ana.tau).max())
        assert np.abs(on.tau - ana.tau).max() / scale < 1e-8


@pytest.mark.parametrize("value", [0.0, -0.5, 1.2])
def test_a_support_scale_outside_zero_one_is_refused(value):
    with pytest.raises(InvalidInput, match="scale"):
        SupportRegion(scale=value)


@pytest.mark.parametrize("robot_name", ["g1", "talos"])
@pytest.mark.parametrize("friction", [0.3, 0.1])
def test_with_the_rows_blocking_the_one_call_solve_meets_each_level_as_the_cascade(
    robot_name, friction
):
    """A COG offset beyond the soles (1 m/s² asked), blocked by the support's rows: the
    one-call hierarchical solve (hidaqp, polished) reaches every level's optimum of the
    exact quadprog cascade, to the solver's tolerance relative to what the level asks (on
    Talos the lower levels sit on a degenerate vertex: q̈ itself differs by 1e-4, the levels'
    residuals by 3e-7)."""
    from .test_hqp import four_level_stack, standing

    robot = robot_named(robot_name)
    stack = four_level_stack(robot, friction=friction, com=(0.01, 0.0))
    ref_options = hqp.HQPOptions(hierarchy="strict", active_set_guess=False)
    ref = hqp.HQPController(robot, solver="quadprog", options=ref_options).compute(
        standing(robot), stack
    )
    cmd = hqp.HQPController(robot, options=hqp.HQPOptions(hierarchy="strict")).compute(
        standing(robot), stack
    )
    assert cmd.failure is None
    for c in (ref, cmd):  # blocked by the ZMP (mu = 0.3) or the friction at nominal load (0.1)
        assert [a for a in c.active if a.startswith("support:")]
    for got, want in zip(cmd.levels, ref.levels, strict=True):
        for name, r in want.residuals.items():
            asked = max(1.0, float(np.linalg.norm(want.a_ref)))
            assert got.residuals[name] <= r + 1e-6 * max(asked, r), (want.priority, name)
