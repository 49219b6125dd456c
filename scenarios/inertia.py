"""Link inertias that both models accept.

pinocchio takes any inertia a URDF gives; MuJoCo refuses a link whose rotational inertia (about
its centre of mass) breaks the triangle inequality ``A + B >= C`` of a rigid body's principal
moments, or has a moment that is not positive on a moving link (or in a full, non-diagonal
inertia). Such a link, when it has mass, gets a valid inertia in the URDF text both models then
read, so that they stay one model: principal axes kept, each principal moment at least that of
a solid sphere of the link's mass and :data:`MIN_RADIUS` where it must be positive, then the
two smaller raised by equal amounts until they sum to the largest. Valid inertias are left as
they are (a point mass on a fixed joint is valid).
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET

import numpy as np

MIN_RADIUS = 0.01  # m: a link's inertia is at least a solid sphere's of this radius
_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")

log = logging.getLogger("crosswbc.robot")


def valid_inertias(urdf_text: str) -> tuple[str, tuple[str, ...]]:
    """``(URDF text, names of the links whose inertia was replaced)``: the text unchanged
    when every inertia is valid."""
    root = ET.fromstring(urdf_text)
    # A link on a fixed joint is merged into its parent (fusestatic): it may be a point mass
    # (zero inertia) unless its inertia is a full (non-diagonal) one, which MuJoCo checks as it
    # reads it.
    fixed = {
        child.get("link")
        for joint in root.findall("joint")
        if joint.get("type") == "fixed" and (child := joint.find("child")) is not None
    }
    changed = []
    for link in root.findall("link"):
        inertial = link.find("inertial")
        element = None if inertial is None else inertial.find("inertia")
        mass = None if inertial is None else inertial.find("mass")
        if element is None or mass is None:
            continue
        try:
            m = float(mass.get("value", "0"))
            values = [float(element.get(k, "0")) for k in _KEYS]
        except ValueError:
            continue  # pinocchio reports the malformed number
        if not m > 0:
            continue
        positive = link.get("name") not in fixed or any(values[k] != 0.0 for k in (1, 2, 4))
        valid = nearest_valid(_matrix(values), m, positive=positive)
        if valid is None:
            continue
        for key, (i, j) in zip(
            _KEYS, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)), strict=True
        ):
            element.set(key, repr(float(valid[i, j])))
        changed.append(link.get("name", ""))
    if not changed:
        return urdf_text, ()
    log.info("inertias made valid for MuJoCo (in both models): %s", ", ".join(changed))
    return ET.tostring(root, encoding="unicode"), tuple(changed)


def nearest_valid(inertia: np.ndarray, mass: float, *, positive: bool = True) -> np.ndarray | None:
    """The valid inertia nearest ``inertia`` (module docstring), or None when it is valid:
    ``A + B >= C``, and every principal moment positive when ``positive``."""
    moments, axes = np.linalg.eigh(inertia)
    if (moments[0] > 0 or not positive) and moments[0] + moments[1] >= moments[2]:
        return None
    fixed = np.maximum(moments, 0.4 * mass * MIN_RADIUS**2) if positive else moments.copy()
    # A relative margin keeps A + B >= C true once the matrix is rebuilt and read back.
    deficit = fixed[2] * (1 + 1e-9) - fixed[0] - fixed[1]
    if deficit > 0:
        fixed[:2] += 0.5 * deficit
    return axes @ np.diag(fixed) @ axes.T


def _matrix(values: list[float]) -> np.ndarray:
    ixx, ixy, ixz, iyy, iyz, izz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
