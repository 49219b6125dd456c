"""Built-in robot descriptions: which URDF, rotor armatures, soles and poses.

G1 armatures are Unitree's published rotor inertias reflected through the gear ratio (kg·m²),
as used by public G1 MuJoCo models; the URDF has none. Talos has no published values here, so
its armature is zero. Soles are rectangles in the contact frame's x-y plane at height ``z``
(m, in that frame); G1's span the four 5 mm collision spheres of each ``*_ankle_roll_link``
(what :mod:`scenarios.feet` finds from them too); Talos's are set by hand in its sole frames
(its foot meshes give x [-0.106, 0.095], y [-0.060, 0.059]) and get corner spheres in MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .feet import Sole


@dataclass(frozen=True)
class RobotSpec:
    """What crosswbc knows of a robot beyond its URDF (see docs/scenarios.md, "Robots")."""

    name: str
    urdf: str  # relative to example-robot-data's robots folder (the base is its root link)
    soles: tuple[Sole, ...]
    armature: tuple[tuple[str, float], ...] = ()  # (joint-name substring, kg m^2), first match
    poses: dict[str, dict[str, float]] = field(default_factory=dict)
    srdf: str | None = None  # SRDF with group_states (Talos: half_sitting)
    srdf_stand: str | None = None  # group_state used as "stand"


# Feet flat: ankle pitch = −(hip pitch + knee), so all four sole spheres touch the floor.
_G1_LEGS = {
    "left_hip_pitch_joint": -0.312,
    "left_knee_joint": 0.669,
    "left_ankle_pitch_joint": -0.357,
    "right_hip_pitch_joint": -0.312,
    "right_knee_joint": 0.669,
    "right_ankle_pitch_joint": -0.357,
}
_G1_ARMS = {
    "left_shoulder_pitch_joint": 0.2,
    "left_shoulder_roll_joint": 0.25,
    "left_elbow_joint": 0.9,
    "right_shoulder_pitch_joint": 0.2,
    "right_shoulder_roll_joint": -0.25,
    "right_elbow_joint": 0.9,
}
_G1_CROUCH = {
    "left_hip_pitch_joint": -0.75,
    "left_knee_joint": 1.5,
    "left_ankle_pitch_joint": -0.75,
    "right_hip_pitch_joint": -0.75,
    "right_knee_joint": 1.5,
    "right_ankle_pitch_joint": -0.75,
}

G1 = RobotSpec(
    name="g1",
    urdf="g1_description/urdf/g1_29dof_rev_1_0.urdf",
    soles=(
        Sole("left_ankle_roll_link", (-0.05, 0.12), (-0.025, 0.025), -0.035),
        Sole("right_ankle_roll_link", (-0.05, 0.12), (-0.025, 0.025), -0.035),
    ),
    armature=(
        ("hip_roll", 0.025102),
        ("knee", 0.025102),
        ("hip_pitch", 0.010178),
        ("hip_yaw", 0.010178),
        ("waist_yaw", 0.010178),
        ("ankle", 0.007219),
        ("waist_roll", 0.007219),
        ("waist_pitch", 0.007219),
        ("wrist_pitch", 0.00425),
        ("wrist_yaw", 0.00425),
        ("shoulder", 0.003610),
        ("elbow", 0.003610),
        ("wrist_roll", 0.003610),
    ),
    poses={
        "stand": {**_G1_LEGS, **_G1_ARMS},
        "crouch": {**_G1_CROUCH, **_G1_ARMS},
    },
)

_TALOS_SOLES = (
    Sole("left_sole_link", (-0.10, 0.10), (-0.065, 0.065), 0.0),
    Sole("right_sole_link", (-0.10, 0.10), (-0.065, 0.065), 0.0),
)
_TALOS_CROUCH = {
    "leg_left_3_joint": -0.8,
    "leg_left_4_joint": 1.6,
    "leg_left_5_joint": -0.8,
    "leg_right_3_joint": -0.8,
    "leg_right_4_joint": 1.6,
    "leg_right_5_joint": -0.8,
}

TALOS = RobotSpec(
    name="talos",
    urdf="talos_data/robots/talos_reduced.urdf",
    soles=_TALOS_SOLES,
    poses={"crouch": _TALOS_CROUCH},
    srdf="talos_data/srdf/talos.srdf",
    srdf_stand="half_sitting",
)

TALOS_FULL = RobotSpec(
    name="talos_full",
    urdf="talos_data/robots/talos_full_v2.urdf",
    soles=_TALOS_SOLES,
    poses={"crouch": _TALOS_CROUCH},
    srdf="talos_data/srdf/talos.srdf",
    srdf_stand="half_sitting",
)

BUILTIN: dict[str, RobotSpec] = {s.name: s for s in (G1, TALOS, TALOS_FULL)}
