"""PlaCo's ``DynamicsSolver`` driven as a crosswbc controller (a peer for benchmarks/comparisons).

PlaCo (Rhoban; C++ on pinocchio) solves one *weighted* QP per step over ``x = [q̈, f_1, f_2, …]``
with ``τ = M q̈ + h − Σ Jᵀ f`` substituted, the floating-base rows of τ held at zero, contacts
and limits as hard constraints and every task as a soft (weighted) least-squares term. This
module maps a :class:`scenarios.Stack` onto that problem.

Model
    The robot's URDF text (visual/collision elements stripped, so PlaCo loads it in a few ms)
    with the robot's rotor armature passed as PlaCo rotor inertia (gear ratio 1). PlaCo's
    ``M``, ``h``, frame Jacobians, ``J̇ v`` (LOCAL_WORLD_ALIGNED, classical) and CoM quantities
    then equal :class:`scenarios.Kinematics` to machine precision (``tests/test_peers_placo.py``
    checks it). Joint order, quaternion ``q[3:7]`` (x, y, z, w) and the base linear velocity in
    the base frame are pinocchio's in both: ``state.q``/``state.v`` are passed unchanged.

Contacts
    A :class:`SurfaceContact` is ``add_planar_contact`` (unilateral, CoP inside the
    ``length × width`` rectangle, friction pyramid with ``μ = contact.friction``) on a frame
    added to the URDF at the sole-rectangle centre in the sole plane: PlaCo's rectangle is
    centred on its contact frame and its moments are taken about that frame's origin. The
    contact's frame task is *hard* with zero gains: the sole frame's classical acceleration is
    zero. It differs from crosswbc's ``Js q̈ + J̇s v = 0`` at the contact frame origin by
    ``ω × (ω × r)`` (r = 3.5–8 cm on G1), zero for a sole at rest. PlaCo bounds neither the
    yaw moment about the sole normal (no torsional-friction limit: a sole may carry a moment
    with no normal force) nor a minimum normal force (``min_force`` is ignored, ``f_z ≥ 0``). A :class:`PointContact` is
    ``add_unilateral_point_contact`` (normal = world z).

Tasks (``reference=``)
    ``"a_ref"`` (default, used by ``crosswbc compare``): each step evaluates every task with
    crosswbc's :class:`Kinematics` and feeds its reference acceleration as PlaCo's feed-forward
    with ``kp = kd = 0`` (``ddtarget_world``, ``domega_world``, per-joint target accelerations),
    so PlaCo's task row is exactly ``J q̈ = a_ref − J̇ v``: the same commanded accelerations as
    ``analytic``/``hqp`` (saturated policies included).
    ``"native"`` (for benchmarks, PlaCo as its users run it): PlaCo's own PD on the goal — target
    ``x_des(t)``, velocity and acceleration feed-forward of the task's trajectory, ``kp`` and
    ``kd = gains.damping``; no crosswbc kinematics per step. ``vmax``/``amax`` saturations are
    not applied (PlaCo has none) and gaze tasks are not supported in this mode. Constant goals
    are read once when the PlaCo problem is (re)built (new task set or contacts); goals with a
    trajectory every step.
    Priority → weight: level ``i`` (0 = highest) of ``L`` weighs ``b ** (L − 1 − i)`` times
    ``task.weight``, ``b = min(weight_base, max_weight_ratio ** (1 / (L − 1)))``: 10³ per level
    up to 5 levels, then less, because PlaCo's QP fails (eiquadprog) once the weights span more
    than about 10¹⁵ (measured on G1: 10¹² solves every step at 5–8 levels, 10¹⁵ fails on 15–20 %
    of them). ``weights={priority or task name: w}`` overrides. PlaCo adds ``torque_cost ‖τ‖²`` (1e-3). The hierarchy is thus *approximate*: a
    lower level perturbs a higher one by about ``1/weight_base`` of their conflict.

Limits
    PlaCo's joint-position (a braking-distance velocity bound with ``qdd_safe``; PlaCo's
    default 1 rad/s² makes the QP infeasible in the first steps of a MuJoCo start, when the feet
    settle with ankle velocities of ~3 rad/s, so the default here is 100 rad/s²), velocity and
    torque limits are on. :class:`JointLimitsTask` specs are covered by these (their margins and
    lock offsets are not used). :class:`ObstacleTask`/:class:`EffortTask` have no PlaCo
    counterpart: ``strict=True`` raises, else they are ignored, listed in
    :attr:`PlacoController.ignored` and in every command's ``failure``.

Output
    τ in ``robot.joint_names`` order, q̈ (pinocchio convention), contact wrenches
    ``[force; torque]`` world-aligned at each contact frame origin, on the robot (from PlaCo's
    LOCAL wrench at the sole-centre frame), one :class:`LevelReport` per priority level:
    ``a_ref``, ``achieved``, residuals; ``rank``/``cond_J`` of the level's *own* stacked
    Jacobian (PlaCo has no prioritized Jacobian), ``cond_Lambda_inv`` NaN; with
    ``diagnostics=False`` rank −1 and NaN condition numbers (no SVD in timed loops). When the QP
    fails (PlaCo's ``QPError``), the last torque is held and ``failure`` says so.
"""

