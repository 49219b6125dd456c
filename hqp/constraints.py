"""Level 0 of the cascade: the hard rows every solution satisfies.

Decision variables ``x = [q̈ (nv); y]`` where ``y`` stacks the contact force variables,
scaled by ``s`` = robot mass (kg) so that forces and accelerations have similar magnitudes:
each contact wrench is ``w_c = s G_c y_c`` (world-aligned ``[force; torque]`` at the contact
frame origin, N and N·m):

* surface contact, ``contact_model="wrench"``: ``y_c`` is the 6D wrench / s (``G = I``);
* surface contact, ``contact_model="corners"``: ``y_c`` stacks one 3D force per sole corner
  (``G = [I … I; [p₁]× … [p₄]×]``), each inside its friction pyramid, so the centre of pressure
  is inside the sole by construction;
* point contact: ``y_c`` is the 3D force / s.

The torques are eliminated through the actuated rows of the dynamics (the results are the
same as keeping τ as a variable), ``τ = M_a q̈ + h_a − K_aᵀ y`` with ``K_c = s G_cᵀ J_c``.

Equalities (dissertation eq. 2.1–2.4): the unactuated dynamics ``M_u q̈ + h_u = K_uᵀ y`` and
the contact accelerations ``J_c q̈ + J̇_c v = 0``. Inequalities, each family switchable in
:class:`hqp.controller.HQPOptions`, as two-sided rows ``l ≤ C x ≤ u``:

* unilaterality ``n·f ≥ f_min``; friction pyramid with ``k`` facets inscribed in Coulomb's
  cone, ``(cos θᵢ t₁ + sin θᵢ t₂ − μ cos(π/k) n)·f ≤ 0``;
* centre of pressure inside the sole rectangle (surface contacts in the wrench model);
* the yaw moment of a surface contact (wrench model) inside the contact wrench cone of its
  rectangle: with half-sizes ``X, Y`` and the sole-centre wrench ``(f, τ)`` in the sole frame,
  ``−μ(X+Y) f_z + |Y f_x − μ τ_x| + |X f_y − μ τ_y| ≤ τ_z ≤
  μ(X+Y) f_z − |Y f_x + μ τ_x| − |X f_y + μ τ_y|`` (Caron, Pham, Nakamura, "Stability of
  surface contacts for humanoid robots", ICRA 2015, eq. 15–16), eight rows per sole. Without
  them the yaw moment is free, which no sole can deliver on a low-friction floor;
* torque limits ``|τ| ≤ τ_max`` (URDF effort);
* joint position/velocity bounds at the acceleration level in discrete time (Del Prete,
  "Joint Position and Velocity Bounds in Discrete-Time Acceleration/Torque Control of Robot
  Manipulators", RA-L 2018), see :func:`joint_acceleration_bounds`;
* obstacle distances ``d ≥ safety`` through the same discrete-time viability bound on d̈.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from scenarios.contacts import Contact, SurfaceContact, yaw_rows
from scenarios.kinematics import Kinematics

INF = np.inf


def joint_acceleration_bounds(
    q: np.ndarray,
    v: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    v_max: np.ndarray,
    *,
    dt: float,
    max_deceleration: float,
    position_factor: float = 1.0,
    position: bool = True,
    velocity: bool = True,
    viability: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Acceleration bounds keeping joints inside position and velocity limits (Del Prete 2018).

    With one step of horizon ``dt`` (s) and the integrator ``v⁺ = v + dt q̈``,
    ``q⁺ = q + dt v + c dt² q̈`` (``c = position_factor``: ½ for Del Prete's exact
    integration, 1 for the semi-implicit Euler of MuJoCo):

    * position: ``(q_min − q − dt v)/(c dt²) ≤ q̈ ≤ (q_max − q − dt v)/(c dt²)``;
    * velocity: ``(−v_max − v)/dt ≤ q̈ ≤ (v_max − v)/dt``;
    * viability: from ``q⁺, v⁺`` the joint can still stop before its limit with the maximum
      deceleration ``ā`` (rad/s²): ``(v⁺)² ≤ 2 ā (q_max − q⁺)`` — the larger root of that
      quadratic in q̈ (mirrored for the lower limit).

    When the bounds conflict the position bounds win (Del Prete, §IV): the others are clipped
    into the position interval.

    Args:
        q, v: Joint positions (rad) and velocities (rad/s).
        q_min, q_max: Position limits (rad; ±inf for none).
        v_max: Velocity limits (rad/s; inf for none).
        dt: Horizon (s), normally the control period.
        max_deceleration: ā (rad/s²).

    Returns:
        ``(lower, upper, lower_family, upper_family)`` — bounds on q̈ (rad/s²) and, per
        joint, which family binds (0 position, 1 velocity, 2 viability, -1 none).
    """
    n = q.shape[0]
    c = position_factor * dt * dt
    fam_lo = np.full(n, -1)
    fam_hi = np.full(n, -1)
    with np.errstate(invalid="ignore", divide="ignore"):
        p_lo = (q_min - q - dt * v) / c if position else np.full(n, -INF)
        p_hi = (q_max - q - dt * v) / c if position else np.full(n, INF)
        candidates_lo = [p_lo]
        candidates_hi = [p_hi]
        if velocity:
            candidates_lo.append((-v_max - v) / dt)
            candidates_hi.append((v_max - v) / dt)
        else:
            candidates_lo.append(np.full(n, -INF))
            candidates_hi.append(np.full(n, INF))
        if viability:
            a = max_deceleration
            # Upper: dt² q̈² + (2 dt v + 2 ā c) q̈ + v² − 2 ā (q_max − q − dt v) ≤ 0.
            b = 2 * dt * v + 2 * a * c
            D = q_max - q - dt * v
            disc = b * b - 4 * dt * dt * (v * v - 2 * a * D)
            hi = np.where(disc >= 0, (-b + np.sqrt(np.maximum(disc, 0))) / (2 * dt * dt), -v / dt)
            hi = np.where(np.isfinite(D), hi, INF)
            # Lower (mirror: q → −q): dt² q̈² − (2 dt v − 2 ā c) q̈ ... by symmetry.
            b = -2 * dt * v + 2 * a * c
            D = q - q_min + dt * v
            disc = b * b - 4 * dt * dt * (v * v - 2 * a * D)
            lo = -np.where(disc >= 0, (-b + np.sqrt(np.maximum(disc, 0))) / (2 * dt * dt), v / dt)
            lo = np.where(np.isfinite(D), lo, -INF)
            candidates_lo.append(lo)
            candidates_hi.append(hi)
        else:
            candidates_lo.append(np.full(n, -INF))
            candidates_hi.append(np.full(n, INF))
    L = np.vstack(candidates_lo)
    U = np.vstack(candidates_hi)
    fam_lo = np.argmax(L, axis=0)
    fam_hi = np.argmin(U, axis=0)
    lower = L[fam_lo, np.arange(n)]
    upper = U[fam_hi, np.arange(n)]
    fam_lo = np.where(np.isfinite(lower), fam_lo, -1)
    fam_hi = np.where(np.isfinite(upper), fam_hi, -1)
    bad = lower > upper
    if np.any(bad):
        # Position wins: clip the other bounds into [p_lo, p_hi]; a degenerate interval
        # keeps the value nearest to the (velocity/viability) request.
        mid = np.clip(0.5 * (lower + upper), p_lo, p_hi)
        lower = np.where(bad, mid, lower)
        upper = np.where(bad, mid, upper)
        fam_lo = np.where(bad, 0, fam_lo)
        fam_hi = np.where(bad, 0, fam_hi)
    return lower, upper, fam_lo, fam_hi


