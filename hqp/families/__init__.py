"""Inequality families of hqp, one module each (see :mod:`hqp.families.base`): level 0's
constraint items and the motion levels' bound tasks, and the registry that lowers a stack's
items to them (:mod:`hqp.families.registry`): importing this package registers every
module's lowering."""

from . import bounds, contact, self_collision, support, torque
from .base import ContactRows, Family, LevelRows, StepData, TaskFamily
from .bounds import BoundTask
from .cop import CentreOfPressure
from .friction import FrictionPyramid
from .joints import JointBounds, joint_acceleration_bounds
from .obstacles import DistanceRows
from .registry import LoweringContext, enforcement, lower
from .support import SupportLimits
from .torque import TorqueLimits
from .yaw import YawMoment

__all__ = [
    "BoundTask",
    "CentreOfPressure",
    "ContactRows",
    "DistanceRows",
    "Family",
    "FrictionPyramid",
    "JointBounds",
    "LevelRows",
    "LoweringContext",
    "StepData",
    "SupportLimits",
    "TaskFamily",
    "TorqueLimits",
    "YawMoment",
    "bounds",
    "contact",
    "enforcement",
    "joint_acceleration_bounds",
    "lower",
    "self_collision",
    "support",
    "torque",
]
