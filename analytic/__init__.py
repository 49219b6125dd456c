"""Sentis's support-consistent prioritized whole-body controller (dissertation ch. 2–6).

Public API:
    NullSpaceController: ``compute(state, stack) -> scenarios.Command``, ``reset()``.
    Support: support quantities Λs, J̄s, Ns, Φ*, SNs-bar (ch. 2, 6).
    prioritized_torques, macro_torques, LevelSpec: the multi-task law (ch. 3).
    SwitchingPostureTask: pose imitation with pose switching (ch. 4).
    ZmpBalanceTask: dynamic balance through the ZMP (3.65–3.67).

Modules: ``support`` (ch. 2, 6), ``prioritized`` (ch. 3), ``posture`` (ch. 4), ``constraints``
(ch. 5), ``balance`` (COG/ZMP), ``hybrid`` (hybrid force/position, internal forces),
``linalg`` (the thresholded pseudo-inverse's definition, spectra), ``kernels`` (the compiled
support quantities and recursion, numba), ``layout`` (the step's arrays, allocated once per
stack structure), ``controller`` (the control step).
"""

from . import self_collision  # noqa: F401  (registers its lowering: constraints.LOWERINGS)
from .balance import ZmpBalanceTask
from .controller import NullSpaceController
from .errors import NumericalFailure, StackMismatch
from .posture import SwitchingPostureTask
from .prioritized import LevelSpec, PrioritizedSolution, macro_torques, prioritized_torques
from .support import Support, free_floating_inertia, free_floating_inverse

__all__ = [
    "LevelSpec",
    "NullSpaceController",
    "NumericalFailure",
    "PrioritizedSolution",
    "StackMismatch",
    "Support",
    "SwitchingPostureTask",
    "ZmpBalanceTask",
    "free_floating_inertia",
    "free_floating_inverse",
    "macro_torques",
    "prioritized_torques",
]
