"""Inequality families of hqp's level 0, one module each (see :mod:`hqp.families.base`),
and the registry that lowers a stack's constraint items to them
(:mod:`hqp.families.registry`): importing this package registers every module's lowering."""

from . import contact, self_collision, support, torque
from .base import ContactRows, Family, StepData
from .cop import CentreOfPressure
from .friction import FrictionPyramid
from .joints import JointBounds, joint_acceleration_bounds
from .obstacles import DistanceRows
from .registry import LoweringContext, enforcement, lower
from .support import SupportLimits
from .torque import TorqueLimits
from .yaw import YawMoment

__all__ = [
    "CentreOfPressure",
    "ContactRows",
    "DistanceRows",
    "Family",
    "FrictionPyramid",
    "JointBounds",
    "LoweringContext",
    "StepData",
    "SupportLimits",
    "TorqueLimits",
    "YawMoment",
    "contact",
    "enforcement",
    "joint_acceleration_bounds",
    "lower",
    "self_collision",
    "support",
    "torque",
]
