"""Process settings crosswbc needs before MuJoCo and numpy are first imported.

- ``MUJOCO_GL``: MuJoCo reads it when imported. Without a display, crosswbc selects ``egl``
  (Mesa's llvmpipe on CPU) unless the user set a backend (``osmesa`` after ``apt-get install
  libosmesa6``). GLFW needs a display and fails headless.
- ``OPENBLAS_NUM_THREADS`` (and OpenMP's): whole-body control multiplies and factors 30–50
  dimensional matrices, where BLAS threads only add synchronization — measured on G1: a 0.9 ms
  analytic step took ~10 ms with default threads on a loaded 2-core machine. crosswbc sets one
  thread unless the user chose a number. Both take effect only if set before the import.
"""

from __future__ import annotations

import os


def configure_environment() -> None:
    """Set headless GL and single-threaded BLAS defaults (user settings win)."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
