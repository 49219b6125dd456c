"""What a stance on flat ground can give the centre of mass: the support region.

The ZMP balance of the dissertation (§3.3.3, eq. 3.60–3.64): with the moment about the COG
neglected (3.62) and the vertical reaction at its nominal value ``f_rz = M g``, the horizontal
COG acceleration is set by the ZMP alone,

    ẍ_H = (g / z̄) (x_H − p),   p ∈ S,                                        (3.64)

with ``z̄`` the COG height above the support plane and ``S`` the support polygon: the convex
hull of the contact points (each sole's rectangle scaled by the CoP scale). Friction at the
nominal load bounds the same acceleration by ``μ g``. A horizontal COG acceleration outside
that set is only reached by changing the centroidal angular momentum (the ZMP of the contact
forces leaves the point (3.64) predicts: the centroidal moment pivot leaves ``S``, Popovic,
Goswami, Herr, IJRR 2005) or the vertical reaction (a vertical COG acceleration that widens
the friction cones and the ZMP lever): the limbs whirl or the body bounces.

The capture point ``ξ = x_H + ẋ_H/ω₀`` (``ω₀ = √(g/z̄)``; the divergent component of motion,
Pratt et al., Humanoids 2006; Englsberger, Ott, Albu-Schäffer, IROS 2011) obeys
``ξ̇ = ω₀ (ξ − p)``: with ``p ∈ S`` it can be held inside ``S`` if and only if it is inside
``S`` — the viability kernel of the linear inverted pendulum with a bounded ZMP, as the joint
limits' viability of Del Prete 2018 is for a bounded acceleration.

Frames and units: world frame, metres, m/s²; the support plane is horizontal at the mean height
of the contact points. Every function here reads a :class:`SupportRegion`, built by
:func:`support_region` at one state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numba import njit

from .contacts import Contact, SurfaceContact
from .kinematics import Kinematics

GRAVITY = 9.81  # m/s², the nominal vertical reaction is M·GRAVITY
# A contact whose normal leans further than this from the vertical (a foot rocking on an
# edge, a hand on a wall) is no flat support: the region is not defined then.
MAX_TILT = math.radians(30.0)


@dataclass(frozen=True)
class SupportRegion:
    """The horizontal COG accelerations a flat stance gives at nominal load.

    Attributes:
        vertices: Support polygon, counter-clockwise (m × 2, world x, y in m).
        normals: Outward unit normal of edge i, from vertex i to i+1 (m × 2).
        offsets: ``n_i · p ≤ b_i`` for every p of the polygon (m).
        height: Height of the support plane (m, world z).
        directions: Friction facet directions in the horizontal plane (r × 2, unit).
        friction: The facets' bound on ``d · ẍ_H / g`` (μ cos(π/k) of the pyramid,
            dimensionless), one per direction.
    """

    vertices: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    height: float
    directions: np.ndarray
    friction: np.ndarray

    def omega(self, com: np.ndarray) -> float:
        """ω₀ = √(g/z̄) of the COG at ``com`` (1/s)."""
        return math.sqrt(GRAVITY / (float(com[2]) - self.height))


class SupportGeometry:
    """The support points and friction facets of a set of contacts, in their frames (built
    once per set of contacts); :meth:`region` places them at a state.

    The support is the feet's (dissertation §3.3.3): a contact off the feet (a hand on a
    table or a wall, :attr:`scenarios.contacts.Contact.on_foot`) adds no point and no friction
    facet, and its normal is not checked: the region is the feet's alone, as if the hand took
    no load (a conservative bound when it does).

    Args:
        contacts: The contacts in force (bound: soles known).
        scale: The CoP scale of the soles (0 < s ≤ 1): their corners are scaled by it about
            the sole centre.
        facets: k of the contacts' friction pyramids: each contact contributes its k facet
            directions (its frame's x, y turned into the horizontal plane) with μ cos(π/k);
            facets in the same direction keep the smallest μ, so that the bound holds
            whatever the contacts' share of the load (exact for parallel soles of one μ).
        friction_scale: The facets' μ cos(π/k) multiplied by this (0 < s ≤ 1).
    """

    def __init__(
        self,
        contacts: Sequence[Contact],
        *,
        scale: float,
        facets: int,
        friction_scale: float = 1.0,
    ) -> None:
        self.frames = tuple(c.frame for c in contacts)
        local, owner = [], []
        for i, contact in enumerate(contacts):
            if not contact.on_foot:
                points = np.zeros((0, 3))
            elif isinstance(contact, SurfaceContact) and contact.sole is not None:
                points = contact.sole.scaled(scale).corners()
            else:
                points = np.zeros((1, 3))
            local.append(points)
            owner += [i] * len(points)
        self._local = np.vstack(local) if local else np.zeros((0, 3))
        self._owner = np.array(owner, dtype=np.int64)
        angles = 2.0 * np.pi * np.arange(facets) / facets
        self._dirs = np.column_stack([np.cos(angles), np.sin(angles)])
        self._mu = np.array(
            [c.friction * math.cos(math.pi / facets) * friction_scale for c in contacts]
        )
        self._fids: tuple[int, ...] | None = None

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(local, owner, directions, mu)`` as :func:`region_arrays` reads them: the support
        points in their contact frames (n × 3, m) and the contact of each, the pyramid's facet
        directions in a contact frame (k × 2) and each contact's μ cos(π/k) (times the
        friction scale)."""
        return self._local, self._owner, self._dirs, self._mu

    @property
    def points(self) -> int:
        """Number of support points (4 per sole, 1 per point contact): the most edges."""
        return len(self._owner)

    @property
    def facets(self) -> int:
        """Number of friction facets before merging (k per contact)."""
        return len(self._dirs) * len(self._mu)

    def region(self, kin: Kinematics) -> SupportRegion | None:
        """The support region at the state of ``kin``, or None without contacts, when a
        contact normal leans more than :data:`MAX_TILT` from the vertical, when the points
        span no area (fewer than three hull vertices), or when the COG is not above the
        support plane."""
        if not len(self._owner):
            return None
        if self._fids is None:
            self._fids = tuple(kin.robot.frame_id(f) for f in self.frames)
        placements = [kin.placement(f) for f in self._fids]
        R = np.array([p.rotation for p in placements])
        T = np.array([p.translation for p in placements])
        ok, vertices, normals, offsets, height, directions, friction = region_arrays(
            T, R, self._local, self._owner, self._dirs, self._mu, math.cos(MAX_TILT)
        )
        if not ok or float(kin.com[2]) <= height:
            return None
        return SupportRegion(vertices, normals, offsets, height, directions, friction)


def support_region(
    contacts: Sequence[Contact], kin: Kinematics, *, scale: float, facets: int
) -> SupportRegion | None:
    """The support region of ``contacts`` at the state of ``kin``
    (:meth:`SupportGeometry.region`)."""
    return SupportGeometry(contacts, scale=scale, facets=facets).region(kin)


@njit(cache=True)
def region_arrays(T, R, local, owner, dirs, mu, cos_tilt):
    """The arrays of a :class:`SupportRegion`: the points ``T[o] + R[o] local`` of each
    contact ``o``, their convex hull (Andrew's monotone chain, counter-clockwise, collinear
    points dropped), its edges' outward normals and offsets, the plane height (mean point
    height), and the friction facets ``R[o][:2, :2] d`` merged by direction (smallest μ), of
    the contacts that own points (``owner``; the others are no support). ``ok`` is False when
    such a contact's normal ``R[o][:, 2]`` has a vertical component below ``cos_tilt`` or the
    hull has fewer than three vertices."""
    n = local.shape[0]
    c = R.shape[0]
    ok = True
    has = np.zeros(c, dtype=np.bool_)  # the contacts that hold support points
    for i in range(n):
        has[owner[i]] = True
    for o in range(c):
        if has[o] and R[o, 2, 2] < cos_tilt:
            ok = False
    P = np.empty((n, 3))
    height = 0.0
    for i in range(n):
        o = owner[i]
        for a in range(3):
            P[i, a] = (
                T[o, a]
                + R[o, a, 0] * local[i, 0]
                + R[o, a, 1] * local[i, 1]
                + R[o, a, 2] * local[i, 2]
            )
        height += P[i, 2] / n
    # Sort by (x, y) (insertion sort: a handful of points).
    order = np.arange(n)
    for i in range(1, n):
        j = i
        while j > 0 and (
            P[order[j - 1], 0] > P[order[j], 0]
            or (P[order[j - 1], 0] == P[order[j], 0] and P[order[j - 1], 1] > P[order[j], 1])
        ):
            order[j - 1], order[j] = order[j], order[j - 1]
            j -= 1
    hull = np.empty((2 * n + 1, 2))
    h = 0
    for sweep in range(2):
        start = h
        for s in range(n):
            i = order[s] if sweep == 0 else order[n - 1 - s]
            x, y = P[i, 0], P[i, 1]
            while h >= start + 2:
                ox, oy = hull[h - 2, 0], hull[h - 2, 1]
                turn = (hull[h - 1, 0] - ox) * (y - oy) - (hull[h - 1, 1] - oy) * (x - ox)
                if turn > 0.0:
                    break
                h -= 1
            hull[h, 0], hull[h, 1] = x, y
            h += 1
        h -= 1  # the sweep's last point starts the other one
    if h < 3:
        ok = False
    vertices = hull[: max(h, 0)].copy()
    m = vertices.shape[0]
    normals = np.zeros((m, 2))
    offsets = np.zeros(m)
    for i in range(m):
        j = (i + 1) % m
        ex, ey = vertices[j, 0] - vertices[i, 0], vertices[j, 1] - vertices[i, 1]
        norm = math.sqrt(ex * ex + ey * ey)
        if norm > 0.0:
            normals[i, 0], normals[i, 1] = ey / norm, -ex / norm
        offsets[i] = normals[i, 0] * vertices[i, 0] + normals[i, 1] * vertices[i, 1]
    k = dirs.shape[0]
    directions = np.zeros((c * k, 2))
    friction = np.zeros(c * k)
    r = 0
    for o in range(c):
        if not has[o]:
            continue
        for f in range(k):
            dx = R[o, 0, 0] * dirs[f, 0] + R[o, 0, 1] * dirs[f, 1]
            dy = R[o, 1, 0] * dirs[f, 0] + R[o, 1, 1] * dirs[f, 1]
            norm = math.sqrt(dx * dx + dy * dy)
            dx, dy = dx / norm, dy / norm
            same = -1
            for q in range(r):
                if abs(directions[q, 0] - dx) + abs(directions[q, 1] - dy) < 1e-9:
                    same = q
            if same >= 0:
                friction[same] = min(friction[same], mu[o])
            else:
                directions[r, 0], directions[r, 1] = dx, dy
                friction[r] = mu[o]
                r += 1
    return ok, vertices, normals, offsets, height, directions[:r].copy(), friction[:r].copy()


def nominal_zmp(region: SupportRegion, com: np.ndarray, com_acceleration: np.ndarray):
    """The ZMP (3.63) of a COG acceleration at nominal load: ``x_H − ẍ_H / ω₀²`` (m)."""
    w = region.omega(com)
    return com[:2] - com_acceleration[:2] / (w * w)


def support_usage(
    region: SupportRegion, com: np.ndarray, com_acceleration: np.ndarray
) -> tuple[float, float]:
    """How much of the support a COG acceleration asks for: ``(zmp, friction)``.

    ``zmp``: the nominal ZMP's place in the polygon, measured from its vertex centroid ``o``:
    ``max_i (n_i·p − n_i·o)/(b_i − n_i·o)`` (0 at ``o``, 1 on the edge, > 1 outside);
    ``friction``: ``max_j d_j·ẍ_H / (μ_j g)`` (1 on a facet). Both are dimensionless; above 1
    the COG acceleration is reached only by angular momentum or a vertical acceleration.
    """
    p = nominal_zmp(region, com, com_acceleration)
    o = region.vertices.mean(axis=0)
    span = region.offsets - region.normals @ o
    zmp = float(np.max((region.normals @ (p - o)) / span)) if np.all(span > 0) else math.nan
    friction = float(np.max(region.directions @ com_acceleration[:2] / (region.friction * GRAVITY)))
    return zmp, friction
