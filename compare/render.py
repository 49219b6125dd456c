"""Headless MuJoCo rendering of robot states (keyframes for reports, ``crosswbc show``).

The OpenGL backend is MuJoCo's choice from ``MUJOCO_GL`` (the ``crosswbc`` command sets
``egl`` when there is no display, :func:`scenarios.environment.configure_environment`). A
640×480 frame costs ~60 ms on CPU with shadows and reflections off; the renderer itself
~0.5–1 s, so one is created per report.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from scenarios.errors import RenderingUnavailable

MAX_SIZE = 4096  # px, largest image width or height
# The camera frames a standing robot whose base is at height h (m): it looks at 0.73 h, from
# 3.4 h away (G1, h = 0.76 m: at 0.55 m from 2.6 m), so that taller robots fit in the frame.
LOOK_AT_FRACTION = 0.73
DISTANCE_PER_HEIGHT = 3.4
DEFAULT_BASE_HEIGHT = 0.76  # m, G1 standing
GL_HELP = (
    "headless rendering works with MUJOCO_GL=egl (Debian packages libegl1 and "
    "libgl1-mesa-dri) or MUJOCO_GL=osmesa (apt-get install libosmesa6); glfw and glx need a "
    "display; unset MUJOCO_GL to let crosswbc choose egl"
)


def load_mujoco() -> ModuleType:
    """``import mujoco``; raises :class:`RenderingUnavailable` when ``MUJOCO_GL`` names no
    OpenGL backend MuJoCo knows (MuJoCo refuses to import then)."""
    try:
        import mujoco
    except RuntimeError as err:
        raise RenderingUnavailable(f"MuJoCo cannot start: {err}; {GL_HELP}") from None
    return mujoco


@dataclass(frozen=True)
class Marker:
    """A sphere drawn into a frame, not part of the model (a task's goal), with a line to it
    from ``source`` (where the task is) when given. Positions in the world frame (m)."""

    position: Sequence[float]
    rgba: tuple[float, float, float, float]
    radius: float = 0.03
    source: Sequence[float] | None = None


class FrameRenderer:
    """Renders a MuJoCo model at given states from a camera looking at the robot, framed for
    its standing ``base_height`` (m; the initial state's base height).

    Raises:
        RenderingUnavailable: The OpenGL backend cannot create a context (say which work).
    """

    def __init__(
        self,
        model,
        *,
        width: int = 640,
        height: int = 480,
        base_height: float = DEFAULT_BASE_HEIGHT,
    ) -> None:
        mujoco = load_mujoco()
        if not (1 <= width <= MAX_SIZE and 1 <= height <= MAX_SIZE):
            raise RenderingUnavailable(
                f"image size {width}×{height}: width and height must be 1–{MAX_SIZE} px"
            )
        self._mujoco = mujoco
        self.model = model
        # The offscreen buffer must hold the image.
        model.vis.global_.offwidth = max(int(model.vis.global_.offwidth), width)
        model.vis.global_.offheight = max(int(model.vis.global_.offheight), height)
        self.data = mujoco.MjData(model)
        try:
            self.renderer = mujoco.Renderer(model, height, width)
        except Exception as err:  # the GL stacks raise their own types (FatalError, ...)
            backend = os.environ.get("MUJOCO_GL", "(unset)")
            raise RenderingUnavailable(
                f"MuJoCo cannot render with MUJOCO_GL={backend} ({type(err).__name__}: "
                f"{str(err).splitlines()[0] if str(err) else ''}); {GL_HELP}"
            ) from None
        self.camera = mujoco.MjvCamera()
        self.look_at = LOOK_AT_FRACTION * base_height
        self.camera.distance = DISTANCE_PER_HEIGHT * base_height
        self.camera.azimuth = 145.0
        self.camera.elevation = -12.0
        self.option = mujoco.MjvOption()

    def render(
        self,
        qpos: np.ndarray,
        *,
        mocap_pos: Sequence[np.ndarray] = (),
        markers: Sequence[Marker] = (),
    ) -> np.ndarray:
        """An RGB image (H×W×3, uint8) of the model at ``qpos`` (MuJoCo convention), with
        ``markers`` drawn as user geoms of the scene (as many as it has room for)."""
        mujoco = self._mujoco
        self.data.qpos[:] = qpos
        for i, p in enumerate(mocap_pos):
            self.data.mocap_pos[i] = p
        mujoco.mj_forward(self.model, self.data)
        self.camera.lookat[:] = [self.data.qpos[0], self.data.qpos[1], self.look_at]
        scene = self.renderer.scene
        self.renderer.update_scene(self.data, self.camera, self.option)
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        for marker in markers:
            self._draw(scene, marker)
        return self.renderer.render().copy()

    def _draw(self, scene, marker: Marker) -> None:
        mujoco = self._mujoco
        if scene.ngeom + 2 > scene.maxgeom:
            return
        rgba = np.asarray(marker.rgba, np.float32)
        position = np.asarray(marker.position, float)
        mujoco.mjv_initGeom(
            scene.geoms[scene.ngeom],
            mujoco.mjtGeom.mjGEOM_SPHERE,
            np.array([marker.radius, 0.0, 0.0]),
            position,
            np.eye(3).ravel(),
            rgba,
        )
        scene.ngeom += 1
        if marker.source is not None:
            line = scene.geoms[scene.ngeom]
            mujoco.mjv_initGeom(
                line, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.eye(3).ravel(), rgba
            )
            source = np.asarray(marker.source, float)
            mujoco.mjv_connector(line, mujoco.mjtGeom.mjGEOM_LINE, 2.0, source, position)
            scene.ngeom += 1

    def close(self) -> None:
        self.renderer.close()
