"""Rows of the regularization levels.

A level is a least-squares objective ``‖A x − b‖²`` in ``x = [q̈; y]`` (:mod:`hqp.layout`):

* ``"gauss"``: Gauss's acceleration energy ``(q̈ − q̈_p)ᵀ M (q̈ − q̈_p)`` with ``M = L Lᵀ``,
  i.e. ``A = [Lᵀ 0]``, ``b = Lᵀ q̈_p``, where ``q̈_p`` is the contact-consistent acceleration at
  τ = 0 (the passive motion);
* ``"tau"``: ``‖τ‖²`` with ``τ = T x + t0``; ``"tau_weighted"``: ``‖τ/τ_max‖²``;
* ``"qdd"``: ``‖q̈‖²``; ``"force"``: ``‖y‖²`` (contact forces / mass).

Why ``gauss`` then ``tau`` reproduces Sentis's analytic controller (dissertation §3.3): the
analytic torque ``Γ = Σ J*ᵀ F`` lies in the range of the prioritized Jacobians, so the part
of q̈ no task constrains is the passive dynamics — exactly what minimizing the Gauss
energy selects (the least-constraint principle, in the metric M); and Γ is orthogonal to
the null space of Φ*, which is what the minimum-‖τ‖ choice of the internal forces gives.
Any other regularization (``qdd``, ``tau_weighted``, ``force``) picks another point of the
same optimal set of the tasks and so breaks the equivalence (differences of O(10) in τ).
"""

from __future__ import annotations

import numpy as np

from . import step_rows

REGULARIZATIONS = {
    "gauss_then_tau": ("gauss", "tau"),
    "qdd": ("qdd", "tau"),
    "tau_weighted": ("tau_weighted", "qdd"),
    "force": ("force", "qdd"),
}


def fill_regularization(
    kind: str,
    A: np.ndarray,
    b: np.ndarray,
    nv: int,
    *,
    L: np.ndarray,
    qdd_passive: np.ndarray,
    T: np.ndarray,
    t0: np.ndarray,
    tau_max: np.ndarray,
    scale: float = 1.0,
) -> None:
    """Write the rows ``A`` and right-hand side ``b`` (views, in place) of a regularization
    level (see the module docstring); ``scale`` multiplies its weight (the weighted mode)."""
    sw = np.sqrt(scale)
    if kind == "gauss":
        step_rows.gauss_rows(L, qdd_passive, A, b)
    elif kind == "tau":
        A[:] = T
        np.negative(t0, out=b)
    elif kind == "tau_weighted":
        w = 1.0 / np.where(np.isfinite(tau_max) & (tau_max > 0), tau_max, 1.0)
        A[:] = w[:, None] * T
        b[:] = -w * t0
    elif kind == "qdd":
        A[:] = 0.0
        A[:, :nv] = np.eye(nv)
        b[:] = 0.0
    elif kind == "force":
        A[:] = 0.0
        A[:, nv:] = np.eye(A.shape[0])
        b[:] = 0.0
    else:  # pragma: no cover - validated by HQPOptions
        raise ValueError(kind)
    if sw != 1.0:
        A *= sw
        b *= sw
