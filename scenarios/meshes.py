"""Mesh files of a URDF: their vertices and triangles, and copies MuJoCo can read.

STL files (binary or ASCII) are read here; other formats (COLLADA ``.dae``, OBJ...) with coal
(pinocchio's collision library, through assimp), COLLADA's ``<unit>`` and ``<up_axis>`` then
applied as its specification says (coal leaves them out: iCub's Y-up meshes would lie on their
side). MuJoCo's own decoders read binary STL (of at most 200 000 triangles), OBJ and MSH only:
other meshes reach it as binary STL (or, larger, OBJ) copies of what was read here (in memory,
as MuJoCo assets), so that the soles and MuJoCo see the same geometry.
"""

from __future__ import annotations

import functools
import re
import struct
from pathlib import Path

import numpy as np

from .errors import RobotFilesNotFound

MUJOCO_FORMATS = (".stl", ".obj", ".msh")  # suffixes MuJoCo decodes (STL: binary only)
MAX_STL_FACES = 200_000  # MuJoCo's STL decoder refuses more triangles
# A binary STL triangle: normal, three vertices (float32), attribute byte count.
_STL_RECORD = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])


@functools.cache
def read_mesh(path: str) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (k×3, m, the file's own frame and unit), triangles (t×3 vertex indices))``
    of a mesh file; raises :class:`RobotFilesNotFound` when it is missing or unreadable."""
    if not Path(path).is_file():
        raise RobotFilesNotFound(f"mesh file not found: {path}")
    if Path(path).suffix.lower() == ".stl":
        vertices, triangles = _read_stl(path)
    else:
        vertices, triangles = _read_with_coal(path)
    vertices.setflags(write=False)  # cached: shared by every caller
    triangles.setflags(write=False)
    return vertices, triangles


def _read_stl(path: str) -> tuple[np.ndarray, np.ndarray]:
    """An STL file, binary or ASCII: each triangle's three vertices, in order."""
    data = Path(path).read_bytes()
    if _is_binary_stl(data, len(data)):
        records = np.frombuffer(data, dtype=_STL_RECORD, offset=84)
        vertices = records["v"].reshape(-1, 3).astype(float)
    else:
        number = rb"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
        found = re.findall(
            rb"vertex\s+(" + number + rb")\s+(" + number + rb")\s+(" + number + rb")", data
        )
        if not found or len(found) % 3:
            raise RobotFilesNotFound(f"cannot read the mesh file {path} (not an STL file)")
        vertices = np.array(found, dtype=float).reshape(-1, 3)
    return vertices, np.arange(len(vertices)).reshape(-1, 3)


def _read_with_coal(path: str) -> tuple[np.ndarray, np.ndarray]:
    import coal  # pinocchio's collision library (assimp): loaded by what reads such a mesh

    try:
        mesh = coal.MeshLoader().load(path, np.ones(3))
    except (RuntimeError, ValueError) as err:
        raise RobotFilesNotFound(f"cannot read the mesh file {path} ({err})") from err
    vertices = np.array(mesh.vertices(), dtype=float).reshape(-1, 3)
    if Path(path).suffix.lower() == ".dae":
        vertices = _collada_to_z_up_metres(path, vertices)
    triangles = np.array(
        [(t[0], t[1], t[2]) for t in map(mesh.tri_indices, range(mesh.num_tris))], dtype=np.int64
    ).reshape(-1, 3)
    return vertices, triangles


# COLLADA 1.4 <up_axis>: the rotation into Z_UP (right x, up z) of each convention's axes
# (X_UP: right −y, up x; Y_UP: right x, up y; Z_UP: the identity).
_TO_Z_UP = {
    "X_UP": np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]]),
    "Y_UP": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "Z_UP": np.eye(3),
}


def _collada_to_z_up_metres(path: str, vertices: np.ndarray) -> np.ndarray:
    """COLLADA vertices in metres with z up: the document's ``<unit meter>`` and ``<up_axis>``
    (its first ``<asset>``), which coal leaves to the reader, applied."""
    text = Path(path).read_bytes()[:20000].decode("utf-8", "replace")
    asset = re.search(r"<asset>(.*?)</asset>", text, re.S)
    head = asset.group(1) if asset else ""
    unit = re.search(r'<unit\b[^>]*\bmeter="([^"]+)"', head)
    up = re.search(r"<up_axis>\s*([XYZ]_UP)\s*</up_axis>", head)
    try:
        scale = float(unit.group(1)) if unit else 1.0
    except ValueError:
        scale = 1.0
    rotation = _TO_Z_UP[up.group(1)] if up else np.eye(3)
    return scale * vertices @ rotation.T


def _is_binary_stl(head: bytes, size: int) -> bool:
    """A binary STL is an 80-byte header, a triangle count and 50 bytes per triangle; an ASCII
    STL (which may also start with "solid") is anything else."""
    return len(head) >= 84 and size == 84 + 50 * struct.unpack("<I", head[80:84])[0]


def mujoco_reads(path: str) -> bool:
    """Whether MuJoCo's own decoders read this mesh file (binary STL of at most
    :data:`MAX_STL_FACES` triangles, OBJ, MSH)."""
    suffix = Path(path).suffix.lower()
    if suffix not in MUJOCO_FORMATS:
        return False
    if suffix != ".stl":
        return True
    try:
        size = Path(path).stat().st_size
        with open(path, "rb") as f:
            head = f.read(84)
    except OSError:
        return True  # MuJoCo reports the missing file itself
    return _is_binary_stl(head, size) and struct.unpack("<I", head[80:84])[0] <= MAX_STL_FACES


def mujoco_copy(path: str) -> tuple[str, bytes]:
    """The mesh at ``path`` as a file MuJoCo decodes: ``(suffix, bytes)``, a binary STL, or an
    OBJ past the STL decoder's :data:`MAX_STL_FACES` triangles (vertices as read here)."""
    vertices, triangles = read_mesh(path)
    if len(triangles) <= MAX_STL_FACES:
        records = np.zeros(len(triangles), dtype=_STL_RECORD)
        records["v"] = vertices[triangles]
        return ".stl", bytes(80) + struct.pack("<I", len(triangles)) + records.tobytes()
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in triangles]
    return ".obj", ("\n".join(lines) + "\n").encode()
