"""Headless MuJoCo rendering of robot states (keyframes for reports, ``crosswbc show``).

The OpenGL backend is chosen when ``scenarios`` is imported (:mod:`scenarios.environment`). A 640×480 frame costs ~60 ms on CPU with shadows and reflections off; the
renderer itself ~0.5–1 s, so one is created per report.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np


class FrameRenderer:
    """Renders a MuJoCo model at given states from a camera looking at the robot."""

    def __init__(self, model, *, width: int = 640, height: int = 480) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.renderer = mujoco.Renderer(model, height, width)
        self.camera = mujoco.MjvCamera()
        self.camera.distance = 2.6
        self.camera.azimuth = 145.0
        self.camera.elevation = -12.0
        self.option = mujoco.MjvOption()

    def render(self, qpos: np.ndarray, *, mocap_pos: Sequence[np.ndarray] = ()) -> np.ndarray:
        """An RGB image (H×W×3, uint8) of the model at ``qpos`` (MuJoCo convention)."""
        self.data.qpos[:] = qpos
        for i, p in enumerate(mocap_pos):
            self.data.mocap_pos[i] = p
        mujoco.mj_forward(self.model, self.data)
        self.camera.lookat[:] = [self.data.qpos[0], self.data.qpos[1], 0.55]
        scene = self.renderer.scene
        self.renderer.update_scene(self.data, self.camera, self.option)
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()
