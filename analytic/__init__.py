"""Sentis's support-consistent prioritized whole-body controller (dissertation ch. 2–6).

Public API:
    NullSpaceController: ``compute(state, stack) -> scenarios.Command``, ``reset()``.
    Support: support quantities Λs, J̄s, Ns, Φ*, SNs-bar (ch. 2, 6).
    prioritized_torques, macro_torques, LevelSpec: the multi-task law (ch. 3).
"""

from .controller import NullSpaceController
from .errors import NumericalFailure, StackMismatch
from .prioritized import LevelSpec, PrioritizedSolution, macro_torques, prioritized_torques
from .support import Support, free_floating_inertia, free_floating_inverse

__all__ = [
    "LevelSpec",
    "NullSpaceController",
    "NumericalFailure",
    "PrioritizedSolution",
    "StackMismatch",
    "Support",
    "free_floating_inertia",
    "free_floating_inverse",
    "macro_torques",
    "prioritized_torques",
]
