"""The fixed layout of a control step: decision variables, level 0, objective levels.

Decision variables ``x = [q̈ (nv); y]`` where ``y`` stacks the contact force variables, scaled
by ``s`` = robot mass (kg) so that forces and accelerations have similar magnitudes: each
contact wrench is ``w_c = s G_c y_c`` (world-aligned ``[force; torque]`` at the contact frame
origin, N and N·m, the force on the robot):

* surface contact, ``contact_model="wrench"``: ``y_c`` is the 6D wrench / s (``G = I``);
* surface contact, ``contact_model="corners"``: ``y_c`` stacks one 3D force per sole corner
  (``G = [I … I; [p₁]× … [p₄]×]``), each inside its friction pyramid, so that the centre of
  pressure is inside the sole by construction;
* point contact: ``y_c`` is the 3D force / s.

The torques are eliminated through the actuated rows of the dynamics (the result is the same
as keeping τ as a variable): ``τ = T x + t0 = M_a q̈ + h_a − K_aᵀ y`` with ``K_c = s G_cᵀ J_c``.
Level 0 holds the equalities (dissertation eq. 2.1–2.4) — the unactuated dynamics
``M_u q̈ + h_u = K_uᵀ y`` and the contact accelerations ``J_c q̈ + J̇_c v = 0`` — and the rows of
the inequality families (:mod:`hqp.families`). The objective levels are the stack's priority
levels, ``A = [√w J  0]``, ``b = √w (a_ref − J̇ v)`` stacked over the tasks of a priority, then
the regularization levels (:mod:`hqp.levels`). A bound task has no objective row: its
inequality rows are a family of its own level (:mod:`hqp.families.bounds`), and each level
holds the inequality rows of its families (:class:`hqp.families.LevelRows`; level 0: the
constraint items').

A :class:`StepLayout` is built once per structure — the contacts, the stack's levels (task
names and dimensions), the obstacle specifications and the options — and owns every array of
the step; :meth:`StepLayout.fill` writes this step's numbers into them in place.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from scenarios.contacts import Contact, SurfaceContact
from scenarios.kinematics import Kinematics
from scenarios.tasks import TaskTerm

from . import step_rows
from .contact_forces import contact_wrenches, force_task_columns, skew
from .families import (
    ContactRows,
    Family,
    LevelRows,
    LoweringContext,
    StepData,
    TaskFamily,
    lower,
)
from .families.base import ContactBlock
from .inequalities import Inequalities
from .levels import REGULARIZATIONS, fill_regularization

INF = np.inf


@dataclass(frozen=True)
class LevelShape:
    """The structure of one objective level.

    Attributes:
        priority: The stack priority (regularization levels continue after the last one).
        tasks: Task names (or the regularization's name).
        dims: Objective rows of each task (0 for a bound task: its rows are inequalities).
        weights: Task weights inside the level.
        kind: ``"task"``, ``"regularization"`` or ``"weighted"`` (all levels merged).
    """

    priority: int
    tasks: tuple[str, ...]
    dims: tuple[int, ...]
    weights: tuple[float, ...] = ()
    kind: str = "task"

    @property
    def rows(self) -> int:
        return sum(self.dims)


@dataclass
class Step:
    """This step's numbers, as views of the layout's arrays (valid until the next fill).

    Attributes:
        E, e: Level-0 equalities.
        ineq: Level-0 inequalities (names and groups).
        T, t0: Torques ``τ = T x + t0``.
        A, b: Objective rows of every level, stacked; ``offsets`` their row ranges.
        soft: Per objective level (as ``levels``), the inequality rows of its families (in x):
            its bound tasks' soft rows (:mod:`hqp.families.bounds`).
        task_families: The families of the inequality tasks, by task name.
        levels: The shape of each level (``offsets`` has one more entry).
        task_levels: The shape of each of the stack's priority levels (the same as the first
            ``levels`` unless the weighted mode merged them into one).
        terms: Per priority level of the stack, its evaluated tasks.
        Jc, dc: Stacked contact Jacobian and drift.
        rotations: Each contact frame's rotation.
        corners: Per corner-model contact, its corners relative to the frame origin
            (world-aligned, 4 × 3); None for the others.
        pending: The level whose rows are not filled yet (−1: none): the Gauss level,
            ``[Lᵀ 0]`` on the first ``pending_columns`` columns, which needs M factored and
            the passive motion, and often has rank 0 in the null space of the tasks
            (:func:`hqp.kernels.closed_form` certifies it without them); :meth:`complete`
            fills it.
    """

    E: np.ndarray
    e: np.ndarray
    ineq: Inequalities
    T: np.ndarray
    t0: np.ndarray
    A: np.ndarray
    b: np.ndarray
    offsets: np.ndarray
    soft: tuple[Inequalities, ...]
    task_families: Mapping[str, TaskFamily]
    levels: list[LevelShape]
    task_levels: list[LevelShape]
    terms: list[tuple[TaskTerm, ...]]
    Jc: np.ndarray
    dc: np.ndarray
    rotations: list[np.ndarray]
    corners: list[np.ndarray | None]
    pending: int = -1
    pending_columns: int = 0
    fill_pending: Callable[[], None] | None = None
    blocks: Sequence[ContactBlock] = ()
    scale: float = 1.0

    @property
    def nx(self) -> int:
        return self.E.shape[1]

    def wrenches(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Contact wrenches of the decision vector ``x`` (:func:`hqp.contact_forces.contact_wrenches`)."""
        return contact_wrenches(self.blocks, self.corners, self.rotations, self.scale, x)

    def complete(self) -> None:
        """Fill the pending level's rows (see ``pending``)."""
        if self.pending >= 0 and self.fill_pending is not None:
            self.fill_pending()
        self.pending = -1


