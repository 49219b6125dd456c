"""Hierarchical QP whole-body torque control: the prioritized hierarchy with contacts,
friction, torque and joint limits, strict or robust, solved in one call or level by level
with a QP backend chosen by name.

Public API: :class:`HQPController`, :class:`HQPOptions`, :func:`available_solvers`,
:class:`SolverNotFound`, :class:`LevelInfeasible`, :func:`joint_acceleration_bounds`.
"""

from .controller import HQPController, HQPOptions
from .errors import LevelInfeasible, SolverNotFound
from .families import joint_acceleration_bounds
from .solvers import available_solvers

__all__ = [
    "HQPController",
    "HQPOptions",
    "LevelInfeasible",
    "SolverNotFound",
    "available_solvers",
    "joint_acceleration_bounds",
]