from __future__ import annotations

import re
import time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from scenarios import (
    Command,
    ComTask,
    CrossWBCError,
    GazeTask,
    JointLimitsTask,
    Kinematics,
    LevelReport,
    LevelStatus,
    OrientationTask,
    PointContact,
    PoseTask,
    PositionTask,
    PostureTask,
    Robot,
    Stack,
    State,
    SurfaceContact,
    Task,
)
from scenarios.enforcement import Enforcement, enforcement_of
from scenarios.limits import ContactLimits, JointBounds, SupportRegion, TorqueLimits

# The constraint types PlaCo's own limits stand for (its contacts' unilaterality, friction
# and CoP, its joint and torque limits) or that it leaves out by design (the support region,
# an hqp viability row): never reported as ignored; enforcement() says which hold.
PEER_LIMITS = (ContactLimits, TorqueLimits, JointBounds, JointLimitsTask, SupportRegion)

try:  # PlaCo is an optional peer: importing this module must not fail without it.
    import placo
except ImportError:  # pragma: no cover - exercised only where placo is missing
    placo = None

SOLE_SUFFIX = "_placo_sole"
REFERENCES = ("a_ref", "native")
_AXES = {"x": 0, "y": 1, "z": 2}


def placo_available() -> bool:
    """Whether ``import placo`` works in this interpreter."""
    return placo is not None


def _strip_geometry(urdf_text: str) -> str:
    text = re.sub(r"<visual\b.*?</visual>", "", urdf_text, flags=re.S)
    return re.sub(r"<collision\b.*?</collision>", "", text, flags=re.S)


def _sole_centre(contact: SurfaceContact) -> np.ndarray:
    sole = contact.sole
    if sole is None:
        raise CrossWBCError(f"contact {contact.frame} is not bound to a robot")
    return np.array([0.5 * (sole.x[0] + sole.x[1]), 0.5 * (sole.y[0] + sole.y[1]), sole.z])


def placo_urdf(robot: Robot, contacts: tuple[SurfaceContact, ...] = ()) -> str:
    """The robot's URDF text for PlaCo: geometry stripped, one fixed link per surface contact at
    the sole-rectangle centre in the sole plane, named ``<frame>_placo_sole``."""
    text = _strip_geometry(robot.urdf_text)
    links = set(re.findall(r"<link\s+name\s*=\s*\"([^\"]+)\"", text))
    extra = []
    for contact in contacts:
        if contact.frame not in links:
            raise CrossWBCError(
                f"PlaCo adapter: surface contact frame {contact.frame!r} must be a URDF link"
            )
        x, y, z = (float(c) for c in _sole_centre(contact))
        name = contact.frame + SOLE_SUFFIX
        extra.append(
            f'<link name="{name}"/><joint name="{name}_joint" type="fixed">'
            f'<parent link="{contact.frame}"/><child link="{name}"/>'
            f'<origin xyz="{x!r} {y!r} {z!r}" rpy="0 0 0"/></joint>'
        )
    head, sep, tail = text.rpartition("</robot>")
    if not sep:
        raise CrossWBCError(f"{robot.urdf_path}: no </robot> element")
    return head + "\n".join(extra) + sep + tail


