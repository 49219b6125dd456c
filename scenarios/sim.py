"""MuJoCo simulation of a robot twin, read and written in pinocchio's convention."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from .contacts import Contact
from .errors import ShapeError, UnknownBody
from .mjcf import FOOT_RADIUS, OBSTACLE_MARGIN, ObjectGeoms, Obstacle
from .robot import Robot
from .stack import State
from .world import WorldObject


class Simulator:
    """Steps a MuJoCo model of ``robot``; states and accelerations in pinocchio convention.

    Args:
        robot: The twin.
        timestep: Simulation step (s).
        friction: Floor/foot Coulomb friction μ.
        obstacles: Mocap spheres that collide with the robot (moved with
            :meth:`move_obstacle`, distances from :meth:`obstacle_distance`).
        objects: World objects, colliding with the links they name
            (:func:`scene_geoms`).
        moving: The objects an obstacle task moves (mocap bodies, moved with
            :meth:`move_obstacle`).
        contacts: The contacts the scene holds up (bound): those off the feet get their
            contact spheres.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        timestep: float = 0.002,
        friction: float = 1.0,
        obstacles: Sequence[Obstacle] = (),
        objects: Sequence[WorldObject] = (),
        contacts: Sequence[Contact] = (),
        moving: Sequence[str] = (),
    ) -> None:
        self.robot = robot
        geoms, spheres = scene_geoms(robot, objects, contacts, friction, moving=moving)
        self.model = robot.make_mujoco(
            timestep=timestep,
            friction=friction,
            obstacles=obstacles,
            objects=geoms,
            contact_spheres=spheres,
        )
        self.data = mujoco.MjData(self.model)
        self._geom_body = self.model.geom_bodyid.copy()
        self._last_qacc = np.zeros(robot.nv)
        self._f6 = np.zeros(6)
        # The robot's coordinates lead MuJoCo's; free world objects' follow.
        self._nq, self._nv = robot.nq, robot.nv

    @property
    def dt(self) -> float:
        """Simulation time step (s)."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulation time (s)."""
        return float(self.data.time)

    def reset(self, q: np.ndarray, v: np.ndarray | None = None, t: float = 0.0) -> None:
        """Set the state (pinocchio convention) and recompute derived quantities."""
        v = np.zeros(self.robot.nv) if v is None else v
        qpos, qvel = self.robot.to_mujoco(q, v)
        mujoco.mj_resetData(self.model, self.data)  # free objects at their initial poses
        self.data.qpos[: self._nq] = qpos
        self.data.qvel[: self._nv] = qvel
        self.data.time = t
        mujoco.mj_forward(self.model, self.data)

    @property
    def state(self) -> State:
        """The current state in pinocchio's convention, with the simulation time."""
        q, v = self.robot.to_pinocchio(self.data.qpos[: self._nq], self.data.qvel[: self._nv])
        return State(q, v, self.time)

    def step(self, tau: np.ndarray, *, external: Mapping[str, np.ndarray] | None = None) -> None:
        """Apply joint torques ``tau`` (n, clipped to ctrlrange by MuJoCo) for one step.

        ``external``: ``{body: [force; torque]}`` world-frame wrenches at the body's CoM.
        """
        if tau.shape != (self.robot.n,):
            raise ShapeError("tau", (self.robot.n,), tau.shape)
        d = self.data
        d.ctrl[:] = tau
        d.xfrc_applied[:] = 0.0
        for body, wrench in (external or {}).items():
            d.xfrc_applied[self._body_id(body)] = wrench
        qpos, qvel = d.qpos[: self._nq].copy(), d.qvel[: self._nv].copy()
        mujoco.mj_step(self.model, d)
        # qacc after mj_step is the acceleration MuJoCo integrated, at the pre-step state.
        self._last_qacc = self.robot.acceleration_to_pinocchio(qpos, qvel, d.qacc[: self._nv])

    @property
    def last_acceleration(self) -> np.ndarray:
        """v̇ (pinocchio convention) MuJoCo applied during the last :meth:`step`."""
        return self._last_qacc

    def move_obstacle(self, name: str, position: np.ndarray) -> None:
        """Place the mocap obstacle body ``name`` at ``position`` (world, m)."""
        body = self._body_id(name)
        self.data.mocap_pos[self.model.body_mocapid[body]] = position

    def obstacle_distance(self, name: str) -> float:
        """Least distance (m) between the obstacle body ``name`` and the robot's geometry at
        the last collision detection (the start of the last :meth:`step`); negative when
        they interpenetrate, ``OBSTACLE_MARGIN`` when nothing is closer than that."""
        body = self._body_id(name)
        d = self.data
        if d.ncon == 0:
            return OBSTACLE_MARGIN
        geoms = d.contact.geom[: d.ncon]
        mine = (self._geom_body[geoms[:, 0]] == body) | (self._geom_body[geoms[:, 1]] == body)
        if not mine.any():
            return OBSTACLE_MARGIN
        return float(min(OBSTACLE_MARGIN, d.contact.dist[: d.ncon][mine].min()))

    def object_position(self, name: str) -> np.ndarray:
        """The world position (m) of the free world object ``name``'s centre."""
        return self.data.xpos[self._body_id(name)].copy()

    def _body_id(self, name: str) -> int:
        body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body < 0:
            names = [self.model.body(i).name for i in range(self.model.nbody)]
            raise UnknownBody(name, names)
        return body

    def contact_wrenches(self, frames: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Measured contact wrenches on the robot, ``[force; torque]`` world-aligned at each
        given frame origin (``{frame: origin (3, world)}``), summed over the contacts of the
        MuJoCo body carrying that frame."""
        m, d = self.model, self.data
        bodies = {}
        for frame, origin in frames.items():
            body = self._frame_body(frame)
            bodies.setdefault(body, []).append((frame, origin))
        out = {frame: np.zeros(6) for frame in frames}
        for i in range(d.ncon):
            con = d.contact[i]
            b1, b2 = self._geom_body[con.geom1], self._geom_body[con.geom2]
            mujoco.mj_contactForce(m, d, i, self._f6)
            R = con.frame.reshape(3, 3)
            f_world = R.T @ self._f6[:3]  # force on geom2's body, by geom1's
            for body, sign in ((b2, 1.0), (b1, -1.0)):
                for frame, origin in bodies.get(body, ()):
                    f = sign * f_world
                    out[frame][:3] += f
                    out[frame][3:] += np.cross(con.pos - origin, f)
        return out

    def _frame_body(self, frame: str) -> int:
        model = self.robot.pin_model
        fid = self.robot.frame_id(frame)
        joint = model.frames[fid].parentJoint
        name = model.names[joint]
        if joint == 1:
            name = self.robot.base_link
        else:
            jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)
            return int(self.model.jnt_bodyid[jid])
        return self._body_id(name)


def scene_geoms(
    robot: Robot,
    objects: Sequence[WorldObject],
    contacts: Sequence[Contact],
    friction: float,
    *,
    moving: Sequence[str] = (),
) -> tuple[tuple[ObjectGeoms, ...], tuple[tuple[str, tuple[float, float, float]], ...]]:
    """What :func:`scenarios.mjcf.build_spec` needs of the world objects: each object with
    the robot geoms that collide with it, and the contact spheres of the contacts off the
    feet (bound contacts).

    A foot in an object's ``collides`` collides through its floor spheres. Any other frame's
    link collides through the contact spheres of the contacts on it — radius
    :data:`scenarios.mjcf.FOOT_RADIUS`, centred at a point contact's frame origin or above a
    surface contact's rectangle corners (as a sole's) — or, carrying no contact, through every
    geom of its link (a forearm bumping into a table). An object named in ``moving`` is a
    mocap body; without ``collides`` it collides with every geom of the robot, as an
    obstacle's own sphere does."""
    spheres: list[tuple[str, tuple[float, float, float]]] = []
    owned: dict[str, list[int]] = {}  # link → its contact spheres
    for contact in contacts:
        if contact.on_foot:
            continue
        frame = robot.pin_model.frames[robot.frame_id(contact.frame)]
        sole = getattr(contact, "sole", None)
        local = sole.corners() + [0.0, 0.0, FOOT_RADIUS] if sole is not None else np.zeros((1, 3))
        link = robot.links_of(contact.frame)[0]
        for p in (frame.placement.rotation @ local.T).T + frame.placement.translation:
            owned.setdefault(link, []).append(len(spheres))
            spheres.append((link, (float(p[0]), float(p[1]), float(p[2]))))
    out = []
    for obj in objects:
        frames = obj.collides if obj.collides is not None else [f.frame for f in robot.feet]
        feet: list[str] = []
        bodies: list[str] = []
        own: list[int] = []
        for frame in frames:
            links = robot.links_of(frame)
            if robot.foot_of(frame) is not None:
                feet += links
            elif links[0] in owned:
                own += owned[links[0]]
            else:
                bodies += links
        mu = friction if obj.friction is None else obj.friction
        out.append(
            ObjectGeoms(
                obj.name,
                obj.kind,
                tuple(obj.mujoco_size()),
                obj.position,
                tuple(obj.quaternion()),
                mu,
                tuple(dict.fromkeys(feet)),
                tuple(dict.fromkeys(bodies)),
                tuple(dict.fromkeys(own)),
                obj.mass,
                mocap=obj.name in moving,
                every_geom=obj.name in moving and obj.collides is None,
            )
        )
    return tuple(out), tuple(spheres)
