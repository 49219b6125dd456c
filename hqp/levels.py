"""Rows of the cascade's objective levels.

A level is a weighted least-squares objective ``‖D (A x − b)‖²`` in ``x = [q̈; y]``:

* a task level (priority k of the stack): ``A = [J_i 0]``, ``b = a_ref,i − J̇_i v`` stacked over
  the level's tasks, ``D = diag(√w_i)`` (task weights inside a level);
* ``"gauss"``: Gauss's acceleration energy ``(q̈ − q̈_p)ᵀ M (q̈ − q̈_p)`` with ``M = L Lᵀ``,
  i.e. ``A = [Lᵀ 0]``, ``b = Lᵀ q̈_p``, where ``q̈_p`` is the contact-consistent acceleration at
  τ = 0 (the passive motion);
* ``"tau"``: ``‖τ‖²`` with ``τ = T x + t0``; ``"tau_weighted"``: ``‖τ/τ_max‖²``;
* ``"qdd"``: ``‖q̈‖²``; ``"force"``: ``‖y‖²`` (contact forces / mass);
* ``"min_norm"``: ``‖x‖²``, appended last so that the solution is unique whatever the
  regularization.

Why ``gauss`` then ``tau`` reproduces Sentis's analytic controller (dissertation §3.3): the
analytic torque ``Γ = Σ J*ᵀ F`` lies in the range of the prioritized Jacobians, so the part
of q̈ no task constrains is the passive dynamics — exactly what minimizing the Gauss
energy selects (the least-constraint principle, in the metric M); and Γ is orthogonal to
the null space of Φ*, which is what the minimum-‖τ‖ choice of the internal forces gives.
Any other regularization (``qdd``, ``tau_weighted``, ``force``) picks another point of the
same optimal set of the tasks and so breaks the equivalence (differences of O(10) in τ).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from numpy.linalg import _umath_linalg

from scenarios.tasks import TaskTerm

REGULARIZATIONS = {
    "gauss_then_tau": ("gauss", "tau"),
    "qdd": ("qdd", "tau"),
    "tau_weighted": ("tau_weighted", "qdd"),
    "force": ("force", "qdd"),
}


@dataclass
class Level:
    """One objective level.

    Attributes:
        priority: The stack priority (regularization levels continue after the last one).
        tasks: Task names (or the regularization's name).
        A, b: Rows, already multiplied by √weight.
        terms: The evaluated tasks (for reports); empty for regularizations.
        slices: Row range of each task in ``A``.
    """

    priority: int
    tasks: tuple[str, ...]
    A: np.ndarray
    b: np.ndarray
    terms: tuple[TaskTerm, ...] = ()
    weights: tuple[float, ...] = ()
    slices: tuple[slice, ...] = ()
    kind: str = "task"
    note: str = ""
    extra: dict = field(default_factory=dict)


def task_level(priority: int, terms, weights, nx: int, scale: float = 1.0) -> Level:
    """The rows of one priority level of motion tasks (``scale`` multiplies all weights)."""
    nv = terms[0].J.shape[1]
    m = sum(t.dim for t in terms)
    A = np.zeros((m, nx))
    b = np.empty(m)
    slices = []
    r = 0
    for term, w in zip(terms, weights, strict=True):
        d = term.dim
        sw = np.sqrt(w * scale)
        A[r : r + d, :nv] = sw * term.J
        b[r : r + d] = sw * (term.a_ref - term.drift)
        slices.append(slice(r, r + d))
        r += d
    return Level(
        priority,
        tuple(t.name for t in terms),
        A,
        b,
        tuple(terms),
        tuple(weights),
        tuple(slices),
    )


def _solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.linalg.solve(a, b)`` for a 2-D ``b`` through NumPy's kernel directly (the same
    LU, bit-identical, without the wrapper's overhead); the wrapper itself (which raises
    ``LinAlgError``) when the result is not finite."""
    with np.errstate(invalid="ignore"):
        x = _umath_linalg.solve(a, b, signature="dd->d")
    if not np.isfinite(x).all():
        return np.linalg.solve(a, b)
    return x


_solve1 = functools.partial(_umath_linalg.solve1, signature="dd->d")


def passive_acceleration(
    M: np.ndarray, h: np.ndarray, Jc: np.ndarray, dc: np.ndarray
) -> np.ndarray:
    """q̈ at τ = 0 under the contacts: ``M q̈ + h = Jcᵀ f``, ``Jc q̈ + J̇c v = 0`` (m/s², rad/s²).

    A rank-deficient ``Jc`` (redundant contacts) takes the least-squares contact force.
    """
    if Jc.shape[0] == 0:
        return -np.linalg.solve(M, h)
    sol = _solve(M, np.column_stack([h, Jc.T]))
    a_free, MiJt = -sol[:, 0], sol[:, 1:]
    Lam_inv = Jc @ MiJt
    rhs = -dc - Jc @ a_free
    with np.errstate(invalid="ignore"):
        f = _solve1(Lam_inv, rhs)  # NaN when singular (np.linalg.solve would raise)
    if not np.isfinite(f).all():
        f = np.linalg.lstsq(Lam_inv, rhs, rcond=1e-12)[0]
    return a_free + MiJt @ f


def regularization_level(
    kind: str,
    priority: int,
    nv: int,
    nx: int,
    *,
    L: np.ndarray | None = None,
    qdd_passive: np.ndarray | None = None,
    T: np.ndarray | None = None,
    t0: np.ndarray | None = None,
    tau_max: np.ndarray | None = None,
    scale: float = 1.0,
) -> Level:
    """Rows of a regularization level (see the module docstring)."""
    sw = np.sqrt(scale)
    if kind == "gauss":
        A = np.zeros((nv, nx))
        A[:, :nv] = sw * L.T
        b = sw * (L.T @ qdd_passive)
        name = "gauss_energy"
    elif kind == "tau":
        A, b, name = sw * T, -sw * t0, "torque"
    elif kind == "tau_weighted":
        w = 1.0 / np.where(np.isfinite(tau_max) & (tau_max > 0), tau_max, 1.0)
        A, b, name = sw * (w[:, None] * T), -sw * (w * t0), "torque_weighted"
    elif kind == "qdd":
        A = np.zeros((nv, nx))
        A[:, :nv] = sw * np.eye(nv)
        b, name = np.zeros(nv), "acceleration"
    elif kind == "force":
        A = np.zeros((nx - nv, nx))
        A[:, nv:] = sw * np.eye(nx - nv)
        b, name = np.zeros(nx - nv), "contact_force"
    elif kind == "min_norm":
        A, b, name = sw * np.eye(nx), np.zeros(nx), "min_norm"
    else:  # pragma: no cover - validated by HQPOptions
        raise ValueError(kind)
    return Level(
        priority, (name,), A, b, kind="min_norm" if kind == "min_norm" else "regularization"
    )
