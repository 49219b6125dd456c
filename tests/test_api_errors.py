"""The library raises only named errors (CrossWBCError subclasses) on bad input, and importing
it changes nothing process-wide; the scenario validators hold under random bad values."""

from __future__ import annotations

import copy
import os
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import scenarios as sc
from analytic import NullSpaceController
from hqp import HQPController, HQPOptions
from scenarios.errors import (
    CrossWBCError,
    InvalidInput,
    InvalidParameter,
    ScenarioError,
    StackMismatch,
    UnknownJoint,
    UnknownNameError,
)

from .helpers import robot_named
from .test_scenarios import MINIMAL


def _standing(robot):
    return sc.State(robot.standing_configuration("stand"), np.zeros(robot.nv), 0.0)


def _stack(robot):
    return sc.Stack(
        robot,
        [sc.ComTask("balance", axes="xy"), sc.PostureTask("posture", priority=2)],
        [sc.SurfaceContact(f) for f in robot.soles],
    )


def test_command_level_of_an_unknown_task_is_a_named_error(g1):
    cmd = NullSpaceController(g1).compute(_standing(g1), _stack(g1))
    with pytest.raises(UnknownNameError, match="balance"):
        cmd.level("nope")


CONTROLLERS = {"analytic": NullSpaceController, "hqp": HQPController}


@pytest.mark.parametrize("name", CONTROLLERS)
def test_states_accept_lists_and_refuse_what_is_not_a_state(g1, name):
    q0 = g1.standing_configuration("stand")
    state = sc.State(list(q0), [0.0] * g1.nv, 0.0)
    assert isinstance(state.q, np.ndarray) and state.q.dtype == float
    controller = CONTROLLERS[name](g1)
    controller.compute(state, _stack(g1))  # lists are fine
    with pytest.raises(InvalidInput, match=r"scenarios\.State"):
        controller.compute(None, None)
    with pytest.raises(InvalidInput, match=r"scenarios\.Stack"):
        controller.compute(state, None)
    with pytest.raises(InvalidInput, match="array of numbers"):
        sc.State(None, None, 0.0)


def test_a_state_needs_its_time(g1):
    """Without ``t`` every trajectory would be sampled at one instant (goals held still)."""
    q0 = g1.standing_configuration("stand")
    with pytest.raises(TypeError, match="'t'"):
        sc.State(q0, np.zeros(g1.nv))  # type: ignore[call-arg]


@pytest.mark.parametrize("name", CONTROLLERS)
@pytest.mark.parametrize("quaternion", [[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 2.0]])
def test_base_quaternions_must_be_unit(g1, quaternion, name):
    q = g1.standing_configuration("stand")
    q[3:7] = quaternion
    with pytest.raises(InvalidInput, match="unit norm"):
        CONTROLLERS[name](g1).compute(sc.State(q, np.zeros(g1.nv), 0.0), _stack(g1))


def test_both_controllers_default_to_the_thesis_cutoff():
    """κ = 20 by default in both (eq. 3.41–3.42), so hand-built comparisons judge alike."""
    import inspect

    cutoff = inspect.signature(NullSpaceController).parameters["cond_cutoff"].default
    assert cutoff == HQPOptions().cond_cutoff == 20.0


