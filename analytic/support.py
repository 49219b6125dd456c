"""Support-consistent quantities of dissertation chapter 2 (and their free-flight limit, ch. 6).

Equation of motion (pinocchio convention, generalized coordinates ``[base (6); joints (n)]``)::

    A q̈ + h = Sᵀ Γ + Jsᵀ Fr,        Js q̈ + J̇s v = 0,        S = [0  I]   (2.13–2.19)

where ``Js`` stacks the contact Jacobians (LOCAL_WORLD_ALIGNED at each contact frame origin,
``[linear; angular]`` rows for surfaces, linear rows for points) and ``Fr`` the contact wrenches
(N, N·m) the environment applies *on the robot*. Eliminating ``Fr`` gives the constrained
dynamics ``A q̈ + Nsᵀ h + Jsᵀ Λs J̇s v = (S Ns)ᵀ Γ`` (2.24).

Free flight (ch. 6) is the same code with no contacts: Ns = I, Φ* = S A⁻¹ Sᵀ = A*⁻¹ (6.3),
SNs-bar = S̄ = [−A_bb⁻¹ A_br; I] (6.29), J* = J S̄ the free-floating Jacobian (6.28, 6.51), and
the prioritized law of :mod:`analytic.prioritized` is then (6.52–6.73). The CoM Jacobian
satisfies J_com S̄ = 0: the CoM is uncontrollable and its level reports rank 0.

All matrices are dense numpy arrays computed by one compiled kernel (:func:`support_kernel`,
numba): ``A`` is factored once per step (Cholesky), A⁻¹ formed from the factor, and Φ*⁺ is
inverted on the complement of its known null space (the internal-force directions, see
:func:`phi_pinv`).
"""

from __future__ import annotations

import numpy as np

from .errors import NumericalFailure
from .kernels import chol_solve, support_kernel
from .linalg import PsdInverse, eigvals_desc, psd_pinv, spectral_norm_sym

# Failures of :func:`support_kernel` (status codes) and what they mean.
_FAILURES = {
    1: ("the mass matrix Cholesky factor", "A is not positive definite at this q"),
    2: ("the support Jacobian or its drift", "check the contact frames and the state"),
    3: ("Λs", "the contact Jacobians are degenerate at this state"),
    4: ("Φ*", "check the state (q, v)"),
}


