"""The feet of a robot model: declared soles, feet named by the user, or detected ones.

The rules (which links are feet, which frame a sole is in, what the sole is) are those of
:mod:`scenarios.feet`; this module applies them to a pinocchio model and the URDF's collision
geometry (:mod:`scenarios.collision`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from .collision import PointSet
from .errors import CrossWBCError, UnknownFrame
from .feet import Foot, Sole, covers, detect_feet, points_up, sole_from_geometry


def neutral_configuration(model: pin.Model) -> np.ndarray:
    """The neutral pose: base at the origin, upright; every joint at zero clipped into its
    limits."""
    q = pin.neutral(model)
    q[7:] = np.clip(q[7:], model.lowerPositionLimit[7:], model.upperPositionLimit[7:])
    return q


def body_link(model: pin.Model, joint: int) -> str:
    """The link moved by ``joint`` (its URDF child link; MuJoCo's body)."""
    for frame in model.frames:
        if frame.parentJoint == joint and frame.type == pin.FrameType.BODY:
            return frame.name
    raise CrossWBCError(f"joint {model.names[joint]!r} moves no link")


def body_geometry(model: pin.Model, links: Mapping[str, PointSet]) -> dict[int, PointSet]:
    """``{joint: the collision geometry of every link it carries, in the joint frame}``."""
    parts: dict[int, list[PointSet]] = {}
    for name, points in links.items():
        if not model.existFrame(name, pin.FrameType.BODY):
            continue
        frame = model.frames[model.getFrameId(name, pin.FrameType.BODY)]
        placed = points.moved(frame.placement.rotation, frame.placement.translation)
        parts.setdefault(frame.parentJoint, []).append(placed)
    return {joint: PointSet.join(sets) for joint, sets in parts.items()}


def feet_from_soles(
    model: pin.Model, soles: Sequence[Sole], geometry: Mapping[int, PointSet]
) -> tuple[Foot, ...]:
    """Feet from declared soles: each sole's frame is on the foot; the URDF's own spheres are
    its MuJoCo contacts when they hold up the whole sole (:func:`scenarios.feet.covers`)."""
    feet = []
    frames = [f.name for f in model.frames]
    for i, sole in enumerate(soles):
        if not model.existFrame(sole.frame):
            raise UnknownFrame(sole.frame, frames).at(f"soles[{i}].frame")
        frame = model.frames[model.getFrameId(sole.frame)]
        local = geometry.get(frame.parentJoint)
        own = local is not None and covers(_in_frame(local, frame.placement), sole)
        feet.append(Foot(sole.frame, body_link(model, frame.parentJoint), sole, own_spheres=own))
    return tuple(feet)


def feet_from_geometry(
    model: pin.Model,
    geometry: Mapping[int, PointSet],
    names: Sequence[str] | None = None,
    standing: np.ndarray | None = None,
) -> tuple[Foot, ...]:
    """Feet found from the collision geometry: the links carrying the frames ``names``, or the
    detected ones (:func:`scenarios.feet.detect_feet`) when ``names`` is None, with their
    soles from the neutral pose (:mod:`scenarios.feet`). A point foot touches the floor where
    it is lowest in the ``standing`` configuration (default neutral), with a contact frame
    whose z axis points up there. Adds a sole frame to ``model`` for a foot without an upward
    frame."""
    neutral = _placements(model, neutral_configuration(model))
    lowest = _lowest(neutral, geometry)
    if names is None:
        wanted = [(j, None) for j in detect_feet(list(model.parents), lowest)]
    else:
        wanted = [_named_foot(model, name, lowest) for name in names]
        repeated = [j for i, (j, _) in enumerate(wanted) if j in [w[0] for w in wanted[:i]]]
        if repeated:
            raise CrossWBCError(
                f"feet: two frames on the link {body_link(model, repeated[0])!r}; name each foot once"
            ).at("feet")
    stand = neutral if standing is None else _placements(model, standing)
    feet = []
    for joint, named in wanted:
        plan = _plan(model, neutral, joint, named, geometry[joint], lowest[joint])
        if plan[2] is None and stand is not neutral:  # a point foot: where it stands
            plan = _plan(
                model, stand, joint, named, geometry[joint], _lowest(stand, geometry)[joint]
            )
        feet.append(_foot(model, joint, *plan))
    return tuple(feet)


def _placements(model: pin.Model, q: np.ndarray) -> pin.Data:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return data


def _lowest(data: pin.Data, geometry: Mapping[int, PointSet]) -> dict[int, float]:
    """The height of each moving body's lowest collision point (m)."""
    up = np.array([0.0, 0.0, 1.0])
    return {
        joint: float(
            points.moved(data.oMi[joint].rotation, data.oMi[joint].translation).heights(up).min()
        )
        for joint, points in geometry.items()
        if joint > 1
    }


def _plan(
    model: pin.Model,
    data: pin.Data,
    joint: int,
    named: str | None,
    geometry: PointSet,
    plane: float,
) -> tuple[str, pin.SE3 | None, Sole | None, tuple[float, float, float] | None, bool]:
    """``(frame, placement of a frame to add or None, sole, contact point, own spheres)`` of a
    foot at the placements ``data``."""
    frame = _contact_frame(model, data, joint, named, plane)
    if frame is not None:
        placement = model.frames[model.getFrameId(frame)].placement
        sole, point, own = sole_from_geometry(frame, _in_frame(geometry, placement))
        return frame, None, sole, None if sole is not None else _point(point), own
    # A frame <link>_sole, world-aligned here, at the centre of the sole (or the contact point).
    name = f"{body_link(model, joint)}_sole"
    rotation = data.oMi[joint].rotation.T
    sole, point, own = sole_from_geometry(name, _in_frame(geometry, pin.SE3(rotation, np.zeros(3))))
    if sole is None:
        return name, pin.SE3(rotation, rotation @ point), None, (0.0, 0.0, 0.0), own
    origin = np.array([np.mean(sole.x), np.mean(sole.y), sole.z])
    half_x, half_y = 0.5 * (sole.x[1] - sole.x[0]), 0.5 * (sole.y[1] - sole.y[0])
    local = Sole(name, (-half_x, half_x), (-half_y, half_y), 0.0)
    return name, pin.SE3(rotation, rotation @ origin), local, None, own


def _foot(
    model: pin.Model,
    joint: int,
    frame: str,
    added: pin.SE3 | None,
    sole: Sole | None,
    point: tuple[float, float, float] | None,
    own: bool,
) -> Foot:
    """The foot of a plan, its frame added to ``model`` when the plan adds one."""
    link = body_link(model, joint)
    if added is not None:
        if model.existFrame(frame):
            raise CrossWBCError(
                f"foot {link!r}: no frame on it points up, and {frame!r} exists; name a foot "
                "frame whose z axis points up, or declare the sole (soles = [{ frame, x, y, z }])"
            ).at("feet")
        parent = model.getFrameId(link, pin.FrameType.BODY)
        model.addFrame(pin.Frame(frame, joint, parent, added, pin.FrameType.OP_FRAME))
    return Foot(frame, link, sole, point=point, own_spheres=own)


def _point(point: np.ndarray) -> tuple[float, float, float]:
    x, y, z = (float(c) for c in point)
    return x, y, z


def _named_foot(model: pin.Model, name: str, lowest: Mapping[int, float]) -> tuple[int, str]:
    frames = [f.name for f in model.frames if f.name != "universe"]
    if not model.existFrame(name) or name == "universe":
        raise UnknownFrame(name, frames).at("feet")
    joint = model.frames[model.getFrameId(name)].parentJoint
    if joint <= 1:
        raise CrossWBCError(f"foot {name!r} is on the floating base: a foot is a moving link").at(
            "feet"
        )
    if joint not in lowest:
        raise CrossWBCError(
            f"foot {name!r}: link {body_link(model, joint)!r} has no collision geometry; "
            "declare its sole instead (soles = [{ frame, x, y, z }])"
        ).at("feet")
    return joint, name


def _contact_frame(
    model: pin.Model, data: pin.Data, joint: int, named: str | None, plane: float
) -> str | None:
    """The frame a foot's sole is in (:mod:`scenarios.feet`), or None when one must be
    added."""
    if named is not None and points_up(data.oMf[model.getFrameId(named)].rotation):
        return named
    ranked = []
    for i, frame in enumerate(model.frames):
        if frame.parentJoint != joint or frame.type not in (
            pin.FrameType.BODY,
            pin.FrameType.OP_FRAME,
        ):
            continue
        if points_up(data.oMf[i].rotation):
            gap = abs(float(data.oMf[i].translation[2]) - plane)
            ranked.append((round(gap, 9), "sole" not in frame.name.lower(), i, frame.name))
    return min(ranked)[3] if ranked else None


def _in_frame(points: PointSet, placement: pin.SE3) -> PointSet:
    """Geometry given in a joint frame, expressed in the frame at ``placement`` on it."""
    R = placement.rotation
    return points.moved(R.T, -R.T @ placement.translation)
