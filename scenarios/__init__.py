"""crosswbc's shared vocabulary: the robot twin, contacts, tasks, stacks and scenario files."""

from .environment import configure_environment

configure_environment()  # before anything imports mujoco or numpy

# ruff: noqa: E402

from .command import Command, LevelReport
from .contacts import Contact, PointContact, SurfaceContact
from .errors import CrossWBCError
from .goals import Sine, Target, Waypoints
from .kinematics import Kinematics
from .policies import Gains
from .robot import Robot, Sole, available_robots, load_robot
from .sim import Simulator
from .stack import Stack, State
from .tasks import (
    ComTask,
    EffortTask,
    GazeTask,
    JointLimitsTask,
    ObstacleTask,
    OrientationTask,
    PoseSwitch,
    PoseTask,
    PositionTask,
    PostureTask,
    Sphere,
    SwitchingPostureTask,
    Task,
    TaskTerm,
)

__all__ = [
    "ComTask",
    "Command",
    "Contact",
    "CrossWBCError",
    "EffortTask",
    "Gains",
    "GazeTask",
    "JointLimitsTask",
    "Kinematics",
    "LevelReport",
    "ObstacleTask",
    "OrientationTask",
    "PointContact",
    "PoseSwitch",
    "PoseTask",
    "PositionTask",
    "PostureTask",
    "Robot",
    "Simulator",
    "Sine",
    "Sole",
    "Sphere",
    "Stack",
    "State",
    "SurfaceContact",
    "SwitchingPostureTask",
    "Target",
    "Task",
    "TaskTerm",
    "Waypoints",
    "available_robots",
    "load_robot",
]
