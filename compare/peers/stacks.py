"""The benchmark's standard stack: one definition for ``crosswbc bench``, its peers and tests.

Every row of the benchmark's main table solves this problem (the TSID spec and PlaCo's tasks
are built from the same :class:`~scenarios.Stack`): the robot's two soles as surface contacts,
COM xy (priority 1, 1 cm forward of the start), right-hand position (2, 5 cm forward, right
and up), torso orientation (3, hold), whole-body posture toward ``"stand"`` (last), and
joint-limit handling. Gains are unsaturated PD laws (no ``vmax``/``amax``), so PlaCo's own PD
(``reference="native"``) and crosswbc's reference accelerations coincide. ``levels`` from 1 to
8 inserts, before the posture: left-hand position, right-hand orientation, head orientation,
COM height (the scaling sweep of the benchmark).
"""

from __future__ import annotations

from collections.abc import Callable

from scenarios import (
    ComTask,
    Gains,
    JointLimitsTask,
    OrientationTask,
    PositionTask,
    PostureTask,
    Robot,
    Stack,
    SurfaceContact,
    Target,
    Task,
)

# Hand, torso and head frames of the built-in robots.
FRAMES: dict[str, dict[str, str]] = {
    "g1": {
        "rhand": "right_rubber_hand",
        "lhand": "left_rubber_hand",
        "torso": "torso_link",
        "head": "head_link",
    },
    "talos": {
        "rhand": "gripper_right_base_link",
        "lhand": "gripper_left_base_link",
        "torso": "torso_2_link",
        "head": "head_2_link",
    },
}
FRAMES["talos_full"] = FRAMES["talos"]
SUPPORTS = ("double", "single", "free")

TASK_KP, POSTURE_KP = 25.0, 30.0  # s⁻²; damping 2√kp
COM_OFFSET = (0.01, 0.0)  # m, relative to the start
HAND_OFFSET = (0.05, -0.05, 0.05)  # m, relative to the start
LEFT_HAND_OFFSET = (0.05, 0.05, 0.05)  # m, relative to the start
JOINT_MARGIN, LOCK_OFFSET = 0.1, 0.05  # rad (JointLimitsTask)


def _pool(frames: dict[str, str]) -> list[Callable[[int], Task]]:
    """The motion tasks above the posture, in priority order (each made at priority p)."""
    g = Gains(kp=TASK_KP)
    return [
        lambda p: ComTask("com", axes="xy", priority=p, gains=g, target=Target(relative=COM_OFFSET)),
        lambda p: PositionTask(
            "right_hand", frame=frames["rhand"], priority=p, gains=g, target=Target(relative=HAND_OFFSET)
        ),
        lambda p: OrientationTask("torso", frame=frames["torso"], priority=p, gains=g),
        lambda p: PositionTask(
            "left_hand", frame=frames["lhand"], priority=p, gains=g, target=Target(relative=LEFT_HAND_OFFSET)
        ),
        lambda p: OrientationTask("right_hand_rot", frame=frames["rhand"], priority=p, gains=g),
        lambda p: OrientationTask("head", frame=frames["head"], priority=p, gains=g),
        lambda p: ComTask("com_z", axes="z", priority=p, gains=g),
    ]  # fmt: skip


def standard_tasks(robot: Robot, levels: int = 4) -> list[Task]:
    """Fresh tasks of the standard stack with ``levels`` priority levels (1..8), posture
    last, plus the joint-limit constraint (tasks anchor at their first evaluation)."""
    try:
        frames = FRAMES[robot.name]
    except KeyError:
        raise KeyError(f"no standard-stack frames for robot {robot.name!r}") from None
    pool = _pool(frames)
    if not 1 <= levels <= len(pool) + 1:
        raise ValueError(f"levels must be in 1..{len(pool) + 1}")
    tasks = [make(i + 1) for i, make in enumerate(pool[: levels - 1])]
    tasks.append(PostureTask("posture", priority=levels, pose="stand", gains=Gains(kp=POSTURE_KP)))
    tasks.append(JointLimitsTask(margin=JOINT_MARGIN, lock_offset=LOCK_OFFSET))
    return tasks


def contacts_for(robot: Robot, support: str) -> list[SurfaceContact]:
    """The soles in contact: ``"double"`` (both), ``"single"`` (the first), ``"free"``."""
    soles = list(robot.soles)
    chosen = {"double": soles, "single": soles[:1], "free": []}
    if support not in chosen:
        raise ValueError(f"support must be one of {SUPPORTS}, got {support!r}")
    return [SurfaceContact(s) for s in chosen[support]]


def standard_stack(robot: Robot, *, levels: int = 4, support: str = "double") -> Stack:
    """A fresh standard stack for ``robot`` (see the module docstring)."""
    return Stack(robot, standard_tasks(robot, levels), contacts_for(robot, support))
