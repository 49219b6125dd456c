"""Headless OpenGL for MuJoCo rendering, chosen before MuJoCo is first imported.

MuJoCo reads ``MUJOCO_GL`` when it is imported. Without a display, crosswbc selects ``egl``
(Mesa's llvmpipe on CPU) unless the user set a backend (``osmesa`` after ``apt-get install
libosmesa6``). GLFW needs a display and fails headless.
"""

from __future__ import annotations

import os


def configure_gl() -> None:
    """Set ``MUJOCO_GL=egl`` when no backend is chosen and there is no display."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"