def _joint_bounds(q, v, q_min, q_max, v_max, dt, a, c, position, velocity, viability):
    """The ``(lower, upper)`` of :func:`joint_acceleration_bounds` without the families
    (the same arithmetic, fewer temporaries; the families are only needed for names)."""
    n = q.shape[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        dtv = dt * v
        if position:
            p_lo = (q_min - q - dtv) / c
            p_hi = (q_max - q - dtv) / c
        else:
            p_lo = np.full(n, -INF)
            p_hi = np.full(n, INF)
        lower, upper = p_lo, p_hi
        if velocity:
            lower = np.maximum(lower, (-v_max - v) / dt)
            upper = np.minimum(upper, (v_max - v) / dt)
        if viability:
            dt2 = 2 * dt * dt
            b = 2 * dt * v + 2 * a * c
            D = q_max - q - dtv
            disc = b * b - 4 * dt * dt * (v * v - 2 * a * D)
            hi = np.where(disc >= 0, (-b + np.sqrt(np.maximum(disc, 0))) / dt2, -v / dt)
            hi = np.where(np.isfinite(D), hi, INF)
            b = -2 * dt * v + 2 * a * c
            D = q - q_min + dtv
            disc = b * b - 4 * dt * dt * (v * v - 2 * a * D)
            lo = -np.where(disc >= 0, (-b + np.sqrt(np.maximum(disc, 0))) / dt2, v / dt)
            lo = np.where(np.isfinite(D), lo, -INF)
            lower = np.maximum(lower, lo)
            upper = np.minimum(upper, hi)
    bad = lower > upper
    if bad.any():
        mid = np.clip(0.5 * (lower + upper), p_lo, p_hi)
        lower = np.where(bad, mid, lower)
        upper = np.where(bad, mid, upper)
    return lower, upper


_FAMILY = ("position", "velocity", "viability")


class Inequalities:
    """Two-sided rows ``l ≤ C x ≤ u`` with a name for each side of each row.

    Names are built lazily (only when a report asks for the active rows): ``names`` is a
    callable returning ``(lower_names, upper_names)``. ``groups`` maps each row family
    (``"contact"``, ``"torque"``, ``"joint"``, ``"obstacle"``) to its rows.
    """

    def __init__(self, C, lower, upper, names, groups: dict[str, slice] | None = None) -> None:
        self.C = C
        self.lower = lower
        self.upper = upper
        self.groups = groups or {}
        self._names = names
        self._cache: tuple[list[str], list[str]] | None = None
        self._scales: tuple[np.ndarray, np.ndarray] | None = None

    @property
    def lower_names(self) -> list[str]:
        if self._cache is None:
            self._cache = self._names()
        return self._cache[0]

    @property
    def upper_names(self) -> list[str]:
        if self._cache is None:
            self._cache = self._names()
        return self._cache[1]

    @property
    def size(self) -> int:
        return self.C.shape[0]

    def violation(self, x: np.ndarray) -> float:
        """Largest violation (in the rows' units), scaled by 1 + |bound|."""
        if self.C.shape[0] == 0:
            return 0.0
        y = self.C @ x
        if self._scales is None:  # 1 + |bound|, the same for every x of this step
            self._scales = (1.0 + np.abs(self.upper), 1.0 + np.abs(self.lower))
        su, sl = self._scales
        with np.errstate(invalid="ignore"):
            over = (y - self.upper) / su
            under = (self.lower - y) / sl
        # ±inf bounds give nan or -inf here, which max ignores through fmax.
        return float(np.fmax(np.fmax.reduce(over), np.fmax.reduce(under)))

    def with_bounds(self, lower: np.ndarray, upper: np.ndarray) -> Inequalities:
        """The same rows (and names) with other bounds."""
        out = Inequalities(self.C, lower, upper, self._names, self.groups)
        out._cache = self._cache
        return out

    def active(self, x: np.ndarray, tol: float = 1e-6) -> tuple[str, ...]:
        """Names of the rows at (or beyond) a bound."""
        if self.C.shape[0] == 0:
            return ()
        y = self.C @ x
        out = []
        with np.errstate(invalid="ignore"):
            up = y >= self.upper - tol * (1.0 + np.abs(self.upper))
            lo = y <= self.lower + tol * (1.0 + np.abs(self.lower))
        for i in np.flatnonzero(up):
            out.append(self.upper_names[i])
        for i in np.flatnonzero(lo):
            out.append(self.lower_names[i])
        return tuple(out)


@dataclass
class ContactBlock:
    """Where one contact's variables sit in ``x`` and how they map to its wrench."""

    contact: Contact
    start: int  # first index of y_c in x
    size: int
    corners: bool


class LevelZero:
    """Builds the hard rows of one control step. Keep one per controller (layouts cached)."""

    def __init__(self, robot, options) -> None:
        self.robot = robot
        self.options = options
        self.nv = robot.nv
        self.n = robot.n
        self.scale = float(robot.mass)
        self.effort = np.asarray(robot.effort_limit, float)
        self._torque_rows = np.flatnonzero(np.isfinite(self.effort) & (self.effort > 0))
        self._jnames = robot.joint_names
        self._layouts: dict = {}
        self._wmaps: dict = {}
        self._blocks: dict = {}

    # -- layout ---------------------------------------------------------------------------------
    def _static(self, contacts, blocks, nx) -> dict:
        """Row counts, static names and patterns of the inequality rows (cached per contact
        set: the same contacts give the same rows at every step)."""
        key = tuple((c.frame, c.kind) for c in contacts)
        lay = self._layouts.get(key)
        if lay is not None:
            return lay
        opt, n = self.options, self.n
        k = opt.friction_facets
        lo_n, up_n = [], []
        for b in blocks:
            labels = (
                [f"{b.contact.frame}:corner{i}" for i in range(4)]
                if b.corners
                else [b.contact.frame]
            )
            for label in labels:
                if opt.friction:
                    lo_n += [""] * k
                    up_n += [f"{label}:friction[{i}]" for i in range(k)]
                if opt.unilateral:
                    lo_n.append(f"{label}:normal")
                    up_n.append("")
        soles = [b.contact.frame for b, _ in _wrench_soles(blocks, blocks)]
        if opt.cop:
            for f in soles:
                lo_n += [""] * 4
                up_n += [f"{f}:cop_x_max", f"{f}:cop_x_min", f"{f}:cop_y_max", f"{f}:cop_y_min"]
        if opt.torsion:
            for f in soles:
                lo_n += [""] * 8
                up_n += [f"{f}:friction_yaw_max[{i}]" for i in range(4)]
                up_n += [f"{f}:friction_yaw_min[{i}]" for i in range(4)]
        if opt.torque_limits and self._torque_rows.size:
            lo_n += [f"{self._jnames[j]}:tau_min" for j in self._torque_rows]
            up_n += [f"{self._jnames[j]}:tau_max" for j in self._torque_rows]
        rows = len(lo_n)
        joints = opt.joint_position_limits or opt.joint_velocity_limits
        lay = {
            "lower_names": lo_n,
            "upper_names": up_n,
            "joint_rows": np.arange(rows, rows + n) if joints else None,
            "joint_cols": 6 + np.arange(n),
            "rows": rows + (n if joints else 0),
            "cos": np.cos(2 * np.pi * np.arange(k) / k),
            "sin": np.sin(2 * np.pi * np.arange(k) / k),
            "pinf": np.full(n, INF),
            "ninf": np.full(n, -INF),
        }
        self._layouts[key] = lay
        return lay

    def _wrench_map(self, b: ContactBlock, d: int, nx: int) -> np.ndarray:
        """The constant (read-only, shared between steps) wrench map of a contact whose
        variables are its wrench / s."""
        key = (b.start, d, nx)
        W = self._wmaps.get(key)
        if W is None:
            W = np.zeros((6, nx))
            W[:d, b.start : b.start + d] = self.scale * np.eye(d)
            W.setflags(write=False)
            self._wmaps[key] = W
        return W

    def layout(self, contacts: tuple[Contact, ...]) -> list[ContactBlock]:
        # Cached per contact objects (the blocks keep them alive, so ids stay unique).
        key = (self.options.contact_model, *map(id, contacts))
        blocks = self._blocks.get(key)
        if blocks is None:
            blocks = self._blocks[key] = self._layout(contacts)
        return blocks

    def _layout(self, contacts: tuple[Contact, ...]) -> list[ContactBlock]:
        blocks = []
        start = self.nv
        corners = self.options.contact_model == "corners"
        for c in contacts:
            as_corners = corners and isinstance(c, SurfaceContact)
            size = 12 if as_corners else c.dim
            blocks.append(ContactBlock(c, start, size, as_corners))
            start += size
        return blocks

    def build(self, kin: Kinematics, contacts: tuple[Contact, ...], obstacles, t: float):
        """All level-0 quantities at the current state of ``kin``.

        Returns a :class:`Step` holding the equalities, inequalities, the torque map
        ``τ = T x + t0``, the wrench maps and the contact Jacobians.
        """
        opt = self.options
        nv, n, s = self.nv, self.n, self.scale
        blocks = self.layout(contacts)
        nx = nv + sum(b.size for b in blocks)
        M, h = kin.M, kin.h
        # K (ny × nv): generalized force = Kᵀ y.  W: wrench maps (6 × nx) per contact.
        Jc_rows, dc_rows = [], []
        K = np.zeros((nx - nv, nv))
        wrench_maps = []
        force_maps = []  # per friction-constrained force: (3 × nx map to the world force, contact)
        rotations = []
        for b in blocks:
            c = b.contact
            fid = kin.robot.frame_id(c.frame)
            J6 = kin.jacobian(fid)
            Jc = c.jacobian(kin)
            Jc_rows.append(Jc)
            dc_rows.append(c.drift(kin))
            R = kin.placement(fid).rotation
            rotations.append(R)
            r0 = b.start - nv
            if b.corners:
                W = np.zeros((6, nx))
                P = c.corners_world(kin)  # 4 × 3, world-aligned, relative to frame origin
                for i in range(4):
                    sl = slice(b.start + 3 * i, b.start + 3 * i + 3)
                    W[:3, sl] = s * np.eye(3)
                    W[3:, sl] = s * _skew(P[i])
                    force_maps.append((b.start + 3 * i, c, R, 0.25))
                    # Corner point Jacobian: J_lin − [p]× J_ang.
                    K[r0 + 3 * i : r0 + 3 * i + 3] = s * (J6[:3] - _skew(P[i]) @ J6[3:])
            else:
                d = c.dim
                W = self._wrench_map(b, d, nx)
                K[r0 : r0 + d] = s * Jc
                force_maps.append((b.start, c, R, 1.0))
            wrench_maps.append((c.frame, W))
        # Equalities E x = e.
        Jc = np.vstack(Jc_rows) if Jc_rows else np.zeros((0, nv))
        dc = np.concatenate(dc_rows) if dc_rows else np.zeros(0)
        E = np.zeros((6 + Jc.shape[0], nx))
        E[:6, :nv] = M[:6]
        E[:6, nv:] = -K[:, :6].T
        E[6:, :nv] = Jc
        e = np.concatenate([-h[:6], -dc])
        # Torques τ = T x + t0.
        T = np.zeros((n, nx))
        T[:, :nv] = M[6:]
        T[:, nv:] = -K[:, 6:].T
        t0 = h[6:].copy()

        lay = self._static(contacts, blocks, nx)
        m_static = lay["rows"]
        prox = []
        if opt.obstacles:
            for task in obstacles:
                prox.extend((task, p) for p in task.proximities(kin, t))
        m = m_static + len(prox)
        C = np.zeros((m, nx))
        if lay["joint_rows"] is not None:
            C[lay["joint_rows"], lay["joint_cols"]] = 1.0
        lower = np.full(m, -INF)
        upper = np.full(m, INF)
        row = 0
        groups: dict[str, slice] = {}
        k = opt.friction_facets
        cos_t, sin_t = lay["cos"], lay["sin"]
        for col, c, R, share in force_maps:
            nrm, t1, t2 = R[:, 2], R[:, 0], R[:, 1]
            if opt.friction:
                mu = c.friction * np.cos(np.pi / k)
                D = np.outer(cos_t, t1) + np.outer(sin_t, t2) - mu * nrm
                C[row : row + k, col : col + 3] = s * D
                upper[row : row + k] = 0.0
                row += k
            if opt.unilateral:
                C[row, col : col + 3] = s * nrm
                lower[row] = c.min_force * share
                row += 1
        if opt.cop:
            for b, R in _wrench_soles(blocks, rotations):
                sole = b.contact.sole
                Rt = R.T
                z = sole.z
                scaled = sole.scaled(opt.cop_scale)
                (x0, x1), (y0, y1) = scaled.x, scaled.y
                zero = np.zeros(3)
                px = np.concatenate([z * Rt[0], -Rt[1]])  # CoP x · f_z
                py = np.concatenate([z * Rt[1], Rt[0]])
                fz = np.concatenate([Rt[2], zero])
                C[row : row + 4, b.start : b.start + 6] = s * np.vstack(
                    [px - x1 * fz, x0 * fz - px, py - y1 * fz, y0 * fz - py]
                )
                upper[row : row + 4] = 0.0
                row += 4
        if opt.torsion:
            for b, R in _wrench_soles(blocks, rotations):
                mu = b.contact.friction * np.cos(np.pi / k)
                rows = yaw_rows(b.contact.sole.scaled(opt.cop_scale), R, mu)
                C[row : row + 8, b.start : b.start + 6] = s * rows
                upper[row : row + 8] = 0.0
                row += 8
        groups["contact"] = slice(0, row)
        fam = None
        if opt.torque_limits and self._torque_rows.size:
            r = self._torque_rows
            nr = r.size
            lim = self.effort[r]
            C[row : row + nr] = T[r]
            lower[row : row + nr] = -lim - t0[r]
            upper[row : row + nr] = lim - t0[r]
            groups["torque"] = slice(row, row + nr)
            row += nr
        if lay["joint_rows"] is not None:
            robot = self.robot
            jargs = (
                kin.q[7:].copy(),
                kin.v[6:].copy(),
                robot.q_min if opt.joint_position_limits else lay["ninf"],
                robot.q_max if opt.joint_position_limits else lay["pinf"],
                robot.v_max if opt.joint_velocity_limits else lay["pinf"],
            )
            lower[row : row + n], upper[row : row + n] = _joint_bounds(
                *jargs,
                opt.dt,
                opt.max_deceleration,
                opt.position_factor * opt.dt * opt.dt,
                opt.joint_position_limits,
                opt.joint_velocity_limits,
                opt.joint_position_limits and opt.viability,
            )

            def fam(jargs=jargs, opt=opt):
                # Which family binds per joint: only for the names of active rows.
                return joint_acceleration_bounds(
                    *jargs,
                    dt=opt.dt,
                    max_deceleration=opt.max_deceleration,
                    position_factor=opt.position_factor,
                    position=opt.joint_position_limits,
                    velocity=opt.joint_velocity_limits,
                    viability=opt.joint_position_limits and opt.viability,
                )[2:]

            groups["joint"] = slice(row, row + n)
            row += n
        groups["obstacle"] = slice(row, row + len(prox))
        prox_names = []
        for task, p in prox:
            lo, _, fl, _ = joint_acceleration_bounds(
                np.array([p.distance]),
                np.array([p.rate]),
                np.array([task.safety]),
                np.array([INF]),
                np.array([INF]),
                dt=opt.dt,
                max_deceleration=opt.obstacle_deceleration,
                position_factor=opt.position_factor,
                velocity=False,
            )
            C[row, :nv] = p.J[0]
            lower[row] = lo[0] - p.drift
            prox_names.append(f"{task.name}:{p.frame}:{_FAMILY[fl[0]]}")
            row += 1

        def names(lay=lay, fam=fam, prox_names=prox_names):
            lo_n = list(lay["lower_names"])
            up_n = list(lay["upper_names"])
            if fam is not None:
                jn = self._jnames
                flo, fup = fam()
                lo_n += [f"{jn[j]}:{_FAMILY[f]}_lower" for j, f in enumerate(flo)]
                up_n += [f"{jn[j]}:{_FAMILY[f]}_upper" for j, f in enumerate(fup)]
            lo_n += prox_names
            up_n += [""] * len(prox_names)
            return lo_n, up_n

        ineq = Inequalities(C, lower, upper, names, groups)
        return Step(nx, blocks, E, e, T, t0, ineq, wrench_maps, Jc, dc)


@dataclass
class Step:
    """Level-0 data of one control step."""

    nx: int
    blocks: list[ContactBlock]
    E: np.ndarray
    e: np.ndarray
    T: np.ndarray
    t0: np.ndarray
    ineq: Inequalities
    wrench_maps: list[tuple[str, np.ndarray]]
    Jc: np.ndarray
    dc: np.ndarray


def _wrench_soles(blocks: list[ContactBlock], extra: list):
    """``(block, item)`` for the surface contacts whose variables are their wrench (the CoP
    and yaw rows apply to them; corner forces satisfy both by construction)."""
    return [
        (b, e)
        for b, e in zip(blocks, extra, strict=True)
        if not b.corners and isinstance(b.contact, SurfaceContact)
    ]


def _skew(p: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
