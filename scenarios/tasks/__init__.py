"""The task vocabulary shared by both controllers.

A task has a name, a priority (1 = highest; tasks of equal priority form one macro task,
eq. 3.7), a dimension, and evaluates at a state to a :class:`TaskTerm`: coordinates, Jacobian
J (m×nv), drift J̇v (classical acceleration at q̈ = 0, LOCAL_WORLD_ALIGNED), and the reference
acceleration a_ref of its goal-based policy (§3.2.5). A vector-coordinate task (``com``,
``position``, ``posture``) may hold a :class:`~scenarios.goals.Bound` instead of a goal: an
inequality task (Escande, Mansard, Wieber, IJRR 2014) that asks for nothing inside its
interval; the QP controller keeps it at its priority, the analytic law has no counterpart and
leaves it out (:attr:`scenarios.Stack.equality_levels`). Frame tasks use ``[linear; angular]``
world-aligned coordinates at the frame origin (m, rad); ``com`` uses the listed axes in x, y, z
order; ``posture`` the listed joints (rad).

:class:`ForceTask` and :class:`InternalForceTask` have rows on the contact wrenches instead
of the motion (:mod:`scenarios.tasks.forces`).

:class:`EffortTask` is a criterion (a posture task whose reference descends a potential).
:class:`JointLimitsTask` and :class:`ObstacleTask` are not tasks but constraint specifications
(:class:`ConstraintSpec`): they never evaluate to a task term; the analytic controller turns
them into joint locks and repulsions above every level (chapter 5), the QP controller into
inequalities.

Every argument is checked where it is given (constructor) or resolved (:meth:`Task.bind`); a
bad one raises :class:`~scenarios.errors.InvalidParameter` or an unknown-name error whose
``key`` names the argument, which scenario files report as ``tasks[i].<key>``.
"""

from __future__ import annotations

from ..constraints import (
    MAX_RADIUS,
    ConstraintSpec,
    JointLimitsTask,
    ObstacleTask,
    Proximity,
    Sphere,
)
from .base import Task, TaskTerm
from .effort import EffortTask
from .forces import ContactForceTask, ForceTask, InternalForceTask
from .frames import FrameTask, GazeTask, OrientationTask, PoseTask, PositionTask
from .momentum import AngularMomentumTask, ComTask, balance_tasks
from .posture import PoseSwitch, PostureTask, SwitchingPostureTask

# The constraint specifications live in scenarios.constraints; they are re-exported here.
__all__ = [
    "MAX_RADIUS",
    "AngularMomentumTask",
    "ComTask",
    "ConstraintSpec",
    "ContactForceTask",
    "EffortTask",
    "ForceTask",
    "FrameTask",
    "GazeTask",
    "InternalForceTask",
    "JointLimitsTask",
    "ObstacleTask",
    "OrientationTask",
    "PoseSwitch",
    "PoseTask",
    "PositionTask",
    "PostureTask",
    "Proximity",
    "Sphere",
    "SwitchingPostureTask",
    "Task",
    "TaskTerm",
    "balance_tasks",
]
