"""Every public task constructor shows its parameters: explicit, keyword-only, typed and
documented (``help()``, editors), with no ``**kwargs`` hiding them."""

from __future__ import annotations

import inspect

import pytest

import scenarios as sc
from scenarios.tasks import ConstraintSpec, Task

PUBLIC = sorted(
    (
        getattr(sc, name)
        for name in sc.__all__
        if isinstance(getattr(sc, name), type)
        and issubclass(getattr(sc, name), Task | ConstraintSpec)
    ),
    key=lambda cls: cls.__name__,
)


def _documented(obj, parameter: str) -> bool:
    """Whether ``parameter`` is described in the docstring of ``obj`` or of a base class (an
    ``Args:`` entry, alone or in a group such as ``priority, gains, weight:``)."""
    for cls in getattr(obj, "__mro__", (obj,)):
        doc = inspect.getdoc(cls) or ""
        for line in doc.splitlines():
            head = line.strip().split(":", 1)[0]
            if ":" in line and parameter in [w.strip() for w in head.split(",")]:
                return True
    return False


def test_the_public_task_classes_are_all_checked():
    names = {cls.__name__ for cls in PUBLIC}
    assert {"ComTask", "PositionTask", "GazeTask", "PostureTask", "EffortTask"} <= names
    assert {"JointLimitsTask", "ObstacleTask", "SwitchingPostureTask", "Task"} <= names


@pytest.mark.parametrize("obj", [*PUBLIC, sc.balance_tasks], ids=lambda o: o.__name__)
def test_constructors_have_explicit_keyword_only_typed_documented_parameters(obj):
    params = list(inspect.signature(obj).parameters.values())
    kinds = {p.kind for p in params}
    assert inspect.Parameter.VAR_KEYWORD not in kinds, f"{obj.__name__} takes **kwargs"
    assert inspect.Parameter.VAR_POSITIONAL not in kinds, f"{obj.__name__} takes *args"
    positional = [p.name for p in params if p.kind is not inspect.Parameter.KEYWORD_ONLY]
    assert positional in ([], ["name"]), f"{obj.__name__}: only the name is positional"
    for p in params:
        assert p.annotation is not inspect.Parameter.empty, f"{obj.__name__}({p.name}) untyped"
        if p.name != "name":
            assert _documented(obj, p.name), f"{obj.__name__}({p.name}) is not documented"


def test_motion_tasks_take_every_goal_argument():
    """Frame tasks inherit FrameTask's constructor; each shows the common arguments."""
    common = {"priority", "gains", "target", "trajectory", "weight", "bound"}
    for cls in (sc.ComTask, sc.PositionTask, sc.OrientationTask, sc.PoseTask, sc.GazeTask):
        assert common <= set(inspect.signature(cls).parameters), cls.__name__
    assert {"frame"} <= set(inspect.signature(sc.PositionTask).parameters)
    assert {"joints", "pose"} <= set(inspect.signature(sc.PostureTask).parameters)
    assert {"target", "trajectory", "weight", "bound"} <= set(
        inspect.signature(sc.balance_tasks).parameters
    )


def test_an_unknown_argument_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match="'frme'"):
        sc.PositionTask("hand", frme="right_rubber_hand")


def test_validation_messages_are_unchanged():
    with pytest.raises(sc.CrossWBCError, match="orientation tasks take no bound"):
        sc.OrientationTask("o", frame="torso_link", bound=sc.Bound(lower=(0.0, 0.0, 0.0)))
    with pytest.raises(sc.CrossWBCError, match="a bound task has no pose"):
        sc.PostureTask("p", pose="stand", bound=sc.Bound(lower=(0.0,)))
    with pytest.raises(sc.CrossWBCError, match="a subset of 'xyz'"):
        sc.ComTask("c", axes="xq")


def test_angular_momentum_defaults_to_its_damping_rate():
    assert sc.AngularMomentumTask("k").gains == sc.Gains(kp=10.0)
    assert sc.AngularMomentumTask("k", gains=None).gains == sc.Gains(kp=10.0)
    assert sc.ComTask("c").gains == sc.Gains(kp=100.0)
    balance, momentum = sc.balance_tasks(priority=2, com_kp=300.0, momentum_kp=8.0, weight=2.0)
    assert (balance.priority, balance.gains.kp, balance.weight) == (2, 300.0, 2.0)
    assert (momentum.priority, momentum.gains.kp, momentum.weight) == (2, 8.0, 1.0)