class Support:
    """Λs, J̄s, Ns, Φ*, SNs-bar and the passive accelerations at one state.

    Args:
        A: Joint-space inertia (nv × nv, symmetric positive definite, armature included).
        h: Nonlinear effects b + g (nv; N, N·m).
        v: Generalized velocity (nv).
        Js: Stacked support Jacobian (ms × nv); ``ms = 0`` in free flight.
        Js_drift: J̇s v (ms), classical accelerations at q̈ = 0 (m/s², rad/s²).
        n_actuated: Number of actuated joints n (S = [0_{n×(nv−n)} I_n]).
        rank_tol: Relative threshold of the pseudo-inverses of Λs⁻¹ and Φ*.
        spectrum: Compute Φ*'s eigenvalues now, with the exact rank threshold (diagnostics);
            otherwise on first access of ``Phi_inv.eigenvalues`` and ``Phi_inv.threshold`` is
            an upper bound of the exact threshold.

    Attributes:
        Ainv: A⁻¹ from the Cholesky factor (formed once per step, symmetric).
        Lambda_s: Support inertia Λs = (Js A⁻¹ Jsᵀ)⁻¹ (2.22), ms × ms (pseudo-inverse when the
            contacts are redundant, e.g. several point contacts on one link).
        Jbar_s: Dynamically consistent inverse J̄s = A⁻¹ Jsᵀ Λs (2.23), nv × ms.
        Ns: Support null space Ns = I − J̄s Js (2.25), nv × nv (formed on first access).
        B: A⁻¹ (S Ns)ᵀ = Ns A⁻¹ Sᵀ (nv × n): the map from torques to accelerations.
        Phi: Φ* = S Ns A⁻¹ (S Ns)ᵀ (2.42), n × n.
        Phi_inv: Thresholded pseudo-inverse of Φ* (:class:`PsdInverse`).
        SNs_bar: Support-consistent inverse of S Ns, A⁻¹(S Ns)ᵀ Φ*⁺ (2.40), nv × n; in free
            flight equal to S̄ = [−A_bb⁻¹ A_br; I] (6.29) (formed on first access).
        qdd_passive: q̈ at Γ = 0, −A⁻¹(Nsᵀ h + Jsᵀ Λs J̇s v) (nv).

    Raises:
        NumericalFailure: A quantity is not finite (A not positive definite, NaN in the state).
    """

    def __init__(
        self,
        A: np.ndarray,
        h: np.ndarray,
        v: np.ndarray,
        Js: np.ndarray,
        Js_drift: np.ndarray,
        n_actuated: int,
        rank_tol: float = 1e-10,
        *,
        spectrum: bool = True,
    ) -> None:
        nv = A.shape[0]
        n = int(n_actuated)
        self.nv, self.n, self.rank_tol = nv, n, rank_tol
        self.A, self.h = A, h
        self.Js, self.Js_drift = Js, Js_drift
        self.ms = Js.shape[0]
        (
            status,
            self._chol,
            self.Ainv,
            self._Lambda_s_inv,
            self.Lambda_s,
            self.Jbar_s,
            self.Phi,
            Phi_pinv,
            rank,
            threshold,
            self._force0,
            self._K,
        ) = support_kernel(
            np.ascontiguousarray(A, dtype=float),
            np.ascontiguousarray(h, dtype=float),
            np.ascontiguousarray(Js, dtype=float),
            np.ascontiguousarray(Js_drift, dtype=float),
            n,
            float(rank_tol),
        )
        if status:
            raise NumericalFailure(*_FAILURES[status])
        K = self._K  # [B | q̈_passive]
        self.B, self.qdd_passive = K[:, :n], K[:, n]
        eigenvalues = None
        if spectrum:
            eigenvalues = np.maximum(eigvals_desc(self.Phi), 0.0)
            threshold = rank_tol * float(eigenvalues[0]) or np.finfo(float).tiny
        self.Phi_inv = PsdInverse(Phi_pinv, int(rank), eigenvalues, threshold, None, self.Phi)
        self._Lambda_s_pinv: PsdInverse | None = None
        self._Ns: np.ndarray | None = None
        self._SNs_bar: np.ndarray | None = None

    @property
    def Ns(self) -> np.ndarray:
        """Support null space Ns = I − J̄s Js (2.25), nv × nv (formed on first access)."""
        if self._Ns is None:
            self._Ns = np.eye(self.nv) - self.Jbar_s @ self.Js
        return self._Ns

    @property
    def SNs_bar(self) -> np.ndarray:
        """SNs-bar = A⁻¹(S Ns)ᵀ Φ*⁺ = B Φ*⁺ (2.40), nv × n (formed on first access)."""
        if self._SNs_bar is None:
            self._SNs_bar = self.B @ self.Phi_inv.inverse
        return self._SNs_bar

    @property
    def Lambda_s_pinv(self) -> PsdInverse:
        """Thresholded eigen pseudo-inverse of Λs⁻¹ (rank = number of independent contact
        rows); computed on first access."""
        if self._Lambda_s_pinv is None:
            self._Lambda_s_pinv = psd_pinv(self._Lambda_s_inv, None, self.rank_tol)
        return self._Lambda_s_pinv

    # -- basic operations ---------------------------------------------------------------------
    def solve(self, X: np.ndarray) -> np.ndarray:
        """A⁻¹ X through the Cholesky factor of A (no explicit inverse)."""
        X = np.asarray(X, dtype=float)
        out = chol_solve(self._chol, np.ascontiguousarray(X.reshape(X.shape[0], -1)))
        return out.reshape(X.shape)

    def inertia_scale(self, J: np.ndarray) -> float:
        """‖J A⁻¹ Jᵀ‖₂, the unprojected inverse inertia of a task: the reference magnitude of
        its rank threshold (1/kg, or 1/(kg·m²) for angular rows)."""
        if J.shape[0] == 0:
            return 0.0
        return spectral_norm_sym(J @ self.Ainv @ J.T)

    @property
    def S(self) -> np.ndarray:
        """Actuation selection S = [0 I] (n × nv)."""
        S = np.zeros((self.n, self.nv))
        S[:, self.nv - self.n :] = np.eye(self.n)
        return S

    def constrained_jacobian(self, J: np.ndarray) -> np.ndarray:
        """J* = J SNs-bar (3.5): maps actuated-joint velocities to task velocities under the
        support (rows as J, columns n); without contacts J* = J S̄ (6.28, 6.51)."""
        return J @ self.SNs_bar

    def qdd(self, tau: np.ndarray) -> np.ndarray:
        """Constrained forward dynamics q̈ = A⁻¹((S Ns)ᵀ Γ − Nsᵀ h − Jsᵀ Λs J̇s v) (2.24)."""
        return self.B @ tau + self.qdd_passive

    def contact_force(self, tau: np.ndarray) -> np.ndarray:
        """Contact wrenches on the robot, stacked as the rows of Js (2.21)::

            Fr = J̄sᵀ (h − Sᵀ Γ) − Λs J̇s v

        (the dissertation's reaction force with the sign of the force *on* the robot).
        """
        if self.ms == 0:
            return np.zeros(0)
        return self._force0 - self.Jbar_s[self.nv - self.n :].T @ tau

    def contact_force_with_task(self, tau: np.ndarray, J: np.ndarray, Fc: np.ndarray) -> np.ndarray:
        """Reaction forces when a task point also feels a force ``Fc`` (2.55)::

            Fr = J̄sᵀ (h − Sᵀ Γ − Jᵀ Fc) − Λs J̇s v

        with ``Fc`` the force *on the robot* at the task point (same frame as J's rows).
        """
        rhs = self.h - J.T @ Fc
        rhs[self.nv - self.n :] -= tau
        return self.Jbar_s.T @ rhs - self.Lambda_s @ self.Js_drift


