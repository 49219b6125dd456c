"""Force tasks: goals on the contact wrenches instead of the motion (dissertation §2.2–2.3).

A force task's rows act on the stacked contact wrenches ``F`` (world-aligned ``[force;
torque]`` at each contact frame origin, N and N·m, the force the environment applies *on the
robot*, :mod:`scenarios.contacts`): ``R F = F_ref``. Its term (:class:`TaskTerm`) carries
``R`` per contact frame in :attr:`TaskTerm.forces`, with ``J = 0`` and ``J̇v = 0``; ``a_ref``
is the force goal ``F_ref`` (N) at that time.

* :class:`ForceTask` tracks a contact's force along given world directions: the force part
  ``Ωf F_ref`` of hybrid force/position control (2.68), on a contact in force.
* :class:`InternalForceTask` regulates the squeeze between two contacts, an internal force
  of a multi-contact stance (2.85–2.87): it changes what the supports feel, not the motion.

Each controller says how it realizes them: the QP controller as rows on its contact-force
variables at the task's priority; the analytic law through the internal-force torques Γ_i of
(2.86), which leave every motion level unchanged. A force task whose contact is not in force
at a step asks for nothing there.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidParameter, UnknownFrame
from ..goals import Target, Trajectory
from ..kinematics import Kinematics
from ..robot import Robot
from .base import Task, TaskTerm

AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


class ContactForceTask(Task):
    """Base of the tasks whose rows act on the contact wrenches (see the module docstring).

    Their goal is an absolute force (``target``, N) with an optional ``trajectory`` about it;
    they take no gains (the force goal is fed forward, as ``Ωf F_ref`` in 2.68) and no bound.
    """

    on_forces = True

    def __init__(
        self,
        name: str,
        *,
        priority: int = 1,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
    ) -> None:
        super().__init__(
            name, priority=priority, target=target, trajectory=trajectory, weight=weight
        )
        owner = f"task {self.name!r}"
        if target is None or target.absolute is None:
            raise InvalidParameter(
                owner, "target", "an absolute force goal: Target(absolute=[...]) in N", target
            )

    @property
    def frames(self) -> tuple[str, ...]:
        """The contact frames the rows act on."""
        raise NotImplementedError

    def bind(self, robot: Robot) -> None:
        for key, frame in self._frame_keys():
            if not robot.has_frame(frame):
                raise UnknownFrame(frame, robot.frame_names).at(key)
        super().bind(robot)

    def _frame_keys(self) -> tuple[tuple[str, str], ...]:
        raise NotImplementedError

    def evaluate(self, kin: Kinematics, t: float) -> TaskTerm:
        """The term at the state of ``kin``: ``J = 0``, ``J̇v = 0``, ``a_ref`` the force goal
        (N), :attr:`TaskTerm.forces` the rows on each contact's wrench."""
        if self._anchor is None:
            self.start(kin)
        offset, _, _ = self._trajectory(t)
        goal = self._desired(offset)
        m, nv = self.dim, kin.model.nv
        zeros = np.zeros(m)
        return TaskTerm(
            self.name,
            np.zeros((m, nv)),
            zeros,
            goal,
            zeros,
            zeros,
            goal,
            goal,
            forces=self._rows(kin),
        )

    def _anchor_from(self, kin: Kinematics) -> np.ndarray:
        return self.target.values  # type: ignore[union-attr]  # absolute: checked in __init__

    def _rows(self, kin: Kinematics) -> tuple[tuple[str, np.ndarray], ...]:
        """Per contact frame, the ``dim × 6`` rows acting on its world-aligned wrench."""
        raise NotImplementedError


class ForceTask(ContactForceTask):
    """Track the wrench a contact feels along world directions (2.68's ``Ωf F_ref``).

    Args:
        name: Unique name in the stack.
        contact: The frame of a contact of the stack (a sole, a hand on a wall).
        directions: World directions of the controlled force components (k × 3, or axis
            names ``"x"``, ``"y"``, ``"z"``), orthonormalized in the given order; default x,
            y, z; ``()`` for none. The force-controlled subspace is their span: Ωf of (2.68).
        moments: World directions of the controlled moment components (l × 3 or axis names),
            about ``about``; default none.
        about: The point of the moments: ``"origin"`` (the contact frame's origin) or
            ``"sole"`` (the centre of the frame's sole rectangle: zero moments about x and y
            there put the centre of pressure at the sole's centre).
        target: The goal of each component, forces first (k + l values; N, N·m): the wrench
            *on the robot*, so a hand pushing a wall in front with 20 N asks for −20 along
            the direction into the wall (+20 along the wall's normal).
        trajectory: Optional profile about the goal (k + l values; N, N·m).
        priority, weight: As every task's (:class:`Task`).
    """

    kind = "force"

    def __init__(
        self,
        name: str,
        *,
        contact: str,
        directions: object = ("x", "y", "z"),
        moments: object = (),
        about: str = "origin",
        priority: int = 1,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
    ) -> None:
        owner = f"task {name!r}"
        if not isinstance(contact, str) or not contact:
            raise InvalidParameter(owner, "contact", "the frame of a contact", contact)
        self.contact = contact
        self.directions = _directions(owner, "directions", directions)
        self.moments = _directions(owner, "moments", moments)
        if not self.directions.shape[0] + self.moments.shape[0]:
            raise InvalidParameter(owner, "directions", "at least one component", directions)
        if about not in ("origin", "sole"):
            raise InvalidParameter(owner, "about", "'origin' or 'sole'", about)
        self.about = about
        self._centre = np.zeros(3)  # the moments' point in the contact frame (m)
        super().__init__(
            name, priority=priority, target=target, trajectory=trajectory, weight=weight
        )

    @property
    def dim(self) -> int:
        return self.directions.shape[0] + self.moments.shape[0]

    @property
    def frames(self) -> tuple[str, ...]:
        return (self.contact,)

    def _frame_keys(self) -> tuple[tuple[str, str], ...]:
        return (("contact", self.contact),)

    def bind(self, robot: Robot) -> None:
        super().bind(robot)
        if self.about == "sole":
            sole = robot.soles.get(self.contact)
            if sole is None:
                raise InvalidParameter(
                    f"task {self.name!r}",
                    "about",
                    f"'origin': {self.contact!r} has no sole on {robot.name} (frames with "
                    f"soles: {', '.join(robot.soles) or 'none'})",
                    self.about,
                )
            self._centre = np.array([np.mean(sole.x), np.mean(sole.y), sole.z])

    def _rows(self, kin: Kinematics) -> tuple[tuple[str, np.ndarray], ...]:
        k = self.directions.shape[0]
        rows = np.zeros((self.dim, 6))
        rows[:k, :3] = self.directions
        if self.moments.shape[0]:
            # The moment about c (world-aligned offset from the origin): τ_c = τ − c × f, and
            # uᵀ(c × f) = (u × c)ᵀ f.
            c = kin.placement(kin.robot.frame_id(self.contact)).rotation @ self._centre
            rows[k:, 3:] = self.moments
            rows[k:, :3] = -np.cross(self.moments, c)
        return ((self.contact, rows),)


