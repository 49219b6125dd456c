"""The horizontal COG acceleration a flat stance gives at nominal load (dissertation eq.
3.60–3.64; the support region of :mod:`scenarios.support`): rows on
``ẍ_H = J_H q̈ + J̇_H v`` (m/s², world x, y; ``J_H`` the COM Jacobian's x, y rows).

* per edge ``i`` of the support polygon (outward normal ``n_i``, ``n_i·p ≤ b_i`` inside):
  ``ω₀² (n_i·x − b_i) ≤ n_i·ẍ_H`` — the ZMP of (3.64) with ``f_rz = M g`` inside the polygon
  (``ω₀² = g/z̄``) — and ``n_i·ẍ_H ≤ (b_i − n_i·ξ − dt n_i·ẋ)/(c dt² + dt/ω₀)`` — the capture
  point ``ξ = x + ẋ/ω₀`` still inside one control period later, with the integrator
  ``ẋ⁺ = ẋ + dt ẍ``, ``x⁺ = x + dt ẋ + c dt² ẍ`` (c = ``position_factor``). When the capture
  point is already outside (a push the pendulum cannot take) the two conflict and the ZMP wins,
  as the position bounds do in Del Prete 2018 (§IV): the upper bound is raised to the lower one,
  the ZMP on the edge, the most the support can brake;
* per friction facet ``d_j`` of the contacts: ``d_j·ẍ_H ≤ s μ_j cos(π/k) g``.

The polygon is the hull of the soles scaled by ``cop_scale·s`` about their centres, and
``s = support_scale < 1`` keeps the rows inside the contacts' own (CoP, friction): a COG level
blocked by them leaves the contacts room for the levels below — the share of the load between
the soles, the yaw moment, a vertical motion — instead of pinning every contact row at once
(a degenerate vertex, on which the strict hierarchy leaves the levels below nothing).

Where the COG asks for what the support gives, they are inactive and the hierarchy is
unchanged. A COG task asking for more is *blocked* by them (and the robust hierarchy relaxes
it) instead of being met through the centroidal angular momentum (the limbs whirl) or a
vertical acceleration that widens the contacts' cones (the body bounces).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from scenarios.limits import ContactLimits, SupportRegion
from scenarios.support import GRAVITY, MAX_TILT, SupportGeometry, region_arrays

from .base import Family, StepData
from .registry import LoweringContext, lowers


class SupportLimits(Family):
    """ZMP, capture-point and friction rows of the stance (inactive, ±inf, at a step whose
    contacts give no flat support region: :meth:`scenarios.support.SupportGeometry.region`).

    Args:
        blocks: The contacts' variable blocks (their contacts make the support).
        scale: The support region's fraction of the contacts' limits
            (:class:`scenarios.limits.SupportRegion`): the soles are scaled by
            ``cop_scale·scale`` about their centres, the facets' μ by ``scale``.
        cop_scale, facets: The contact limits' CoP scale and friction facets
            (:class:`scenarios.limits.ContactLimits`).
        dt, position_factor: The integrator (``q⁺ = q + dt v + c dt² q̈``, s).
        nv: Number of generalized velocities (the rows act on q̈).
    """

    group = "support"

    def __init__(
        self,
        blocks,
        *,
        scale: float,
        cop_scale: float,
        facets: int,
        dt: float,
        position_factor: float,
        nv: int,
    ) -> None:
        self._frames = [b.contact.frame for b in blocks]
        self._geometry = SupportGeometry(
            [b.contact for b in blocks],
            scale=cop_scale * scale,
            facets=facets,
            friction_scale=scale,
        )
        self._dt, self._c = dt, position_factor
        self._nv = nv
        self._edges = self._geometry.points
        self._facets = self._geometry.facets
        self._fids: list[int] | None = None
        self._T = np.zeros((len(self._frames), 3))  # the contact frames' origins (m, world)
        self._cos_tilt = math.cos(MAX_TILT)
        self._last: tuple[np.ndarray, np.ndarray] = (np.zeros((0, 2)), np.zeros((0, 2)))

    @staticmethod
    def applies(levels) -> bool:
        """Whether a stack with these ``[(priority, tasks)]`` levels gets the rows: it holds a
        COG task (kind ``"com"``) on x or y whose level, with those above it, leaves the
        vertical COG or an axis of the centroidal angular momentum (kind
        ``"angular_momentum"``) to the levels below — the channels through which the task
        could be met beyond what the support gives. A level holding all six rows of the
        centroidal dynamics (:func:`scenarios.balance_tasks`) is blocked by the contacts'
        own rows, and a stack without a horizontal COG task asks the support for nothing (its
        passive motion, dissertation eq. 3.30, stays as it is)."""
        held: set[str] = set()
        for _, tasks in sorted(levels, key=lambda level: level[0]):
            for t in tasks:
                if t.kind == "com":
                    held |= {f"com_{a}" for a in t.axes}
                elif t.kind == "angular_momentum":
                    held |= {f"L_{a}" for a in t.axes}
            horizontal = any(t.kind == "com" and set(t.axes) & {"x", "y"} for t in tasks)
            if horizontal and not {"com_z", "L_x", "L_y", "L_z"} <= held:
                return True
        return False

    @property
    def rows(self) -> int:
        return self._edges + self._facets

    def fill(self, step: StepData, C, lower, upper) -> None:
        kin = step.kin
        if self._fids is None:
            self._fids = [kin.robot.frame_id(f) for f in self._frames]
        T = self._T
        for i, f in enumerate(self._fids):
            T[i] = kin.placement(f).translation
        self._last = _support_rows(
            T,
            step.rotation_stack,
            *self._geometry.arrays,
            self._cos_tilt,
            kin.com,
            kin.com_velocity,
            kin.Jcom,
            kin.com_drift,
            self._dt,
            self._c,
            self._edges,
            C,
            lower,
            upper,
        )

    def names(self):
        """Rows named by the outward direction of their edge or facet at the last filled step
        (``support:zmp_x_max`` / ``support:capture_x_max``, ``support:friction_y_min``)."""
        normals, directions = self._last
        edges, facets = _directions(normals), _directions(directions)
        lower = [f"support:zmp_{d}" for d in edges] + [""] * (self.rows - len(edges))
        upper = [f"support:capture_{d}" for d in edges] + [""] * (self._edges - len(edges))
        upper += [f"support:friction_{d}" for d in facets] + [""] * (self._facets - len(facets))
        return lower, upper


@njit(cache=True, error_model="numpy")
def _support_rows(
    T, R, local, owner, dirs, mu, cos_tilt, com, vcom, J, drift, dt, c, E, C, lower, upper
):
    """Write the rows (module docstring) into ``C`` (rows × nx; q̈ columns first), ``lower``,
    ``upper``: edges in the first ``E`` rows, facets after them; rows left unused are zero with
    ±inf bounds. Returns the edges' normals and the facets' directions (none when the region
    is not defined)."""
    C[:, :] = 0.0
    lower[:] = -np.inf
    upper[:] = np.inf
    ok, _, normals, offsets, height, directions, friction = region_arrays(
        T, R, local, owner, dirs, mu, cos_tilt
    )
    zbar = com[2] - height
    if not ok or zbar <= 0.0:
        return np.zeros((0, 2)), np.zeros((0, 2))
    nv = J.shape[1]
    w = math.sqrt(GRAVITY / zbar)
    for i in range(normals.shape[0]):
        nx, ny = normals[i, 0], normals[i, 1]
        for j in range(nv):
            C[i, j] = nx * J[0, j] + ny * J[1, j]
        nd = nx * drift[0] + ny * drift[1]
        npos = nx * com[0] + ny * com[1]
        nvel = nx * vcom[0] + ny * vcom[1]
        lo = w * w * (npos - offsets[i])
        hi = (offsets[i] - npos - nvel / w - dt * nvel) / (c * dt * dt + dt / w)
        lower[i] = lo - nd
        upper[i] = max(hi, lo) - nd
    for r in range(directions.shape[0]):
        dx, dy = directions[r, 0], directions[r, 1]
        for j in range(nv):
            C[E + r, j] = dx * J[0, j] + dy * J[1, j]
        upper[E + r] = friction[r] * GRAVITY - (dx * drift[0] + dy * drift[1])
    return normals, directions


def warm_up() -> None:
    """Load (or compile) :func:`_support_rows` before the first control step."""
    R = np.eye(3)[None].copy()
    local = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    C = np.zeros((7, 4))
    _support_rows(
        np.zeros((1, 3)),
        R,
        local,
        np.zeros(3, dtype=np.int64),
        np.eye(2),
        np.ones(1),
        0.5,
        np.array([0.2, 0.2, 1.0]),
        np.zeros(3),
        np.zeros((3, 4)),
        np.zeros(3),
        0.002,
        1.0,
        3,
        C,
        np.zeros(7),
        np.zeros(7),
    )


def _directions(normals: np.ndarray) -> list[str]:
    """``x_max``, ``y_min``... by the dominant component of each direction, with an index
    where several rows share one (``x_max[1]``)."""
    names = []
    for n in normals:
        axis = 0 if abs(n[0]) >= abs(n[1]) else 1
        names.append(f"{'xy'[axis]}_{'max' if n[axis] > 0 else 'min'}")
    seen: dict[str, int] = {}
    out = []
    for name in names:
        count = seen.get(name, 0)
        seen[name] = count + 1
        out.append(name if names.count(name) == 1 else f"{name}[{count}]")
    return out


@lowers(SupportRegion, rank=5)
def support_families(items, context: LoweringContext) -> list[Family]:
    """The support rows, on stacks they apply to (:meth:`SupportLimits.applies`) with
    contacts in force; the soles and facets are those of the stack's contact limits (their
    defaults when it holds none)."""
    if not (context.blocks and SupportLimits.applies(context.levels)):
        return []
    contact = context.item(ContactLimits) or ContactLimits()
    o = context.options
    return [
        SupportLimits(
            context.blocks,
            scale=item.scale,
            cop_scale=contact.cop_scale,
            facets=contact.facets,
            dt=o.dt,
            position_factor=o.position_factor,
            nv=context.nv,
        )
        for item in items
    ]
