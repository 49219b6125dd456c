"""The contact wrenches as functions of the decision variables ``x = [q̈; y]``
(:mod:`hqp.layout`): ``w_c = s G_c y_c`` per contact, world-aligned ``[force; torque]`` at the
contact frame origin (N, N·m, the force on the robot), with ``s`` the robot's mass and ``G_c``
the identity (the wrench or force model), ``[I; 0]`` (a point's force) or the corner map
``[I … I; [p₁]× … [p₄]×]`` (the corner model, corners ``p_j`` world-aligned relative to the
frame origin).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from scenarios.tasks import TaskTerm

from .families.base import ContactBlock


def contact_wrenches(
    blocks: Sequence[ContactBlock],
    corners: Sequence[np.ndarray | None],
    rotations: Sequence[np.ndarray],
    scale: float,
    x: np.ndarray,
) -> dict[str, np.ndarray]:
    """Each contact's wrench ``s G_c y_c`` from ``x`` (``corners[i]``: block i's corners in the
    corner model, else None; ``rotations[i]`` its contact's orientation, for
    :meth:`~scenarios.contacts.Contact.wrench_basis`)."""
    out = {}
    for b, P, R in zip(blocks, corners, rotations, strict=True):
        y = x[b.start : b.start + b.size]
        if P is not None:
            forces = scale * y.reshape(4, 3)
            out[b.contact.frame] = np.concatenate([forces.sum(0), np.cross(P, forces).sum(0)])
        else:
            out[b.contact.frame] = b.contact.wrench_basis(R) @ (scale * y)
    return out


def force_task_columns(
    term: TaskTerm,
    sw: float,
    Y: np.ndarray,
    target: np.ndarray,
    *,
    blocks: Sequence[ContactBlock],
    corners: Sequence[np.ndarray | None],
    rotations: Sequence[np.ndarray],
    nv: int,
    scale: float,
) -> None:
    """A force task's rows on the contact-force variables, in place: ``Y`` its rows of
    ``A[:, nv:]`` get ``√w R_c s G_c`` per contact it names (:attr:`TaskTerm.forces`, rows on
    the wrench), ``target`` (``√w F_ref``) is left as filled. A task whose contacts are not all
    in force gets no row at this step (``Y`` and ``target`` zero)."""
    Y[:] = 0.0
    by_frame = {
        b.contact.frame: (b, P, R) for b, P, R in zip(blocks, corners, rotations, strict=True)
    }
    if not all(frame in by_frame for frame, _ in term.forces):
        target[:] = 0.0
        return
    c = sw * scale
    for frame, rows in term.forces:
        b, P, R = by_frame[frame]
        start = b.start - nv
        if P is None:
            Y[:, start : start + b.size] += c * (rows @ b.contact.wrench_basis(R))
        else:  # w = Σ_j [f_j; p_j × f_j]: R_f f_j + R_τ [p_j]× f_j
            for k in range(4):
                Y[:, start + 3 * k : start + 3 * k + 3] += c * (
                    rows[:, :3] + rows[:, 3:] @ skew(P[k])
                )


def skew(p: np.ndarray) -> np.ndarray:
    """``[p]×`` with ``[p]× v = p × v``."""
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