BAD_CALLS = {
    "analytic without a robot": lambda g1: NullSpaceController(None),
    "hqp without a robot": lambda g1: HQPController("g1"),
    "a cutoff that is no number": lambda g1: NullSpaceController(g1, cond_cutoff="20"),
    "options that are a dict": lambda g1: HQPController(g1, options={"mode": "strict"}),
    "an unknown fallback backend": lambda g1: HQPController(
        g1, options=HQPOptions(fallback_solver="quadprg")
    ),
    "a number option that is a string": lambda g1: HQPOptions(dt="0.002"),
    "a number option that is None": lambda g1: HQPOptions(position_factor=None),
    "facets that are no integer": lambda g1: sc.ContactLimits(facets=4.5),
    "a switch that is a string": lambda g1: HQPOptions(fast_path="no"),
    "a constraint switch that is a string": lambda g1: sc.ContactLimits(torsion="no"),
    "a CoP scale above one": lambda g1: sc.ContactLimits(cop_scale=1.5),
    "a constraint that is a string": lambda g1: sc.Stack(g1, [], constraints=["torque_limits"]),
    "a constraint named as a task": lambda g1: sc.Stack(
        g1, [sc.ComTask("torque_limits")], constraints=[sc.TorqueLimits()]
    ),
    "self-collision without pairs": lambda g1: sc.SelfCollision(pairs=[]),
    "self-collision with an unknown frame": lambda g1: sc.Stack(
        g1, [], constraints=[sc.SelfCollision(pairs=[sc.CollisionPair("nope", "pelvis")])]
    ),
    "a negative priority weight": lambda g1: HQPOptions(mode="weighted", priority_weights={1: -1}),
    "a stack without a robot": lambda g1: sc.Stack(None, [sc.ComTask("c")]),
    "a stack of None tasks": lambda g1: sc.Stack(g1, None),
    "a contact that is no Contact": lambda g1: sc.Stack(g1, [sc.ComTask("c")], ["left_foot"]),
    "a contact friction that is a string": lambda g1: sc.SurfaceContact("f", friction="1"),
    "joints of the wrong length": lambda g1: g1.standing_configuration(np.zeros(3)),
    "a joint value that is a string": lambda g1: g1.joint_vector({"left_knee_joint": "a"}),
    "a scenario that is a number": lambda g1: sc.load_scenario(3),
}


@pytest.mark.parametrize("call", BAD_CALLS.values(), ids=BAD_CALLS)
def test_constructors_refuse_wrong_types_with_named_errors(g1, call):
    """Wrong types at the API's entry points are named errors, not AttributeError or a
    TypeError from deep inside (nor accepted, to fail at the first step)."""
    with pytest.raises(CrossWBCError):
        call(g1)


@pytest.mark.parametrize("priority", [1.5, 0, -1, True, "1"])
def test_priorities_are_integers_from_one(priority):
    with pytest.raises(InvalidParameter) as err:
        sc.ComTask("c", priority=priority)
    assert err.value.key == "priority"


def test_an_empty_stack_gives_the_passive_command(g1):
    """Documented choice: no motion task, no active constraint: τ = 0 (eq. 3.30 over no
    level), and q̈ is the constrained motion under gravity."""
    stack = sc.Stack(g1, [], [sc.SurfaceContact(f) for f in g1.soles])
    assert stack.levels == []
    cmd = NullSpaceController(g1).compute(_standing(g1), stack)
    np.testing.assert_array_equal(cmd.tau, np.zeros(g1.n))
    assert np.isfinite(cmd.qdd).all()


def test_a_stack_of_another_robot_is_a_stack_mismatch(g1):
    talos = robot_named("talos")
    with pytest.raises(StackMismatch):
        NullSpaceController(g1).compute(_standing(g1), _stack(talos))
    import analytic

    assert analytic.StackMismatch is StackMismatch is sc.StackMismatch


def test_constraints_are_not_tasks(g1):
    sphere = sc.Sphere(centre=(0.5, 0.0, 1.0), radius=0.1)
    ball = sc.ObstacleTask("ball", frames=["right_rubber_hand"], sphere=sphere)
    limits = sc.JointLimitsTask()
    for spec in (ball, limits):
        assert isinstance(spec, sc.ConstraintSpec) and not isinstance(spec, sc.Task)
        assert not hasattr(spec, "evaluate") and not hasattr(spec, "target")
    stack = sc.Stack(g1, [sc.ComTask("balance"), ball, limits])
    assert stack.constraints == (ball, limits, *stack.items)  # then the default items
    assert [c.kind for c in stack.items] == [c.kind for c in sc.default_constraints()]
    assert [t.name for _, tasks in stack.levels for t in tasks] == ["balance"]
    assert ball.frame_ids == (g1.frame_id("right_rubber_hand"),)
    with pytest.raises(InvalidParameter, match="frames"):
        sc.ObstacleTask("ball", frames=[], sphere=sphere)
    with pytest.raises(InvalidParameter, match="radius"):
        sc.Sphere(centre=(0.0, 0.0, 0.0), radius=0.0)


def test_effort_binding_checks_its_joints(g1):
    with pytest.raises(UnknownJoint) as err:
        sc.Stack(g1, [sc.EffortTask(weights={"kne": 2.0})])
    assert err.value.key == "weights.kne"
    with pytest.raises(InvalidParameter):
        sc.EffortTask(weights={"left_knee_joint": -1.0})


