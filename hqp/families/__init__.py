"""Inequality families of hqp's level 0, one module each (see :mod:`hqp.families.base`)."""

from .base import ContactRows, Family, StepData
from .cop import CentreOfPressure
from .friction import FrictionPyramid
from .joints import JointBounds, joint_acceleration_bounds
from .obstacles import ObstacleDistances
from .support import SupportLimits
from .torque import TorqueLimits
from .yaw import YawMoment

__all__ = [
    "CentreOfPressure",
    "ContactRows",
    "Family",
    "FrictionPyramid",
    "JointBounds",
    "ObstacleDistances",
    "StepData",
    "SupportLimits",
    "TorqueLimits",
    "YawMoment",
    "joint_acceleration_bounds",
]
