"""Feet and soles: which links stand on the floor, and where.

A **sole** is a rectangle in its contact frame's x-y plane at height ``z`` (the frame's z axis
is the sole normal). A **foot** is a link that stands on the floor: its contact frame and its
sole, or a single contact point (a point foot: a sphere, an edge).

Soles come from the foot's collision geometry (:mod:`scenarios.collision`), in the contact
frame: the sole plane is the height of the lowest point, the sole's points are those within
:data:`SOLE_TOLERANCE` of it (a flat face, a mesh's slightly rounded underside, the spheres a
foot stands on), and the rectangle is the largest axis-aligned one inside their convex hull,
so that a centre of pressure inside the rectangle is inside the support polygon.

Which links are feet (:func:`detect_feet`), in the neutral pose (joints at zero, clipped into
their limits) with the base at the origin: the lowest link of each chain from the base to a
leaf of the kinematic tree is that chain's candidate (of links equally low, the one nearer the
base); the candidates whose lowest point is within :data:`FOOT_BAND` of the robot's lowest are
the feet.

Which frame a foot's sole is in (:func:`contact_frame`): the frame named for it if its z axis
points up in the neutral pose (within :data:`UPRIGHT_TOLERANCE`); else, of the link frames on
the foot whose z points up, the one whose origin is nearest the sole plane (of equally near
ones, a frame whose name says "sole", then the first); else a frame added to the model,
``<link>_sole``, aligned with the world in the neutral pose at the sole's centre. A point foot
(its lowest points spanning less than :data:`MIN_SOLE_SIDE`) is placed the same way in the
standing pose instead: a ball touches the floor where it is lowest as the robot stands.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .collision import PointSet
from .errors import CrossWBCError, InvalidParameter, is_number

SOLE_TOLERANCE = 0.003  # m: collision points this close to the lowest one form the sole
FOOT_BAND = 0.02  # m: a chain whose lowest point is this close to the robot's lowest is a leg
UPRIGHT_TOLERANCE = 0.01  # rad: a frame whose z axis is this close to vertical points up
MIN_SOLE_SIDE = (
    0.02  # m: a sole narrower than this on either axis is a point foot (a ball, a stud, an edge)
)
FLAT_TOLERANCE = np.radians(1.0)  # rad: a standing pose tilts no sole more than this


@dataclass(frozen=True)
class Sole:
    """A flat sole rectangle in its contact frame (metres).

    The frame's local z axis is the sole normal; the sole plane is at height ``z`` in the
    frame; ``x`` and ``y`` are (min, max) extents in that plane.
    """

    frame: str
    x: tuple[float, float]
    y: tuple[float, float]
    z: float

    def __post_init__(self) -> None:
        owner = f"sole {self.frame!r}"
        if not isinstance(self.frame, str) or not self.frame:
            raise InvalidParameter("sole", "frame", "a frame name", self.frame)
        for key in ("x", "y"):
            value = getattr(self, key)
            if (
                not isinstance(value, tuple | list)
                or len(value) != 2
                or not all(is_number(v) and math.isfinite(v) for v in value)
                or not value[0] < value[1]
            ):
                raise InvalidParameter(owner, key, "(min, max) in metres with min < max", value)
            object.__setattr__(self, key, (float(value[0]), float(value[1])))
        if not is_number(self.z) or not math.isfinite(self.z):
            raise InvalidParameter(owner, "z", "a height in metres", self.z)
        object.__setattr__(self, "z", float(self.z))

    def scaled(self, scale: float) -> Sole:
        """The rectangle scaled by ``scale`` about its centre (same frame and plane)."""

        def shrink(lo: float, hi: float) -> tuple[float, float]:
            c, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * scale
            return c - half, c + half

        return Sole(self.frame, shrink(*self.x), shrink(*self.y), self.z)

    def corners(self) -> np.ndarray:
        """The four corners (4×3, contact-frame coordinates, m), counter-clockwise."""
        (x0, x1), (y0, y1) = self.x, self.y
        return np.array([[x0, y0, self.z], [x1, y0, self.z], [x1, y1, self.z], [x0, y1, self.z]])


@dataclass(frozen=True)
class Foot:
    """A link that stands on the floor.

    Attributes:
        frame: The contact frame (its z axis is the floor normal when the foot is flat).
        body: The link that is the foot (its MuJoCo body, fixed child links merged into it).
        sole: The sole rectangle (in ``frame``), or None for a point foot.
        point: A point foot's contact point (in ``frame``, m); None for a sole.
        own_spheres: Whether the URDF's own sphere geoms of the body are the foot's floor
            contacts in MuJoCo (their support polygon covers the sole); otherwise MuJoCo gets
            small spheres at the sole's corners (or the contact point).
    """

    frame: str
    body: str
    sole: Sole | None
    point: tuple[float, float, float] | None = None
    own_spheres: bool = False

    def contact_points(self) -> np.ndarray:
        """Where the foot touches the floor (k×3, contact-frame coordinates, m): the sole's
        four corners or the point."""
        if self.sole is not None:
            return self.sole.corners()
        return np.array([self.point])


def sole_from_geometry(frame: str, geometry: PointSet) -> tuple[Sole | None, np.ndarray, bool]:
    """The sole of a foot whose collision geometry is ``geometry`` (contact-frame coordinates).

    Returns ``(sole or None, lowest point (3,), own_spheres)``: the sole rectangle on the plane
    of the lowest point (None when the points within :data:`SOLE_TOLERANCE` of it span less
    than :data:`MIN_SOLE_SIDE`: a point foot), the centre of those points on that plane, and
    whether they are all spheres.
    """
    heights = geometry.heights(np.array([0.0, 0.0, 1.0]))
    z = float(heights.min())
    touching = heights <= z + SOLE_TOLERANCE
    xy = geometry.points[touching, :2]
    own = bool(np.all(geometry.radii[touching] > 0.0))
    centre = np.array([*xy.mean(axis=0), z])
    rectangle = inscribed_rectangle(xy)
    if rectangle is None:
        return None, centre, own
    return Sole(frame, rectangle[0], rectangle[1], z), centre, own


def inscribed_rectangle(xy: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The largest-area axis-aligned rectangle inside the convex hull of ``xy`` (k×2, m),
    as ``((x0, x1), (y0, y1))``; None when the hull is narrower than :data:`MIN_SOLE_SIDE`.

    Maximizes ``log(x1 − x0) + log(y1 − y0)`` (concave) with the four corners inside the
    hull's facets (linear): a convex problem, solved with SLSQP.
    """
    from scipy.optimize import minimize
    from scipy.spatial import ConvexHull, QhullError

    lo, hi = xy.min(axis=0), xy.max(axis=0)
    if np.any(hi - lo < MIN_SOLE_SIDE):
        return None
    # In units of the points' extent about their box's centre: a well-scaled problem.
    origin, unit = 0.5 * (lo + hi), float(np.max(hi - lo))
    pts = (xy - origin) / unit
    try:
        hull = ConvexHull(pts)
    except QhullError:
        return None
    A, b = hull.equations[:, :2], -hull.equations[:, 2]  # A p <= b inside
    # Corner (x_i, y_j) of u = (x0, x1, y0, y1): rows of A acting on u.
    rows = []
    for ix, iy in ((0, 2), (1, 2), (1, 3), (0, 3)):
        M = np.zeros((len(A), 4))
        M[:, ix], M[:, iy] = A[:, 0], A[:, 1]
        rows.append(M)
    G, h = np.vstack(rows), np.tile(b, 4)
    # A feasible start: the points' box shrunk about the hull's centroid until inside.
    c, half = pts[hull.vertices].mean(axis=0), 0.5 * (hi - lo) / unit
    s = 0.5 * float(np.min((b - A @ c) / (np.abs(A) @ half)))
    u0 = np.array([c[0] - s * half[0], c[0] + s * half[0], c[1] - s * half[1], c[1] + s * half[1]])

    def cost(u: np.ndarray) -> float:
        return -np.log(u[1] - u[0]) - np.log(u[3] - u[2])

    def grad(u: np.ndarray) -> np.ndarray:
        w, v = u[1] - u[0], u[3] - u[2]
        return np.array([1 / w, -1 / w, 1 / v, -1 / v])

    result = minimize(
        cost,
        u0,
        jac=grad,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": lambda u: h - G @ u, "jac": lambda u: -G}],
        options={"ftol": 1e-14, "maxiter": 500},
    )
    # SLSQP may stop at the optimum with a line-search status: any feasible improvement counts.
    u = result.x
    if not (np.all(G @ u <= h + 1e-12) and u[1] > u[0] and u[3] > u[2] and cost(u) <= cost(u0)):
        u = u0
    x0, x1, y0, y1 = u * unit + np.repeat(origin, 2)
    if x1 - x0 < MIN_SOLE_SIDE or y1 - y0 < MIN_SOLE_SIDE:
        return None
    return (float(x0), float(x1)), (float(y0), float(y1))