@dataclass
class _Mapped:
    """One crosswbc task and its PlaCo counterpart(s)."""

    task: Task
    kind: str
    handles: tuple  # PlaCo tasks (pose: position and orientation)
    rows: list[int] = field(default_factory=list)  # ComTask and PositionTask axes
    joints: tuple[str, ...] = ()  # PostureTask joints
    sel: np.ndarray | None = None  # GazeTask: the two local rows kept


@dataclass
class _Built:
    signature: tuple
    wrapper: object  # the RobotWrapper the solver references (``solver.robot`` is a copy)
    solver: object
    contacts: list[tuple[object, object, np.ndarray]]  # (crosswbc contact, PlaCo contact, r)
    tasks: list[_Mapped]
    weights: dict[str, float]


class PlacoController:
    """PlaCo's dynamics solver behind crosswbc's controller interface.

    Args:
        robot: The robot twin (its URDF is loaded into PlaCo).
        weights: Soft-task weight overrides: ``{priority: w}`` for a whole level (times
            ``task.weight``) or ``{task name: w}`` for one task.
        dt: Control period (s), used by PlaCo's joint-position/velocity limits.
        reference: ``"a_ref"`` (crosswbc's reference accelerations) or ``"native"`` (PlaCo's
            own PD on the goals), see the module documentation.
        weight_base: Weight ratio between consecutive priority levels.
        max_weight_ratio: Largest ratio between the top and bottom level weights.
        torque_cost: PlaCo's ``‖τ‖²`` regularization weight.
        joint_limits, velocity_limits, torque_limits: PlaCo's limit inequalities.
        qdd_safe: Braking acceleration (rad/s²) of PlaCo's joint-limit constraint.
        diagnostics: Rank/condition numbers per level (an SVD per level and step).
        reports: Build the per-level reports (``False``: ``Command.levels`` is empty — for
            timing PlaCo itself, without crosswbc's bookkeeping).
        strict: Raise on tasks PlaCo cannot express; else ignore them (see :attr:`ignored`).
    """

    name = "placo"

    def __init__(
        self,
        robot: Robot,
        *,
        weights: Mapping[int | str, float] | None = None,
        dt: float = 0.002,
        reference: str = "a_ref",
        weight_base: float = 1e3,
        max_weight_ratio: float = 1e12,
        torque_cost: float = 1e-3,
        joint_limits: bool = True,
        velocity_limits: bool = True,
        torque_limits: bool = True,
        qdd_safe: float = 100.0,
        diagnostics: bool = True,
        reports: bool = True,
        strict: bool = False,
    ) -> None:
        if placo is None:
            raise CrossWBCError("PlaCo is not installed: pip install placo==0.10.2 (pin 3.8.0)")
        if reference not in REFERENCES:
            raise CrossWBCError(f"PlacoController: reference must be one of {REFERENCES}")
        if dt <= 0 or weight_base <= 0 or qdd_safe <= 0 or max_weight_ratio < 1:
            raise CrossWBCError(
                "PlacoController: dt, weight_base, qdd_safe must be > 0, max_weight_ratio >= 1"
            )
        self.robot = robot
        self.weights = dict(weights or {})
        self.dt = float(dt)
        self.reference = reference
        self.weight_base = float(weight_base)
        self.max_weight_ratio = float(max_weight_ratio)
        self.torque_cost = float(torque_cost)
        self.limits = (bool(joint_limits), bool(velocity_limits), bool(torque_limits))
        self.qdd_safe = float(qdd_safe)
        self.diagnostics = diagnostics
        self.reports = reports
        self.strict = strict
        self.kin = Kinematics(robot)
        self.ignored: tuple[str, ...] = ()
        self.last_timing: dict[str, float] = {}
        self._built: _Built | None = None
        self._wrappers: dict[tuple[str, ...], object] = {}
        self._last_tau: np.ndarray | None = None

    # -- problem construction ----------------------------------------------------------------
    def _wrapper(self, contacts: tuple[SurfaceContact, ...]):
        key = tuple(sorted(c.frame for c in contacts))
        wrapper = self._wrappers.get(key)
        if wrapper is None:
            text = placo_urdf(self.robot, contacts)
            wrapper = placo.RobotWrapper("", placo.Flags.ignore_collisions, text)
            if tuple(wrapper.joint_names()) != tuple(self.robot.joint_names):
                raise CrossWBCError("PlaCo orders the joints differently from pinocchio")
            for joint in self.robot.joint_names:
                wrapper.set_rotor_inertia(joint, float(self.robot.armature.get(joint, 0.0)))
                wrapper.set_gear_ratio(joint, 1.0)
            wrapper.compute_jacobian_time_variation = True
            self._wrappers[key] = wrapper
        return wrapper

    def level_weights(self, n_levels: int) -> list[float]:
        """Default weights of ``n_levels`` priority levels, highest first."""
        base = self.weight_base
        if n_levels > 1:
            base = min(base, self.max_weight_ratio ** (1.0 / (n_levels - 1)))
        return [base ** (n_levels - 1 - i) for i in range(n_levels)]

    def _weight(self, task: Task, index: int, defaults: list[float]) -> float:
        if task.name in self.weights:
            return float(self.weights[task.name])
        level = self.weights.get(task.priority)
        return (float(level) if level is not None else defaults[index]) * task.weight

    def _unsupported(self, task: Task, ignored: list[str], why: str) -> None:
        if self.strict:
            raise CrossWBCError(
                f"PlaCo adapter: {task.name!r} ({type(task).__name__}) {why} "
                "(pass strict=False to ignore it)"
            )
        ignored.append(task.name)

    def _build(self, stack: Stack, state: State, signature: tuple) -> _Built:
        surfaces = tuple(c for c in stack.contacts if isinstance(c, SurfaceContact))
        wrapper = self._wrapper(surfaces)
        solver = placo.DynamicsSolver(wrapper)
        solver.dt = self.dt
        solver.torque_cost = self.torque_cost
        solver.enable_joint_limits(self.limits[0])
        solver.enable_velocity_limits(self.limits[1])
        solver.enable_torque_limits(self.limits[2])
        for joint in self.robot.joint_names:
            solver.set_qdd_safe(joint, self.qdd_safe)

        contacts = []
        for contact in stack.contacts:
            if isinstance(contact, SurfaceContact):
                frame_task = solver.add_frame_task(contact.frame + SOLE_SUFFIX, np.eye(4))
                frame_task.configure(f"contact:{contact.frame}", "hard", 1.0, 1.0)
                for sub in (frame_task.position(), frame_task.orientation()):
                    sub.kp, sub.kd = 0.0, 0.0
                pc = solver.add_planar_contact(frame_task)
                sole = contact.sole
                assert sole is not None
                pc.length = float(sole.x[1] - sole.x[0])
                pc.width = float(sole.y[1] - sole.y[0])
                offset = _sole_centre(contact)
            elif isinstance(contact, PointContact):
                pos = solver.add_position_task(contact.frame, np.zeros(3))
                pos.configure(f"contact:{contact.frame}", "hard", 1.0)
                pos.kp, pos.kd = 0.0, 0.0
                pc = solver.add_unilateral_point_contact(pos)
                offset = np.zeros(3)
            else:
                raise CrossWBCError(f"PlaCo adapter: unsupported contact {type(contact).__name__}")
            pc.mu = float(contact.friction)
            contacts.append((contact, pc, offset))

        native = self.reference == "native"
        if native:  # goals need their anchors (relative targets) before the first step
            self.kin.update(state.q, state.v)
            for _, tasks in stack.levels:  # motion tasks (constraints have no goal)
                for task in tasks:
                    if not task.started:
                        task.start(self.kin)

        mapped: list[_Mapped] = []
        ignored: list[str] = []
        weights: dict[str, float] = {}
        defaults = self.level_weights(len(stack.levels))
        for index, (_, tasks) in enumerate(stack.levels):
            for task in tasks:
                if task.is_bound:
                    self._unsupported(task, ignored, "is a bound (an inequality task)")
                    continue
                if task.on_forces:
                    self._unsupported(task, ignored, "is a force task (not mapped to PlaCo)")
                    continue
                if native and isinstance(task, GazeTask):
                    self._unsupported(task, ignored, "is not supported with reference='native'")
                    continue
                w = self._weight(task, index, defaults)
                m = self._map_task(solver, task, w)
                if m is None:
                    self._unsupported(task, ignored, "has no PlaCo counterpart")
                    continue
                for h in m.handles:
                    if native:
                        h.kp, h.kd = float(task.gains.kp), float(task.gains.damping)
                    else:
                        h.kp, h.kd = 0.0, 0.0
                weights[task.name] = w
                mapped.append(m)
                if native:  # constant goals are set once; trajectories every step
                    self._feed_native(m, state.t, force=True)
        for task in stack.constraints:
            if type(task) not in PEER_LIMITS:  # the limits: PlaCo's own (see enforcement)
                self._unsupported(task, ignored, "has no PlaCo counterpart")
        self.ignored = tuple(ignored)
        return _Built(signature, wrapper, solver, contacts, mapped, weights)

    @staticmethod
    def _map_task(solver, task: Task, weight: float) -> _Mapped | None:
        name = task.name
        if isinstance(task, ComTask):
            h = solver.add_com_task(np.zeros(3))
            h.configure(name, "soft", weight)
            if task.axes != "xyz":
                h.mask.set_axises(task.axes)
            return _Mapped(task, "com", (h,), rows=[_AXES[a] for a in task.axes])
        if isinstance(task, PositionTask):
            h = solver.add_position_task(task.frame, np.zeros(3))
            h.configure(name, "soft", weight)
            if task.axes != "xyz":
                h.mask.set_axises(task.axes)
            return _Mapped(task, "position", (h,), rows=[_AXES[a] for a in task.axes])
        if isinstance(task, OrientationTask):
            h = solver.add_orientation_task(task.frame, np.eye(3))
            h.configure(name, "soft", weight)
            return _Mapped(task, "orientation", (h,))
        if isinstance(task, PoseTask):
            frame_task = solver.add_frame_task(task.frame, np.eye(4))
            frame_task.configure(name, "soft", weight, weight)
            return _Mapped(task, "pose", (frame_task.position(), frame_task.orientation()))
        if isinstance(task, GazeTask):
            # PlaCo's orientation task masked to the two local axes normal to the sight axis;
            # its "local" mask uses R_world_frame, set to the current rotation every step.
            h = solver.add_orientation_task(task.frame, np.eye(3))
            h.configure(name, "soft", weight)
            keep = [a for a in "xyz" if a != task.axis]
            h.mask.set_axises("".join(keep), "local")
            sel = np.zeros((2, 3))
            sel[0, _AXES[keep[0]]] = sel[1, _AXES[keep[1]]] = 1.0
            return _Mapped(task, "gaze", (h,), sel=sel)
        if isinstance(task, PostureTask):
            h = solver.add_joints_task()
            h.configure(name, "soft", weight)
            joints = task.joint_names
            for joint in joints:
                h.set_joint(joint, 0.0, 0.0, 0.0)
            return _Mapped(task, "posture", (h,), joints=joints)
        return None

    # -- feeding references ------------------------------------------------------------------
    @staticmethod
    def _feed_a_ref(m: _Mapped, a: np.ndarray, kin: Kinematics) -> None:
        h = m.handles[0]
        if m.kind in ("com", "position"):
            full = np.zeros(3)
            full[m.rows] = a
            h.ddtarget_world = full
        elif m.kind == "orientation":
            h.domega_world = a
        elif m.kind == "pose":
            h.ddtarget_world = a[:3]
            m.handles[1].domega_world = a[3:]
        elif m.kind == "gaze":
            R = kin.placement(m.task.frame_id).rotation
            h.R_world_frame = R
            h.domega_world = R @ (m.sel.T @ a)
        elif m.kind == "posture":
            q = kin.q[7 + m.task.joint_indices]
            for joint, qi, ai in zip(m.joints, q, a, strict=True):
                h.set_joint(joint, float(qi), 0.0, float(ai))

    @staticmethod
    def _set_posture(m: _Mapped, t: float) -> None:
        x, v, a = m.task.goal(t)
        h = m.handles[0]
        for joint, xi, vi, ai in zip(m.joints, x, v, a, strict=True):
            h.set_joint(joint, float(xi), float(vi), float(ai))

    def _feed_native(self, m: _Mapped, t: float, force: bool = False) -> None:
        if m.task.trajectory is None and not force:
            return
        if m.kind == "posture":
            self._set_posture(m, t)
            return
        x, v, a = m.task.goal(t)
        h = m.handles[0]
        if m.kind in ("com", "position"):
            full = np.zeros((3, 3))
            full[:, m.rows] = (x, v, a)
            h.target_world, h.dtarget_world, h.ddtarget_world = full
        elif m.kind == "orientation":
            h.R_world_frame, h.omega_world, h.domega_world = x, v, a
        elif m.kind == "pose":
            h.target_world, h.dtarget_world, h.ddtarget_world = x[0], v[:3], a[:3]
            o = m.handles[1]
            o.R_world_frame, o.omega_world, o.domega_world = x[1], v[3:], a[3:]

    # -- one control step --------------------------------------------------------------------
    def enforcement(self, stack: Stack) -> Enforcement:
        """Which of the stack's constraint items PlaCo's own limits cover: the contacts'
        unilaterality, friction and CoP (not their yaw moment), and the joint and torque
        limits this adapter switches on; it has no obstacle or self-collision rows."""
        joint_pos, joint_vel, torque = self.limits
        off = "switched off in the adapter"
        covered = {
            ContactLimits: (True, ""),
            SupportRegion: (False, "PlaCo has no support-region rows"),
            TorqueLimits: (torque, f"{off} (torque_limits=False)"),
            JointBounds: (joint_pos or joint_vel, f"{off} (joint_limits=velocity_limits=False)"),
            JointLimitsTask: (joint_pos, f"{off} (joint_limits=False)"),
        }
        enforced = tuple(k for k, (on, _) in covered.items() if on)
        declined = {k: why for k, (on, why) in covered.items() if not on}
        return enforcement_of(stack.constraints, enforced, declined, controller="PlaCo")

    def compute(self, state: State, stack: Stack) -> Command:
        """τ, q̈ and contact wrenches for ``state`` (pinocchio convention) and ``stack``."""
        t0 = time.perf_counter()
        signature = (
            tuple(id(t) for t in stack.tasks),
            tuple((type(c).__name__, c.frame, c.friction) for c in stack.contacts),
        )
        built = self._built
        if built is None or built.signature != signature:
            built = self._built = self._build(stack, state, signature)
        native = self.reference == "native"
        rows: dict[str, tuple] = {}
        if native:
            for m in built.tasks:
                self._feed_native(m, state.t)
        else:
            kin = self.kin
            kin.update(state.q, state.v)
            for m in built.tasks:
                term = m.task.evaluate(kin, state.t)
                rows[m.task.name] = (term.J, term.drift, term.a_ref)
                self._feed_a_ref(m, term.a_ref, kin)
        t1 = time.perf_counter()

        wrapper = built.wrapper
        wrapper.state.q = state.q
        wrapper.state.qd = state.v
        wrapper.update_kinematics()
        result = built.solver.solve(False)
        t2 = time.perf_counter()

        failure = f"PlaCo ignores {', '.join(self.ignored)}" if self.ignored else None
        if not result.success:
            return self._failed(stack, built, t0, t1, t2, failure)
        qdd = np.array(result.qdd)
        tau = np.array(result.tau[6:])
        self._last_tau = tau
        wrenches = {
            contact.frame: self._wrench(contact, pc, offset, wrapper)
            for contact, pc, offset in built.contacts
        }
        levels = self._levels(stack, built, rows, qdd, t2 - t1) if self.reports else []
        t3 = time.perf_counter()
        self.last_timing = {"tasks": t1 - t0, "placo": t2 - t1, "report": t3 - t2}
        return Command(
            tau=tau,
            qdd=qdd,
            contact_wrenches=wrenches,
            levels=levels,
            failure=failure,
            solve_time=t3 - t0,
        )

    def _wrench(self, contact, pc, offset: np.ndarray, wrapper) -> np.ndarray:
        """PlaCo's wrench (LOCAL at the sole-centre frame; point contacts: world force) as
        ``[f; τ]`` world-aligned at the contact frame origin, on the robot."""
        w = np.asarray(pc.wrench, float)
        if isinstance(contact, PointContact):
            return np.concatenate([w[:3], np.zeros(3)])
        R = wrapper.get_T_world_frame(contact.frame)[:3, :3]
        out = np.empty(6)
        f = out[:3] = R @ w[:3]
        r = R @ offset  # sole centre relative to the frame origin, world-aligned
        out[3:] = R @ w[3:]
        out[3] += r[1] * f[2] - r[2] * f[1]
        out[4] += r[2] * f[0] - r[0] * f[2]
        out[5] += r[0] * f[1] - r[1] * f[0]
        return out

    @staticmethod
    def _native_rows(m: _Mapped, qdd: np.ndarray):
        """(J, a_ref, achieved) of a task from PlaCo's own task data (its row order)."""
        J_parts, a_parts, ach_parts = [], [], []
        for h in m.handles:
            A = np.asarray(h.A)
            b = np.asarray(h.b).ravel()
            if m.kind == "posture":
                a_ref = b  # no drift: b is the desired joint acceleration
            else:
                ff = np.asarray(h.domega_world if hasattr(h, "domega_world") else h.ddtarget_world)
                ff = ff[m.rows] if m.kind == "com" else ff
                a_ref = (
                    h.kp * np.asarray(h.error).ravel()
                    + h.kd * np.asarray(h.derror).ravel()
                    + ff[: len(b)]
                )
            J_parts.append(A)
            a_parts.append(a_ref)
            ach_parts.append(a_ref + A @ qdd - b)
        return np.vstack(J_parts), np.concatenate(a_parts), np.concatenate(ach_parts)

    def _levels(self, stack, built, rows, qdd, solve_time) -> list[LevelReport]:
        by_name = {m.task.name: m for m in built.tasks}
        reports = []
        for priority, tasks in stack.levels:
            names = tuple(t.name for t in tasks if t.name in by_name)
            if not names:
                continue
            Js, a_refs, achieved, residuals = [], [], [], {}
            for name in names:
                if rows:
                    J, drift, a_ref = rows[name]
                    ach = J @ qdd + drift
                else:
                    J, a_ref, ach = self._native_rows(by_name[name], qdd)
                Js.append(J)
                a_refs.append(a_ref)
                achieved.append(ach)
                residuals[name] = float(np.linalg.norm(ach - a_ref))
            if self.diagnostics:
                J = np.vstack(Js)
                sv = np.linalg.svd(J, compute_uv=False)
                thr = max(J.shape) * np.finfo(float).eps * (sv[0] if sv.size else 0.0)
                rank = int(np.sum(sv > thr))
                cond = float(sv[0] / sv[rank - 1]) if rank else float("inf")
            else:
                sv, thr, rank, cond = np.zeros(0), 0.0, -1, float("nan")
            weights = ", ".join(f"{n}={built.weights[n]:.3g}" for n in names)
            reports.append(
                LevelReport(
                    priority=priority,
                    tasks=names,
                    a_ref=np.concatenate(a_refs),
                    achieved=np.concatenate(achieved),
                    rank=rank,
                    cond_J=cond,
                    cond_Lambda_inv=float("nan"),
                    feasible=True,
                    status=LevelStatus.SOLVED,
                    solver="placo",
                    solve_time=solve_time,
                    residuals=residuals,
                    singular_values=sv,
                    rank_threshold=thr,
                    note=f"PlaCo weighted QP ({self.reference}; soft weights {weights}); "
                    "rank/cond of the level's own Jacobian, not a prioritized one",
                )
            )
        return reports

    def _failed(self, stack, built, t0, t1, t2, failure) -> Command:
        """PlaCo raised a QP error (infeasible hard constraints): hold the last torque."""
        tau = self._last_tau.copy() if self._last_tau is not None else np.zeros(self.robot.n)
        names = {m.task.name for m in built.tasks}
        levels = [
            LevelReport(
                priority=p,
                tasks=tuple(t.name for t in tasks if t.name in names),
                a_ref=np.zeros(0),
                achieved=np.zeros(0),
                rank=-1,
                cond_J=float("nan"),
                cond_Lambda_inv=float("nan"),
                feasible=False,
                status=LevelStatus.FAILED,
                solver="",
                solve_time=t2 - t1,
                note="PlaCo QP failed",
            )
            for p, tasks in stack.levels
            if any(t.name in names for t in tasks)
        ]
        t3 = time.perf_counter()
        self.last_timing = {"tasks": t1 - t0, "placo": t2 - t1, "report": t3 - t2}
        why = "PlaCo QP failed (infeasible hard constraints); holding the last torque"
        return Command(
            tau=tau,
            qdd=np.full(self.robot.nv, np.nan),
            contact_wrenches={},
            levels=levels,
            failure=why if failure is None else f"{why}; {failure}",
            solve_time=t3 - t0,
        )


__all__ = ["REFERENCES", "SOLE_SUFFIX", "PlacoController", "placo_available", "placo_urdf"]