def free_floating_inverse(A: np.ndarray, n_actuated: int) -> np.ndarray:
    """S̄ = [−A_bb⁻¹ A_br; I] (6.29), the dynamically consistent inverse of S without contacts.

    Args:
        A: Joint-space inertia (nv × nv); the first nv − n coordinates are the base.
        n_actuated: n.

    Returns:
        nv × n matrix; equal to ``Support(...).SNs_bar`` with no contacts.
    """
    nb = A.shape[0] - n_actuated
    top = -np.linalg.solve(A[:nb, :nb], A[:nb, nb:])
    return np.vstack([top, np.eye(n_actuated)])


def free_floating_inertia(A: np.ndarray, n_actuated: int) -> np.ndarray:
    """A* = (S A⁻¹ Sᵀ)⁻¹ (6.3) = A_rr − A_rb A_bb⁻¹ A_br (Schur complement), n × n."""
    nb = A.shape[0] - n_actuated
    return A[nb:, nb:] - A[nb:, :nb] @ np.linalg.solve(A[:nb, :nb], A[:nb, nb:])


def support_jacobian(kin, contacts) -> tuple[np.ndarray, np.ndarray]:
    """Stack Js and J̇s v of ``contacts`` (``scenarios`` contacts) at the state of ``kin``.

    Returns:
        (Js (ms × nv), J̇s v (ms)); surfaces give 6 rows ``[linear; angular]``, points 3.
    """
    if not contacts:
        return np.zeros((0, kin.model.nv)), np.zeros(0)
    Js = np.vstack([c.jacobian(kin) for c in contacts])
    drift = np.concatenate([c.drift(kin) for c in contacts])
    return Js, drift