class StepLayout:
    """Arrays and row layout of the control steps of one structure.

    Args:
        robot: The robot twin.
        contacts: The contacts in force (bound).
        levels: ``[(priority, tasks)]`` of the stack's motion levels.
        constraints: The stack's constraint items (level 0's families: :mod:`hqp.families`).
        options: :class:`hqp.HQPOptions`.
    """

    def __init__(self, robot, contacts: Sequence[Contact], levels, constraints, options) -> None:
        self.robot = robot
        self.options = options
        self.nv, self.n = robot.nv, robot.n
        self.scale = float(robot.mass)
        self.blocks = self._blocks(contacts)
        self.nx = self.nv + sum(b.size for b in self.blocks)
        self._level0 = LevelRows(
            lower(LoweringContext(robot, self.blocks, levels, constraints, options)), self.nx
        )
        self.families = self._level0.families
        self._family_rows = self._level0.slices
        # Whether level 0 holds torque-limit rows (the torques are then clipped to the limits,
        # the residue of the solvers' tolerances): read at every step.
        self.torque_limited = any(f.group == "torque" for f in self.families)
        self.shapes = self._shapes(levels)
        sizes = [shape.rows for shape in self.shapes]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self._scales = self._level_scales(len(levels))
        self._soft = self._soft_levels(levels, constraints)
        self._soft_filled = [level for level in self._soft if level.rows]
        # The soft levels' families lower tasks (:class:`hqp.families.TaskFamily`).
        self.task_families: dict[str, TaskFamily] = {
            f.task: f for level in self._soft for f in level.families
        }
        ny, nv, n, nx = self.nx - self.nv, self.nv, self.n, self.nx
        ms = sum(b.contact.dim for b in self.blocks)
        self._E = np.zeros((6 + ms, nx))
        self._e = np.zeros(6 + ms)
        self._T = np.zeros((n, nx))
        self._K = np.zeros((ny, nv))
        self._A = np.zeros((int(self.offsets[-1]), nx))
        self._b = np.zeros(int(self.offsets[-1]))
        self._Jc = np.zeros((ms, nv))
        self._dc = np.zeros(ms)
        self._t0 = np.zeros(n)
        self._rotations = np.zeros((len(self.blocks), 3, 3))
        self._contact_views = self._contact_rows()
        self._contact_table, self._others = self._merged_contact_families()
        self._task_rows = self._task_views(levels)
        self._reg_views = []
        self._gauss_view = None  # the Gauss level, filled on demand (strict mode)
        row = self._task_end
        for kind, rows in zip(REGULARIZATIONS[options.regularization], self._reg_rows, strict=True):
            self._reg_views.append((kind, self._A[row : row + rows], self._b[row : row + rows]))
            if kind == "gauss" and options.mode != "weighted":
                self._gauss_view = self._reg_views[-1]
                self._gauss_level = len(self._task_shapes) + len(self._reg_views) - 1
            row += rows

    # -- structure ----------------------------------------------------------------------------
    def _blocks(self, contacts) -> list[ContactBlock]:
        blocks = []
        start = self.nv
        corners = self.options.contact_model == "corners"
        for c in contacts:
            as_corners = corners and isinstance(c, SurfaceContact)
            size = 12 if as_corners else c.dim
            blocks.append(ContactBlock(c, start, size, as_corners))
            start += size
        return blocks

    def _shapes(self, levels) -> list[LevelShape]:
        o = self.options
        self._task_shapes = shapes = [
            LevelShape(
                priority,
                tuple(t.name for t in tasks),
                tuple(0 if t.is_bound else t.dim for t in tasks),
                tuple(t.weight for t in tasks),
            )
            for priority, tasks in levels
        ]
        last = shapes[-1].priority if shapes else 0
        regs = [
            LevelShape(last + 1 + j, (name,), (rows,), (1.0,), "regularization")
            for j, (name, rows) in enumerate(self._regularization_shapes())
        ]
        if o.mode == "weighted":
            parts = shapes + regs
            return [
                LevelShape(
                    shapes[0].priority if shapes else 1,
                    tuple(t for s in parts for t in s.tasks),
                    tuple(d for s in parts for d in s.dims),
                    tuple(w for s in parts for w in s.weights),
                    "weighted",
                )
            ]
        return shapes + regs

    def _soft_levels(self, levels, constraints) -> list[LevelRows]:
        """Per objective level, the families of its inequality tasks: those of the stack's
        motion level i lowered at level i + 1 (:func:`hqp.families.lower`), all in the one
        level of the weighted mode."""
        o = self.options
        families: list[list[Family]] = [[] for _ in self.shapes]
        for i in range(len(levels)):
            context = LoweringContext(
                self.robot,
                self.blocks,
                levels,
                constraints,
                o,
                level=i + 1,
                level_weight=self._scales[i],
            )
            families[0 if o.mode == "weighted" else i].extend(lower(context))
        return [LevelRows(level, self.nx) for level in families]

    def _contact_rows(self) -> list[tuple]:
        """Per contact: ``(contact, frame id, Jc rows, J̇c v rows, K rows)``, fixed views
        (``K`` rows only for contacts whose variables are their wrench or force: the
        corner model's rows are written per corner)."""
        out = []
        row = 0
        for b in self.blocks:
            d = b.contact.dim
            r0 = b.start - self.nv
            K = None if b.corners else self._K[r0 : r0 + d]
            rows = slice(row, row + d)
            out.append((b, self.robot.frame_id(b.contact.frame), self._Jc[rows], self._dc[rows], K))
            row += d
        return out

    def _merged_contact_families(self):
        """The contact-frame rows of every :class:`ContactRows` family (friction, CoP, yaw)
        as one table for :func:`hqp.step_rows.rotate_contact_rows` (rows shifted to the
        family's place in C), and the other families with their rows."""
        tables, others = [], []
        for family, rows in zip(self.families, self._family_rows, strict=True):
            if isinstance(family, ContactRows):
                table = family.table()
                tables.append((table[0] + rows.start, *table[1:]))
            else:
                others.append((family, rows))
        if not tables:
            return None, others
        merged = tuple(
            np.concatenate([t[i] for t in tables]) for i in (0, 1, 2, 3, 6)
        )  # rows, cols, blocks, counts, torque
        Lf = np.vstack([t[4] for t in tables])
        Lt = np.vstack([t[5] for t in tables])
        rows, cols, blocks, counts, torque = merged
        return (rows, cols, blocks, counts, Lf, Lt, torque), others

    def _level_scales(self, count: int) -> list[float]:
        """Per task level, the factor of its weights: the priority weight in the weighted
        mode (``10^(-2 i)`` unless given), else 1."""
        o = self.options
        if o.mode != "weighted":
            return [1.0] * count
        pw = dict(o.priority_weights or {})
        return [
            pw.get(shape.priority, 10.0 ** (-2 * i)) for i, shape in enumerate(self._task_shapes)
        ]

    def _task_views(self, levels) -> list[tuple[int, int, float, np.ndarray, np.ndarray]]:
        """``(level, index, √(w·scale), A rows, b rows)`` of each task with objective rows:
        fixed views of ``A[:, :nv]`` and ``b`` (the force columns of task rows stay 0)."""
        out = []
        self._force_views = []
        row = 0
        for i, ((_, tasks), scale) in enumerate(zip(levels, self._scales, strict=True)):
            for j, task in enumerate(tasks):
                if task.is_bound:
                    continue
                rows = slice(row, row + task.dim)
                sw = np.sqrt(task.weight * scale)
                out.append((i, j, sw, self._A[rows, : self.nv], self._b[rows]))
                if task.on_forces:
                    self._force_views.append((i, j, sw, self._A[rows, self.nv :], self._b[rows]))
                row += task.dim
        self._task_end = row  # the regularization rows follow
        return out

    def _regularization_shapes(self) -> list[tuple[str, int]]:
        rows = {"gauss": self.nv, "tau": self.n, "tau_weighted": self.n, "qdd": self.nv}
        rows["force"] = self.nx - self.nv
        names = {
            "gauss": "gauss_energy",
            "tau": "torque",
            "tau_weighted": "torque_weighted",
            "qdd": "acceleration",
            "force": "contact_force",
        }
        kinds = REGULARIZATIONS[self.options.regularization]
        self._reg_rows = [rows[k] for k in kinds]
        return [(names[k], rows[k]) for k in kinds]

    def names(self) -> tuple[list[str], list[str]]:
        """``(lower, upper)`` names of the level-0 inequality rows at the last filled step."""
        return self._level0.names()

    # -- one step -----------------------------------------------------------------------------
    def fill(self, kin: Kinematics, terms: list[tuple[TaskTerm, ...]], t: float) -> Step:
        """This step's level 0 and objective rows at the state of ``kin``.

        Args:
            kin: Rigid-body quantities at the state.
            terms: Per task level of the stack (``self.shapes`` order), its evaluated tasks.
            t: Time (s).
        """
        rotations, corners = self._contacts(kin)
        self._dynamics(kin)
        step = StepData(
            kin, t, self.blocks, rotations, self._T, self._t0, self.scale, self._rotations, terms
        )
        level0 = self._level0
        C, lower, upper = level0.C, level0.lower, level0.upper
        if self._contact_table is not None:  # friction, CoP, yaw: one compiled call
            step_rows.rotate_contact_rows(C, *self._contact_table, self._rotations, self.scale)
        for family, rows in self._others:
            family.fill(step, C[rows], lower[rows], upper[rows])
        for level in self._soft_filled:
            level.fill(step)
        self._objectives(kin, terms, corners, rotations)
        pending = self._gauss_level if self._gauss_view is not None else -1
        return Step(
            self._E,
            self._e,
            level0.inequalities(),
            self._T,
            self._t0,
            self._A,
            self._b,
            self.offsets,
            tuple(level.inequalities() for level in self._soft),
            self.task_families,
            self.shapes,
            self._task_shapes,
            list(terms),
            self._Jc,
            self._dc,
            rotations,
            corners,
            pending,
            self.nv,
            functools.partial(self._fill_gauss, kin) if pending >= 0 else None,
            blocks=self.blocks,
            scale=self.scale,
        )

    def objectives_finite(self) -> bool:
        """Whether the tasks' objective rows of the last fill are finite — then so are the
        tasks' J, a_ref and J̇v they are made of (``√w J``, ``√w (a_ref − J̇v)`` with
        ``w > 0``); False also when a product overflowed (the caller checks the terms)."""
        return step_rows.finite_rows(self._A, self._b, self._task_end)

    def _contacts(self, kin: Kinematics):
        """Contact Jacobians, drifts and the rows of K (generalized force = Kᵀ y) into their
        views; each frame's rotation (also into the rotation stack)."""
        s = self.scale
        rotations, corners = [], []
        for i, (b, fid, Jc, dc, K) in enumerate(self._contact_views):
            c = b.contact
            Jc[:] = c.jacobian(kin)
            dc[:] = c.drift(kin)
            R = c.rotation(kin)
            rotations.append(R)
            self._rotations[i] = R
            if b.corners:
                J6 = kin.jacobian(fid)
                P = c.corners_world(kin)  # 4 × 3, world-aligned, relative to the frame origin
                r0 = b.start - self.nv
                for j in range(4):
                    # Corner point Jacobian: J_lin − [p]× J_ang.
                    self._K[r0 + 3 * j : r0 + 3 * j + 3] = s * (J6[:3] - skew(P[j]) @ J6[3:])
                corners.append(P)
            else:
                np.multiply(Jc, s, out=K)
                corners.append(None)
        return rotations, corners

    def _dynamics(self, kin: Kinematics) -> None:
        step_rows.dynamics_rows(
            kin.M, kin.h, self._K, self._Jc, self._dc, self._E, self._e, self._T, self._t0
        )

    def _objectives(self, kin: Kinematics, terms, corners, rotations) -> None:
        """Rows of the task levels, then of the regularization levels."""
        for i, j, sw, J, target in self._task_rows:
            term = terms[i][j]
            np.multiply(term.J, sw, out=J)
            np.subtract(term.a_ref, term.drift, out=target)
            target *= sw
        for i, j, sw, Y, target in self._force_views:
            force_task_columns(
                terms[i][j],
                sw,
                Y,
                target,
                blocks=self.blocks,
                corners=corners,
                rotations=rotations,
                nv=self.nv,
                scale=self.scale,
            )
        for kind, A, b in self._reg_views:
            if kind != "gauss":
                self._fill_regularization(kind, A, b)
        if self._gauss_view is None:
            self._fill_gauss(kin)

    def _fill_regularization(self, kind, A, b, L=None, qdd_passive=None) -> None:
        weighted = self.options.mode == "weighted"
        fill_regularization(
            kind,
            A,
            b,
            self.nv,
            L=L,
            qdd_passive=qdd_passive,
            T=self._T,
            t0=self._t0,
            tau_max=self.robot.effort_limit,
            scale=self.options.regularization_weight if weighted else 1.0,
        )

    def _fill_gauss(self, kin: Kinematics) -> None:
        """The Gauss level's rows (M factored, the passive motion): in ``fill`` in the
        weighted mode, else on demand (:attr:`Step.pending`)."""
        for kind, A, b in self._reg_views:
            if kind == "gauss":
                L, qdd_passive, ok = step_rows.passive_motion(kin.M, kin.h, self._Jc, self._dc)
                if not ok:
                    np.linalg.cholesky(kin.M)  # raises LinAlgError: M is not positive definite
                self._fill_regularization(kind, A, b, L, qdd_passive)
