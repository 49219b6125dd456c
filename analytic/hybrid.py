"""Hybrid force/position control of a task (2.68) and internal forces (2.85–2.86).

Hybrid control splits a task's force into motion and force components with projection
matrices Ωm (motion) and Ωf = I − Ωm (force), expressed in the task's coordinates::

    F = Λ* Ωm a_ref + Ωf F_ref + μ* + p*                                        (2.68)

Internal forces: in multi-contact stances S Ns is rank deficient; torques in the null space of
(S Ns)ᵀ change only the internal forces between the supports, not the motion::

    Γ_int = (I − SNs-barᵀ (S Ns)ᵀ) Γ_i                                           (2.85)
    Γ = J*ᵀF + N*ᵀΓ₀ + (I − SNs-barᵀ (S Ns)ᵀ) Γ_i                                  (2.86)
"""

from __future__ import annotations

import numpy as np

from .prioritized import LevelSpec
from .support import Support


def selection_projectors(axes_force: np.ndarray, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """(Ωm, Ωf) for a task of dimension ``dim`` whose force-controlled directions are the
    columns of ``axes_force`` (dim × r, orthonormalized here), task coordinates."""
    A = np.atleast_2d(np.asarray(axes_force, float))
    if A.shape[0] != dim:
        A = A.T
    if A.size == 0:
        return np.eye(dim), np.zeros((dim, dim))
    Q, _ = np.linalg.qr(A)
    Omega_f = Q @ Q.T
    return np.eye(dim) - Omega_f, Omega_f


def hybrid_level(spec: LevelSpec, Omega_f: np.ndarray, F_ref: np.ndarray) -> LevelSpec:
    """A copy of ``spec`` whose force directions Ωf follow ``F_ref`` (N, task coordinates) and
    whose motion directions Ωm = I − Ωf follow ``spec.a_ref`` (2.68)."""
    return LevelSpec(
        spec.priority,
        spec.tasks,
        spec.J,
        spec.drift,
        spec.a_ref,
        spec.active,
        spec.rows,
        Omega_f=np.asarray(Omega_f, float),
        F_ref=np.asarray(F_ref, float),
        blocks=spec.blocks,
        operational=spec.operational,
    )


def internal_force_projector(support: Support) -> np.ndarray:
    """I − SNs-barᵀ (S Ns)ᵀ (2.85), n × n: the projector onto torques that change only the
    internal forces (the null space of Φ*; rank 6 in double support with two soles)."""
    n, nv = support.n, support.nv
    SNs = support.Ns[nv - n :, :]
    return np.eye(n) - support.SNs_bar.T @ SNs.T


def remove_internal_torques(support: Support, tau: np.ndarray) -> np.ndarray:
    """Γ without its internal-force component: SNs-barᵀ (S Ns)ᵀ Γ (the thesis's current
    implementation, §2.3). The motion q̈ is unchanged; the prioritized Γ already satisfies it."""
    return tau - internal_force_projector(support) @ tau


def internal_force_torques(
    support: Support,
    tau: np.ndarray,
    wrench_desired: np.ndarray,
    weights: np.ndarray | None = None,
) -> np.ndarray:
    """Γ_i of (2.86): the internal-force torque that brings the contact wrenches closest to
    ``wrench_desired`` (stacked as the rows of Js; N, N·m) in the weighted least-squares sense,
    without changing q̈. Returns the added torque (n), already projected by (2.85)."""
    P = internal_force_projector(support)
    # Fr(Γ) = J̄sᵀ(h − SᵀΓ) − Λs J̇s v is affine in Γ: dFr/dΓ = −J̄sᵀ Sᵀ.
    n, nv = support.n, support.nv
    D = -support.Jbar_s.T[:, nv - n :] @ P
    r = wrench_desired - support.contact_force(tau)
    W = np.ones(len(r)) if weights is None else np.asarray(weights, float)
    sw = np.sqrt(W)
    x = np.linalg.lstsq(sw[:, None] * D, sw * r, rcond=1e-10)[0]
    return P @ x


def internal_force_basis(support: Support) -> np.ndarray:
    """An orthonormal basis Z (n × (n − rank Φ*)) of the torques that change only the internal
    forces (2.87): the null space of Φ* = (S Ns) A⁻¹ (S Ns)ᵀ, i.e. of (S Ns)ᵀ (2.85). Empty in single
    support and in free flight."""
    n, rank = support.n, support.Phi_inv.rank
    if rank >= n:
        return np.zeros((n, 0))
    _, vectors = np.linalg.eigh(support.Phi)
    return vectors[:, : n - rank]


def force_rows(terms, contacts, kin) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The force tasks' rows on the stacked contact forces (:meth:`Support.contact_force`
    order: each contact's ``dim`` rows, in ``contacts``' order), their goals (N) and a mask of
    the rows whose contacts are all in force (the others ask for nothing at this step). A task's
    rows on a contact's wrench become rows on its forces through the contact's
    :meth:`~scenarios.contacts.Contact.wrench_basis`.

    Args:
        terms: The evaluated force tasks (:attr:`scenarios.TaskTerm.forces` set).
        contacts: The stack's contacts in force.
        kin: The kinematics at the step's state (the contacts' orientations).
    """
    offsets, row = {}, 0
    for c in contacts:
        offsets[c.frame] = (row, c.wrench_basis(c.rotation(kin)))
        row += c.dim
    m = sum(t.dim for t in terms)
    R, goal, live = np.zeros((m, row)), np.zeros(m), np.zeros(m, dtype=bool)
    r = 0
    for term in terms:
        rows = slice(r, r + term.dim)
        goal[rows] = term.a_ref
        if all(frame in offsets for frame, _ in term.forces):
            live[rows] = True
            for frame, part in term.forces:
                start, G = offsets[frame]
                R[rows, start : start + G.shape[1]] += part @ G
        r += term.dim
    return R, goal, live


def force_task_torques(
    support: Support,
    tau: np.ndarray,
    levels: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    *,
    cutoff: float,
) -> tuple[np.ndarray, list[int]]:
    """Γ_i of (2.86) that meets force-task levels, highest first, through the internal forces.

    Each level ``(R, goal, w)`` asks ``R Fr = goal`` (rows weighted by ``√w``) of the contact
    wrenches ``Fr(Γ + Z z) = Fr(Γ) − J̄sᵀ Sᵀ Z z`` (2.21), with Z the internal-force basis
    (:func:`internal_force_basis`). The levels are solved as a null-space cascade in z —
    least squares at each level, the levels below in the null space of those above, the
    minimum-norm z overall — so that the motion is unchanged (Z is in the null space of
    (S Ns)ᵀ) and, Γ being orthogonal to that null space, ‖Γ + Z z‖ is the least torque that
    meets them.

    A direction of a level whose singular value (in the null space of the levels above) is
    below ``1/cutoff`` of the level's largest is left out: it would take more than ``cutoff``
    times the torque of the level's best direction per newton — the feasibility cutoff of
    the thesis's condition numbers (§3.2.4, §5.1) applied to the internal forces. Such rows
    are the ones the motion decides (e.g. the moments of both soles about the line through
    their centres sum to the net moment about it, which the motion fixes).

    Returns:
        The added torque ``Z z`` (n), and per level the number of directions it kept.
    """
    Z = internal_force_basis(support)
    if Z.shape[1] == 0 or not levels:
        return np.zeros(support.n), [0] * len(levels)
    n, nv = support.n, support.nv
    dF = -support.Jbar_s[nv - n :].T @ Z  # d Fr / d z
    F0 = support.contact_force(tau)
    z = np.zeros(Z.shape[1])
    N = np.eye(Z.shape[1])
    kept = []
    for R, goal, weights in levels:
        sw = np.sqrt(weights)
        D = sw[:, None] * (R @ dF)
        e = sw * (goal - R @ F0) - D @ z
        U, sigma, Vt = np.linalg.svd(D @ N, full_matrices=False)
        keep = sigma > (sigma[0] / cutoff if sigma.size else 0.0)
        U, sigma, Vt = U[:, keep], sigma[keep], Vt[keep]
        z = z + Vt.T @ ((U.T @ e) / sigma)
        N = N - Vt.T @ Vt
        kept.append(int(keep.sum()))
    return Z @ z, kept
