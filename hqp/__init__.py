"""Hierarchical QP whole-body torque control (lexicographic cascade with contacts, friction,
torque and joint limits), QP backend chosen by name.

Public API: :class:`HQPController`, :class:`HQPOptions`, :func:`available_solvers`,
:class:`SolverNotFound`, :class:`LevelInfeasible`, :func:`joint_acceleration_bounds`.
"""

from .constraints import joint_acceleration_bounds
from .controller import HQPController, HQPOptions
from .errors import LevelInfeasible, SolverNotFound
from .solvers import available_solvers

__all__ = [
    "HQPController",
    "HQPOptions",
    "LevelInfeasible",
    "SolverNotFound",
    "available_solvers",
    "joint_acceleration_bounds",
]
