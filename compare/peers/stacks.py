"""The standard benchmark stack of ``crosswbc bench``, shared by the peer adapters and their tests.

Two surface contacts (the robot's soles), COG xy (priority 1), right-hand position (2), torso
orientation (3), whole-body posture toward ``"stand"`` (4). Gains are unsaturated PD laws
(no ``vmax``/``amax``), so PlaCo's own PD (``reference="native"``) and crosswbc's reference
accelerations coincide.
"""

from __future__ import annotations

from scenarios import (
    ComTask,
    Gains,
    OrientationTask,
    PositionTask,
    PostureTask,
    Robot,
    Stack,
    SurfaceContact,
    Target,
)

# Right hand and torso frames of the built-in robots.
FRAMES: dict[str, tuple[str, str]] = {
    "g1": ("right_rubber_hand", "torso_link"),
    "talos": ("gripper_right_base_link", "torso_2_link"),
    "talos_full": ("gripper_right_base_link", "torso_2_link"),
}

COM_KP, HAND_KP, TORSO_KP, POSTURE_KP = 25.0, 25.0, 25.0, 30.0
COM_OFFSET = (0.01, 0.0)  # m, relative to the start
HAND_OFFSET = (0.05, -0.05, 0.05)  # m, relative to the start


def standard_stack(
    robot: Robot,
    *,
    com_offset: tuple[float, float] = COM_OFFSET,
    hand_offset: tuple[float, float, float] = HAND_OFFSET,
) -> Stack:
    """A fresh standard stack for ``robot`` (tasks anchor at their first evaluation)."""
    try:
        hand, torso = FRAMES[robot.name]
    except KeyError:
        raise KeyError(f"no standard-stack frames for robot {robot.name!r}") from None
    tasks = [
        ComTask(
            "com", axes="xy", priority=1, gains=Gains(kp=COM_KP), target=Target(relative=com_offset)
        ),
        PositionTask(
            "right_hand",
            frame=hand,
            priority=2,
            gains=Gains(kp=HAND_KP),
            target=Target(relative=hand_offset),
        ),
        OrientationTask("torso", frame=torso, priority=3, gains=Gains(kp=TORSO_KP)),
        PostureTask("posture", priority=4, pose="stand", gains=Gains(kp=POSTURE_KP)),
    ]
    return Stack(robot, tasks, [SurfaceContact(frame) for frame in robot.soles])