def covers(geometry: PointSet, sole: Sole) -> bool:
    """Whether the spheres of ``geometry`` (contact-frame coordinates) that touch the sole
    plane hold up the whole sole: its corners lie in their support polygon."""
    from scipy.spatial import ConvexHull, QhullError

    heights = geometry.heights(np.array([0.0, 0.0, 1.0]))
    spheres = (geometry.radii > 0.0) & (np.abs(heights - sole.z) <= SOLE_TOLERANCE)
    xy = geometry.points[spheres, :2]
    if len(xy) < 3:
        return False
    try:
        hull = ConvexHull(xy)
    except QhullError:
        return False
    inside = hull.equations[:, :2] @ sole.corners()[:, :2].T + hull.equations[:, 2:3]
    return bool(np.all(inside <= 1e-9))


def detect_feet(
    parents: Sequence[int], lowest: Mapping[int, float], band: float = FOOT_BAND
) -> list[int]:
    """The feet of a kinematic tree (module docstring's rule), as joint indices.

    Args:
        parents: ``parents[j]`` is joint ``j``'s parent (pinocchio numbering: 0 the universe,
            1 the free-flyer base).
        lowest: The height (m) of the lowest collision point of each joint's body, in the
            neutral pose; bodies without collision geometry are left out.
        band: :data:`FOOT_BAND`.
    """
    children: dict[int, list[int]] = {j: [] for j in range(len(parents))}
    for j in range(2, len(parents)):
        children[parents[j]].append(j)
    candidates: list[int] = []
    for leaf in (j for j in range(2, len(parents)) if not children[j]):
        chain = []
        j = leaf
        while j > 1:
            chain.append(j)
            j = parents[j]
        ranked = [j for j in reversed(chain) if j in lowest]  # from the base down
        if not ranked:
            continue
        low = min(lowest[j] for j in ranked)
        foot = next(j for j in ranked if lowest[j] <= low + SOLE_TOLERANCE)
        if foot not in candidates:
            candidates.append(foot)
    if not candidates:
        return []
    floor = min(lowest[j] for j in candidates)
    return sorted(j for j in candidates if lowest[j] <= floor + band)


def points_up(rotation: np.ndarray) -> bool:
    """Whether the z axis of a frame with this world rotation points up (within
    :data:`UPRIGHT_TOLERANCE`)."""
    return bool(rotation[2, 2] >= np.cos(UPRIGHT_TOLERANCE))


def check_flat(foot: Foot, rotation: np.ndarray, pose: str) -> None:
    """Raise unless the sole of ``foot`` is level (within :data:`FLAT_TOLERANCE`) when its
    contact frame has the world ``rotation`` in the standing pose ``pose``."""
    if foot.sole is None:
        return
    tilt = float(np.arccos(np.clip(rotation[2, 2], -1.0, 1.0)))
    if tilt > FLAT_TOLERANCE:
        raise CrossWBCError(
            f"in the pose {pose!r} the sole of {foot.frame!r} is tilted {np.degrees(tilt):.1f} "
            f"deg from the floor (at most {np.degrees(FLAT_TOLERANCE):g}): give a standing pose "
            "whose ankles keep the soles level"
        )
