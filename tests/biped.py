"""A small biped written as a URDF by the tests: a robot nobody tuned crosswbc for.

A pelvis, a torso on a waist joint, two 2-joint arms and two 6-joint legs (hip yaw, roll and
pitch, knee, ankle pitch and roll); about 23 kg, 1 m tall. Its feet's collision geometry is one of
the :data:`FEET` kinds. Every link has a box inertia; limits ±2 rad, 80 N·m.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

FOOT = (0.20, 0.10, 0.03)  # m: the foot's length, width and thickness
FOOT_DROP = 0.04  # m: the foot's centre below the ankle
LEG = 0.30  # m: thigh and shank lengths
HIP = 0.08  # m: the hips' half spacing
# Feet flat: ankle pitch = −(hip pitch + knee).
STAND = {
    **{f"{s}_hip_pitch": -0.3 for s in "lr"},
    **{f"{s}_knee": 0.6 for s in "lr"},
    **{f"{s}_ankle_pitch": -0.3 for s in "lr"},
    **{f"{s}_shoulder": 0.2 for s in "lr"},
    **{f"{s}_elbow": 0.5 for s in "lr"},
}


def _inertial(mass: float, size: tuple[float, float, float], z: float = 0.0) -> str:
    x, y, h = size
    ixx, iyy, izz = (mass * (a * a + b * b) / 12 for a, b in ((y, h), (x, h), (x, y)))
    return (
        f'<inertial><origin xyz="0 0 {z}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/>'
        "</inertial>"
    )


def _box(size: tuple[float, float, float], z: float = 0.0) -> str:
    return (
        f'<collision><origin xyz="0 0 {z}"/><geometry><box size="{size[0]} {size[1]} '
        f'{size[2]}"/></geometry></collision>'
    )


def _joint(name: str, parent: str, child: str, xyz: str, axis: str) -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="{axis}"/>'
        '<limit lower="-2" upper="2" effort="80" velocity="10"/></joint>'
    )


def foot_collision(kind: str) -> str:
    """The ``<collision>`` elements of a foot of this ``kind`` (foot frame at the ankle)."""
    length, width, thick = FOOT
    z = -FOOT_DROP
    if kind == "box":
        return _box(FOOT, z)
    if kind == "spheres":  # four 1 cm studs under the corners of the box's footprint
        r = 0.01
        return "".join(
            f'<collision><origin xyz="{x} {y} {z - 0.5 * thick + r}"/>'
            f'<geometry><sphere radius="{r}"/></geometry></collision>'
            for x in (-0.5 * length + r, 0.5 * length - r)
            for y in (-0.5 * width + r, 0.5 * width - r)
        )
    if kind == "cylinder":  # a disc under the ankle
        return (
            f'<collision><origin xyz="0 0 {z}"/><geometry><cylinder radius="{0.5 * width}" '
            f'length="{thick}"/></geometry></collision>'
        )
    if kind == "ball":  # a point foot: one sphere under the ankle
        r = 0.03
        return (
            f'<collision><origin xyz="0 0 {z - 0.5 * thick + r}"/>'
            f'<geometry><sphere radius="{r}"/></geometry></collision>'
        )
    if kind == "mesh":  # the box as an ASCII STL next to the URDF (MuJoCo reads binary only)
        return (
            f'<collision><origin xyz="0 0 {z}"/><geometry>'
            '<mesh filename="meshes/foot.stl" scale="1 1 1"/></geometry></collision>'
        )
    raise ValueError(kind)


FEET = ("box", "spheres", "cylinder", "mesh")  # flat feet; "ball" is a point foot


def write_box_stl(path: Path, size: tuple[float, float, float]) -> None:
    """An ASCII STL of a box centred at the origin."""
    hx, hy, hz = (0.5 * s for s in size)
    v = [(x, y, z) for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)]
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1)]
    faces += [(2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    lines = ["solid box"]
    for a, b, c in faces:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {v[i][0]} {v[i][1]} {v[i][2]}" for i in (a, b, c)]
        lines += ["endloop", "endfacet"]
    path.write_text("\n".join([*lines, "endsolid box", ""]))


def _flipped(xml: str) -> str:
    """The elements of a link, for the link's frame turned half a turn about x: each origin
    ``(x, y, z)`` becomes ``(x, −y, −z)`` with the element turned back."""

    def flip(match: re.Match[str]) -> str:
        x, y, z = (float(v) for v in match.group(1).split())
        return f'<origin xyz="{x} {-y} {-z}" rpy="{math.pi} 0 0"/>'

    return re.sub(r'<origin xyz="([^"]+)"/>', flip, xml)


def biped_urdf(feet: str = "box", *, sole_frames: bool = False, flipped: bool = False) -> str:
    """The biped's URDF text. ``sole_frames``: each foot also carries a fixed ``*_sole`` link
    on its sole's centre. ``flipped``: the feet's frames point down (z axis), as on iCub; the
    robot is the same."""
    links = [
        f'<link name="pelvis">{_inertial(6.0, (0.15, 0.25, 0.10))}{_box((0.15, 0.25, 0.10))}</link>',
        f'<link name="torso">{_inertial(5.0, (0.15, 0.25, 0.30), 0.15)}'
        f"{_box((0.15, 0.25, 0.30), 0.15)}</link>",
    ]
    joints = [_joint("waist", "pelvis", "torso", "0 0 0.05", "0 0 1")]
    for side, sign in (("l", 1), ("r", -1)):
        links += [
            f'<link name="{side}_upper_arm">{_inertial(0.6, (0.05, 0.05, 0.25), -0.12)}'
            f"{_box((0.05, 0.05, 0.25), -0.12)}</link>",
            f'<link name="{side}_forearm">{_inertial(0.4, (0.04, 0.04, 0.22), -0.11)}'
            f"{_box((0.04, 0.04, 0.22), -0.11)}</link>",
            f'<link name="{side}_hip_yaw_link">{_inertial(0.3, (0.05, 0.05, 0.05))}</link>',
            f'<link name="{side}_hip">{_inertial(0.5, (0.06, 0.06, 0.06))}</link>',
            f'<link name="{side}_thigh">{_inertial(2.0, (0.07, 0.07, LEG), -LEG / 2)}'
            f"{_box((0.07, 0.07, LEG - 0.04), -LEG / 2)}</link>",
            f'<link name="{side}_shank">{_inertial(1.5, (0.06, 0.06, LEG), -LEG / 2)}'
            f"{_box((0.06, 0.06, LEG - 0.04), -LEG / 2)}</link>",
            f'<link name="{side}_ankle">{_inertial(0.2, (0.04, 0.04, 0.04))}</link>',
            f'<link name="{side}_foot">'
            + (_flipped if flipped else str)(
                _inertial(0.6, FOOT, -FOOT_DROP) + foot_collision(feet)
            )
            + "</link>",
        ]
        joints += [
            _joint(
                f"{side}_shoulder", "torso", f"{side}_upper_arm", f"0 {sign * 0.16} 0.28", "0 1 0"
            ),
            _joint(f"{side}_elbow", f"{side}_upper_arm", f"{side}_forearm", "0 0 -0.25", "0 1 0"),
            _joint(
                f"{side}_hip_yaw",
                "pelvis",
                f"{side}_hip_yaw_link",
                f"0 {sign * HIP} -0.06",
                "0 0 1",
            ),
            _joint(f"{side}_hip_roll", f"{side}_hip_yaw_link", f"{side}_hip", "0 0 0", "1 0 0"),
            _joint(f"{side}_hip_pitch", f"{side}_hip", f"{side}_thigh", "0 0 0", "0 1 0"),
            _joint(f"{side}_knee", f"{side}_thigh", f"{side}_shank", f"0 0 {-LEG}", "0 1 0"),
            _joint(f"{side}_ankle_pitch", f"{side}_shank", f"{side}_ankle", f"0 0 {-LEG}", "0 1 0"),
            _joint(f"{side}_ankle_roll", f"{side}_ankle", f"{side}_foot", "0 0 0", "1 0 0").replace(
                '<origin xyz="0 0 0"/>', f'<origin xyz="0 0 0" rpy="{math.pi} 0 0"/>'
            )
            if flipped
            else _joint(f"{side}_ankle_roll", f"{side}_ankle", f"{side}_foot", "0 0 0", "1 0 0"),
        ]
        if sole_frames:
            links.append(f'<link name="{side}_sole"/>')
            joints.append(
                f'<joint name="{side}_sole_joint" type="fixed"><parent link="{side}_foot"/>'
                f'<child link="{side}_sole"/><origin xyz="0 0 {-FOOT_DROP - FOOT[2] / 2}"/></joint>'
            )
    return (
        '<?xml version="1.0"?>\n<robot name="biped">\n' + "\n".join(links + joints) + "\n</robot>\n"
    )


def write_biped(
    folder: Path, feet: str = "box", *, sole_frames: bool = False, flipped: bool = False
) -> Path:
    """Write the biped's URDF (and its foot mesh) into ``folder``; returns the URDF's path
    (named after the options)."""
    if feet == "mesh":
        (folder / "meshes").mkdir(exist_ok=True)
        write_box_stl(folder / "meshes" / "foot.stl", FOOT)
    name = f"biped_{feet}" + "_soles" * sole_frames + "_flipped" * flipped
    path = folder / f"{name}.urdf"
    path.write_text(biped_urdf(feet, sole_frames=sole_frames, flipped=flipped))
    return path
