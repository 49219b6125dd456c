"""The collision geometry of a URDF's links, as points with radii.

Each ``<collision>`` shape of a link becomes points in the link frame (m): a sphere its centre
with its radius; a box its 8 corners, a cylinder 32 points on each of its two rims, a mesh its
(scaled) vertices, all with radius 0; a capsule the two centres of its end spheres. The lowest
point of a set along a unit direction ``n`` is ``min(p·n − r)``: exact for spheres, capsules,
boxes and meshes, within ``r (1 − cos(π/32))`` (0.5 % of the radius) for a cylinder.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Collection, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import CrossWBCError, RobotFilesNotFound
from .meshes import read_mesh

RIM_POINTS = 32  # points per cylinder rim


@dataclass(frozen=True)
class PointSet:
    """Points (k×3, m) with radii (k, m, 0 for a vertex) in one frame: a body's collision
    geometry."""

    points: np.ndarray
    radii: np.ndarray

    @staticmethod
    def join(sets: Iterable[PointSet]) -> PointSet:
        sets = list(sets)
        if not sets:
            return PointSet(np.zeros((0, 3)), np.zeros(0))
        return PointSet(
            np.concatenate([s.points for s in sets]), np.concatenate([s.radii for s in sets])
        )

    def __len__(self) -> int:
        return len(self.radii)

    def moved(self, rotation: np.ndarray, translation: np.ndarray) -> PointSet:
        """The same geometry in another frame: ``p' = R p + t``."""
        return PointSet(self.points @ np.asarray(rotation).T + translation, self.radii)

    def heights(self, normal: np.ndarray) -> np.ndarray:
        """Height of each element's lowest point along the unit ``normal`` (m)."""
        return self.points @ normal - self.radii


def link_geometry(
    urdf_text: str, urdf_dir: Path, links: Collection[str] | None = None
) -> dict[str, PointSet]:
    """``{link: the points of its collision shapes in the link frame}`` for the links (of
    ``links``, default all) that have collision geometry. Relative mesh paths are relative to
    ``urdf_dir``; a mesh that cannot be read raises :class:`RobotFilesNotFound`."""
    out = {}
    for link in ET.fromstring(urdf_text).findall("link"):
        if links is not None and link.get("name") not in links:
            continue
        shapes = [
            _shape(collision, link.get("name", ""), urdf_dir)
            for collision in link.findall("collision")
        ]
        if shapes:
            out[link.get("name", "")] = PointSet.join(shapes)
    return out


def _shape(collision: ET.Element, link: str, urdf_dir: Path) -> PointSet:
    geometry = collision.find("geometry")
    element = None if geometry is None else next(iter(geometry), None)
    if element is None:
        raise CrossWBCError(f"link {link!r}: a <collision> without geometry")
    rotation, translation = _origin(collision.find("origin"))
    kind = element.tag
    try:
        if kind == "sphere":
            local = PointSet(np.zeros((1, 3)), np.array([_floats(element, "radius", 1)[0]]))
        elif kind == "box":
            half = 0.5 * _floats(element, "size", 3)
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
            local = PointSet(corners * half, np.zeros(8))
        elif kind == "cylinder":
            radius = _floats(element, "radius", 1)[0]
            half = 0.5 * _floats(element, "length", 1)[0]
            angles = 2 * np.pi * np.arange(RIM_POINTS) / RIM_POINTS
            rim = np.column_stack([radius * np.cos(angles), radius * np.sin(angles)])
            points = np.vstack(
                [np.column_stack([rim, np.full(RIM_POINTS, z)]) for z in (-half, half)]
            )
            local = PointSet(points, np.zeros(2 * RIM_POINTS))
        elif kind == "capsule":
            radius = _floats(element, "radius", 1)[0]
            half = 0.5 * _floats(element, "length", 1)[0]
            local = PointSet(np.array([[0, 0, -half], [0, 0, half]]), np.full(2, radius))
        elif kind == "mesh":
            scale = _floats(element, "scale", 3) if element.get("scale") else np.ones(3)
            vertices, _ = read_mesh(_mesh_path(element.get("filename", ""), urdf_dir))
            local = PointSet(vertices * scale, np.zeros(len(vertices)))
        else:
            raise CrossWBCError(
                f"link {link!r}: collision geometry <{kind}> is not supported "
                "(sphere, box, cylinder, capsule or mesh)"
            )
    except ValueError as err:
        raise CrossWBCError(f"link {link!r}: unreadable <{kind}> collision ({err})") from None
    return local.moved(rotation, translation)


def _floats(element: ET.Element, attribute: str, n: int) -> np.ndarray:
    values = np.array([float(v) for v in element.get(attribute, "").split()])
    if values.shape != (n,) or not np.all(np.isfinite(values)):
        raise ValueError(f"{attribute}={element.get(attribute)!r} is not {n} finite numbers")
    return values


def _origin(origin: ET.Element | None) -> tuple[np.ndarray, np.ndarray]:
    """URDF ``<origin xyz rpy>``: rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` and translation."""
    if origin is None:
        return np.eye(3), np.zeros(3)
    xyz = _floats(origin, "xyz", 3) if origin.get("xyz") else np.zeros(3)
    roll, pitch, yaw = _floats(origin, "rpy", 3) if origin.get("rpy") else np.zeros(3)
    cr, sr, cp, sp, cy, sy = (f(a) for a in (roll, pitch, yaw) for f in (np.cos, np.sin))
    rotation = np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )
    return rotation, xyz


def _mesh_path(filename: str, urdf_dir: Path) -> str:
    if filename.startswith("package:"):
        raise RobotFilesNotFound(
            f"mesh {filename}: package not found (put the package folder beside the URDF or "
            "one of its parent folders, or give the mesh a file path)"
        )
    filename = filename.removeprefix("file://")
    path = Path(filename)
    return str(path if path.is_absolute() else urdf_dir / path)
