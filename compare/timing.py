"""The pieces every timing table of the benchmark is built from: the standard states, the
controllers by label (with the pinocchio floor), the constraint families a controller
enforces, and the :class:`Row` a series of per-step times makes.

:mod:`compare.bench` (the tables), :mod:`compare.backend_bench` (the backends table) and
:mod:`compare.yardstick` (PlaCo's standard step, timed inside a run) time steps with them;
this module imports none of those.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from scenarios import FrameTask, JointLimitsTask, Robot, Stack, State
from scenarios.limits import ContactLimits, JointBounds, TorqueLimits

# Constraint families of the standard problem: rigid sole contacts, friction pyramids, centre
# of pressure in the sole, yaw moment in the sole's wrench cone, unilateral normal forces,
# torque limits, joint position and joint velocity limits.
FAMILIES = (
    "contacts",
    "friction",
    "cop",
    "yaw",
    "unilateral",
    "torque",
    "joint_pos",
    "joint_vel",
)


@dataclass
class Row:
    """One benchmark row (µs per control step; ``first_call_ms``: the controller's first
    call, compilation included, not in the statistics)."""

    robot: str
    stack: str
    support: str
    levels: int
    controller: str
    solver: str
    median_us: float
    p90_us: float
    p99_us: float
    max_us: float
    steps: int
    table: str = "main"
    first_call_ms: float = float("nan")
    hierarchy: str = "-"
    families: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    # The backends table (compare.backend_bench): τ against the default backend's, relative.
    tau_rel_max: float = float("nan")
    tau_steps_over: int = 0
    tau_steps_explained: int = 0  # of those, how many the default's level reports explain
    tau_steps_own: int = 0  # ... and how many only the backend's own reports explain


def missing_families(families: set[str]) -> list[str]:
    """The families of :data:`FAMILIES` not in ``families``, in that order."""
    return [f for f in FAMILIES if f not in families]


# The bench's family labels of each constraint type a controller may enforce.
_LABELS: dict[type, Callable[[Any], set[str]]] = {
    ContactLimits: lambda c: {
        k
        for k, on in (
            ("friction", c.friction),
            ("cop", c.cop),
            ("yaw", c.torsion),
            ("unilateral", c.unilateral),
        )
        if on
    },
    TorqueLimits: lambda c: {"torque"},
    JointBounds: lambda c: {
        k for k, on in (("joint_pos", c.position), ("joint_vel", c.velocity)) if on
    },
    JointLimitsTask: lambda c: {"joint_pos"},
}


def families_of(controller, stack: Stack) -> tuple[str, set[str]]:
    """(hierarchy, constraint families) a controller instance enforces on ``stack``: a peer's
    own limits, or the families of the stack's items our controllers say they enforce
    (``enforcement(stack)``)."""
    from hqp import HQPController

    from .peers.placo_adapter import PlacoController

    if isinstance(controller, Floor):
        return "-", set()
    if isinstance(controller, PlacoController):
        # Planar contacts: unilateral, CoP in the rectangle, friction pyramid; no yaw bound.
        joint_pos, joint_vel, torque = controller.limits
        on = {"joint_pos": joint_pos, "joint_vel": joint_vel, "torque": torque}
        return "weighted", {"contacts", "friction", "cop", "unilateral"} | {
            k for k, v in on.items() if v
        }
    enforced = set(controller.enforcement(stack).enforced)
    families = {"contacts"}  # both laws hold their contacts as equalities
    for item in stack.constraints:
        labels = _LABELS.get(type(item))
        if labels is not None and item.name in enforced:
            families |= labels(item)
    hierarchy = controller.options.mode if isinstance(controller, HQPController) else "strict"
    return hierarchy, families


def state_sequence(robot: Robot, steps: int, dt: float = 0.002, seed: int = 0) -> list[State]:
    """Joints oscillating (±0.05 rad, 0.3–1 Hz) about the standing pose; exact velocities."""
    rng = np.random.default_rng(seed)
    q0 = robot.standing_configuration("stand")
    amp = 0.05 * rng.uniform(0.5, 1.0, robot.n)
    freq = rng.uniform(0.3, 1.0, robot.n)
    phase = rng.uniform(0, 2 * np.pi, robot.n)
    out = []
    for k in range(steps):
        t = k * dt
        w = 2 * np.pi * freq
        q = q0.copy()
        q[7:] = np.clip(q0[7:] + amp * np.sin(w * t + phase), robot.q_min, robot.q_max)
        v = np.zeros(robot.nv)
        v[6:] = amp * w * np.cos(w * t + phase)
        out.append(State(q, v, t))
    return out


class Floor:
    """What any controller pays at least: crba, nonLinearEffects and the frame Jacobians of
    the stack's tasks and contacts (pinocchio)."""

    def __init__(self, robot: Robot) -> None:
        self.model = robot.pin_model
        self.data = self.model.createData()
        self.robot = robot

    def compute(self, state: State, stack: Stack) -> None:
        """The dynamics and kinematics update alone (the floor row: no task, no solve)."""
        model, data = self.model, self.data
        pin.crba(model, data, state.q)
        pin.nonLinearEffects(model, data, state.q, state.v)
        pin.computeJointJacobians(model, data, state.q)
        pin.updateFramePlacements(model, data)
        for fid in self._frames(stack):
            pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)

    def _frames(self, stack: Stack) -> list[int]:
        fids = [self.robot.frame_id(c.frame) for c in stack.contacts]
        fids += [t.frame_id for t in stack.tasks if isinstance(t, FrameTask)]
        return fids


def controller_factories(robot: Robot, names: Sequence[str], dt: float) -> dict[str, Callable]:
    """``{label: factory}`` for the requested controller names (``hqp`` expands to every
    installed backend)."""
    out: dict[str, Callable] = {}
    for name in names:
        if name == "analytic":
            from analytic import NullSpaceController

            out["analytic"] = lambda: NullSpaceController(robot, diagnostics=False)
        elif name == "hqp":
            from hqp import HQPController, HQPOptions, available_solvers

            for solver in available_solvers():
                out[f"hqp/{solver}"] = lambda s=solver: HQPController(
                    robot, solver=s, options=HQPOptions(dt=dt, diagnostics=False)
                )
        elif name.startswith("hqp/"):
            from hqp import HQPController, HQPOptions

            solver = name.split("/", 1)[1]
            out[name] = lambda s=solver: HQPController(
                robot, solver=s, options=HQPOptions(dt=dt, diagnostics=False)
            )
        elif name == "placo":
            from .peers.placo_adapter import PlacoController, placo_available

            if placo_available():
                out["placo"] = lambda: PlacoController(
                    robot, dt=dt, reference="native", reports=False, diagnostics=False
                )
        elif name == "floor":
            out["floor"] = lambda: Floor(robot)
    return out


def timing_row(
    key: tuple, us: np.ndarray, families: set[str], *, solves: bool = True, **fields
) -> Row:
    """The :class:`Row` of per-step times ``us`` (µs): ``key`` = (robot, stack, support,
    levels, controller, solver); the families it enforces and those it leaves out
    (none for a row that solves nothing: ``solves=False``); ``fields``: the other
    :class:`Row` fields."""
    return Row(
        *key,
        float(np.median(us)),
        float(np.percentile(us, 90)),
        float(np.percentile(us, 99)),
        float(us.max()),
        len(us),
        families=[f for f in FAMILIES if f in families],
        missing=missing_families(families) if solves else [],
        **fields,
    )