def test_public_accessors_for_other_modules(g1):
    hand = sc.PositionTask(
        "hand", frame="right_rubber_hand", target=sc.Target(relative=(0.1, 0, 0))
    )
    posture = sc.PostureTask("posture", joints=["left_knee_joint", "right_knee_joint"])
    sc.Stack(g1, [hand, posture])
    assert hand.frame_id == g1.frame_id("right_rubber_hand")
    assert posture.joint_names == ("left_knee_joint", "right_knee_joint")
    assert g1.has_frame("right_rubber_hand") and not g1.has_frame("nope")
    assert g1.frame_ids["right_rubber_hand"] == hand.frame_id
    with pytest.raises(TypeError):
        g1.frame_ids["x"] = 1  # read-only
    kin = sc.Kinematics(g1)
    state = _standing(g1)
    kin.update(state.q, state.v)
    assert not hand.started
    hand.start(kin)
    x_des, _, _ = hand.goal(0.0)
    assert hand.started
    np.testing.assert_allclose(x_des - hand.evaluate(kin, 0.0).x, [0.1, 0.0, 0.0], atol=1e-12)


def test_the_package_exports_scenario_loading():
    assert sc.load_scenario("reach_gaze").name == "reach_gaze"
    assert "reach_gaze" in sc.library_names()


def test_importing_the_library_sets_nothing_and_loads_no_mujoco():
    code = (
        "import os, sys\n"
        "import scenarios, analytic, hqp\n"
        "from scenarios import Stack, load_robot\n"
        "load_robot('g1')\n"
        "assert 'mujoco' not in sys.modules, 'mujoco loaded'\n"
        "for var in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS', 'MUJOCO_GL'):\n"
        "    assert var not in os.environ, var\n"
    )
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "MUJOCO_GL")
    }
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-1500:]


def test_the_cli_sets_the_process_environment_before_numpy():
    code = (
        "import os, sys\n"
        "from compare import cli\n"
        "assert 'numpy' not in sys.modules, 'numpy loaded by importing the CLI'\n"
        "assert cli.main(['list']) == 0\n"
        "assert os.environ['OPENBLAS_NUM_THREADS'] == '1'\n"
    )
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-1500:]


# -- property tests of the validators ---------------------------------------------------------
BASE = tomllib.loads(MINIMAL)
values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.one_of(st.floats(), st.text(max_size=3), st.integers()), max_size=4),
    st.dictionaries(st.text(max_size=6), st.integers(), max_size=2),
)
PATHS = [
    ("duration",),
    ("dt",),
    ("name",),
    ("robot",),
    ("initial_pose",),
    ("contacts", 0, "frame"),
    ("contacts", 0, "friction"),
    ("tasks", 0, "kp"),
    ("tasks", 0, "priority"),
    ("tasks", 0, "axes"),
    ("tasks", 0, "target"),
    ("tasks", 0, "trajectory"),
    ("tasks", 0, "kind"),
    ("tasks", 0, "weight"),
    ("world",),
    ("expect",),
    ("phases",),
    ("pushes",),
    ("compare",),
    ("seed",),
    ("decimation",),
    ("description",),
    ("tasks", 0, "name"),
    ("contacts", 0, "kind"),
    ("contacts", 0, "min_force"),
]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(PATHS), value=values)
def test_any_bad_value_is_a_scenario_error_at_its_key(path, value):
    """Whatever value a key holds, the file either loads or fails with a ScenarioError whose
    key starts at that key: never another exception."""
    raw = copy.deepcopy(BASE)
    node = raw
    for part in path[:-1]:
        node = node[part]
    if value is None:
        node.pop(path[-1], None)
    else:
        node[path[-1]] = value
    try:
        scenario = sc.parse_scenario(raw, file="f.toml")
        scenario.check(robot_named("g1"))
    except ScenarioError as err:
        assert err.file == "f.toml"
        top = path[0] if path[0] not in ("contacts", "tasks") else f"{path[0]}[{path[1]}]"
        related = {"dt": ("duration",), "decimation": ("duration",)}.get(
            top, ()
        )  # a step longer than the run
        assert err.key.startswith((top, *related)) or err.key == "tasks", (err.key, path)
        assert "\n" not in str(err)
    except CrossWBCError as err:  # pragma: no cover - the failure this test looks for
        pytest.fail(f"{type(err).__name__} instead of ScenarioError: {err}")
