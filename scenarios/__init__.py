"""crosswbc's shared vocabulary: the robot twin, contacts, tasks, stacks and scenario files.

Names are loaded on first use (PEP 562), so ``import scenarios`` (or one of its light
modules, such as :mod:`scenarios.errors`) loads neither numpy nor pinocchio nor MuJoCo, and
changes no process-wide setting. MuJoCo is loaded only by what needs it: the simulator, and a
robot's MuJoCo model (:attr:`Robot.mj_model`). Process settings for benchmarks and headless
rendering are an explicit call: :func:`scenarios.environment.configure_environment`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "Command": "command",
    "LevelReport": "command",
    "LevelStatus": "command",
    "Contact": "contacts",
    "PointContact": "contacts",
    "SlidingContact": "contacts",
    "SurfaceContact": "contacts",
    "ControllerError": "errors",
    "CrossWBCError": "errors",
    "InvalidInput": "errors",
    "ScenarioError": "errors",
    "StackMismatch": "errors",
    "Bound": "goals",
    "Sine": "goals",
    "Target": "goals",
    "Waypoints": "goals",
    "WorldObject": "world",
    "Kinematics": "kinematics",
    "Foot": "feet",
    "Sole": "feet",
    "Gains": "policies",
    "Robot": "robot",
    "available_robots": "robot",
    "load_robot": "robot",
    "Scenario": "scenario",
    "library_names": "toml_reader",
    "load_scenario": "toml_reader",
    "parse_scenario": "toml_reader",
    "Simulator": "sim",
    "Stack": "stack",
    "State": "stack",
    "AngularMomentumTask": "tasks",
    "ComTask": "tasks",
    "ConstraintSpec": "constraints",
    "EffortTask": "tasks",
    "ForceTask": "tasks",
    "FrameTask": "tasks",
    "InternalForceTask": "tasks",
    "GazeTask": "tasks",
    "JointLimitsTask": "constraints",
    "ObstacleTask": "constraints",
    "OrientationTask": "tasks",
    "PoseSwitch": "tasks",
    "PoseTask": "tasks",
    "PositionTask": "tasks",
    "PostureTask": "tasks",
    "Sphere": "constraints",
    "SwitchingPostureTask": "tasks",
    "Task": "tasks",
    "TaskTerm": "tasks",
    "balance_tasks": "tasks",
    "ContactLimits": "limits",
    "TorqueLimits": "limits",
    "JointBounds": "limits",
    "SupportRegion": "limits",
    "default_constraints": "limits",
    "SelfCollision": "self_collision",
    "CollisionPair": "self_collision",
    "Enforcement": "enforcement",
    "write_scenario": "scenario",
}

__all__ = [
    "AngularMomentumTask",
    "Bound",
    "CollisionPair",
    "ComTask",
    "Command",
    "ConstraintSpec",
    "Contact",
    "ContactLimits",
    "ControllerError",
    "CrossWBCError",
    "EffortTask",
    "Enforcement",
    "Foot",
    "ForceTask",
    "FrameTask",
    "Gains",
    "GazeTask",
    "InternalForceTask",
    "InvalidInput",
    "JointBounds",
    "JointLimitsTask",
    "Kinematics",
    "LevelReport",
    "LevelStatus",
    "ObstacleTask",
    "OrientationTask",
    "PointContact",
    "PoseSwitch",
    "PoseTask",
    "PositionTask",
    "PostureTask",
    "Robot",
    "Scenario",
    "ScenarioError",
    "SelfCollision",
    "Simulator",
    "Sine",
    "SlidingContact",
    "Sole",
    "Sphere",
    "Stack",
    "StackMismatch",
    "State",
    "SupportRegion",
    "SurfaceContact",
    "SwitchingPostureTask",
    "Target",
    "Task",
    "TaskTerm",
    "TorqueLimits",
    "Waypoints",
    "WorldObject",
    "available_robots",
    "balance_tasks",
    "default_constraints",
    "library_names",
    "load_robot",
    "load_scenario",
    "parse_scenario",
    "write_scenario",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'scenarios' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


if TYPE_CHECKING:  # the names as static analysis sees them
    from .command import Command, LevelReport, LevelStatus
    from .constraints import ConstraintSpec, JointLimitsTask, ObstacleTask, Sphere
    from .contacts import Contact, PointContact, SurfaceContact
    from .enforcement import Enforcement
    from .errors import ControllerError, CrossWBCError, InvalidInput, ScenarioError, StackMismatch
    from .feet import Foot, Sole
    from .goals import Bound, Sine, Target, Waypoints
    from .kinematics import Kinematics
    from .limits import ContactLimits, JointBounds, SupportRegion, TorqueLimits, default_constraints
    from .policies import Gains
    from .robot import Robot, available_robots, load_robot
    from .scenario import Scenario, write_scenario
    from .self_collision import CollisionPair, SelfCollision
    from .sim import Simulator
    from .stack import Stack, State
    from .tasks import (
        AngularMomentumTask,
        ComTask,
        EffortTask,
        FrameTask,
        GazeTask,
        OrientationTask,
        PoseSwitch,
        PoseTask,
        PositionTask,
        PostureTask,
        SwitchingPostureTask,
        Task,
        TaskTerm,
        balance_tasks,
    )
    from .toml_reader import library_names, load_scenario, parse_scenario
    from .world import WorldObject