class InternalForceTask(ContactForceTask):
    """Regulate the squeeze between two contacts, an internal force (2.85–2.87).

    The squeeze is ``½ eᵀ (f_a − f_b)`` with ``e`` the unit vector from ``b``'s frame origin to
    ``a``'s and ``f`` the contact forces on the robot: positive when the environment pushes
    the two contacts apart, i.e. the robot presses them toward each other (two hands
    squeezing a box); negative when the robot spreads them (two feet pushing outward). The
    net force on the robot does not depend on it: in a stance of several contacts it is one of
    the internal forces the supports' closed chain admits (§2.3).

    Args:
        name: Unique name in the stack.
        contacts: The two contact frames ``(a, b)``.
        target: The squeeze goal (one value, N).
        trajectory: Optional profile about it (N).
        priority, weight: As every task's (:class:`Task`).
    """

    kind = "internal_force"

    def __init__(
        self,
        name: str,
        *,
        contacts: object,
        priority: int = 1,
        target: Target | None = None,
        trajectory: Trajectory | None = None,
        weight: float = 1.0,
    ) -> None:
        owner = f"task {name!r}"
        pair = tuple(contacts) if isinstance(contacts, list | tuple) else ()
        if len(pair) != 2 or not all(isinstance(f, str) and f for f in pair) or len(set(pair)) < 2:
            raise InvalidParameter(owner, "contacts", "two different contact frames", contacts)
        self.contacts: tuple[str, str] = (pair[0], pair[1])
        super().__init__(
            name, priority=priority, target=target, trajectory=trajectory, weight=weight
        )

    @property
    def dim(self) -> int:
        return 1

    @property
    def frames(self) -> tuple[str, ...]:
        return self.contacts

    def _frame_keys(self) -> tuple[tuple[str, str], ...]:
        return tuple(("contacts", f) for f in self.contacts)

    def axis(self, kin: Kinematics) -> np.ndarray:
        """The unit vector from contact ``b``'s frame origin to ``a``'s (world)."""
        a, b = (kin.placement(kin.robot.frame_id(f)).translation for f in self.contacts)
        d = a - b
        norm = float(np.linalg.norm(d))
        if norm < 1e-9:
            raise InvalidParameter(
                f"task {self.name!r}", "contacts", "two contacts apart (a squeeze axis)", d
            )
        return d / norm

    def _rows(self, kin: Kinematics) -> tuple[tuple[str, np.ndarray], ...]:
        e = self.axis(kin)
        ra, rb = np.zeros((1, 6)), np.zeros((1, 6))
        ra[0, :3], rb[0, :3] = 0.5 * e, -0.5 * e
        return ((self.contacts[0], ra), (self.contacts[1], rb))


def _directions(owner: str, key: str, directions: object) -> np.ndarray:
    """k × 3 orthonormal world directions (k ≤ 3, possibly 0) from vectors or axis names
    (Gram–Schmidt in the given order); raises :class:`InvalidParameter` on a zero or
    dependent direction."""
    expected = "axis names (x, y, z) or 3-vectors, independent"
    items = [directions] if isinstance(directions, str) else directions
    if isinstance(items, list | tuple) and not items:
        return np.zeros((0, 3))
    try:
        rows = [AXES[d] if isinstance(d, str) else tuple(float(v) for v in d) for d in items]  # type: ignore[union-attr]
        D = np.array(rows, dtype=float)
    except (KeyError, TypeError, ValueError):
        raise InvalidParameter(owner, key, expected, directions) from None
    if D.ndim != 2 or D.shape[1] != 3 or not 1 <= D.shape[0] <= 3 or not np.isfinite(D).all():
        raise InvalidParameter(owner, key, expected, directions)
    out = []
    for d in D:
        for u in out:
            d = d - (u @ d) * u
        norm = float(np.linalg.norm(d))
        if norm < 1e-9:
            raise InvalidParameter(owner, key, expected, directions)
        out.append(d / norm)
    return np.array(out)
