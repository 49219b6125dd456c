"""Process settings for running crosswbc as a program: an explicit call, never an import side
effect.

- ``MUJOCO_GL``: MuJoCo reads it when imported. Without a display, :func:`configure_environment`
  selects ``egl`` (Mesa's llvmpipe on CPU) unless the user set a backend (``osmesa`` after
  ``apt-get install libosmesa6``). GLFW needs a display and fails headless.
- ``OPENBLAS_NUM_THREADS`` (and OpenMP's, MKL's): whole-body control multiplies and factors
  30–50 dimensional matrices, where BLAS threads only add synchronization — measured on G1: a
  0.9 ms analytic step took ~10 ms with default threads on a loaded 2-core machine. One thread
  unless the user chose a number.

Both take effect only if set before numpy and MuJoCo are first imported. The ``crosswbc``
command calls :func:`configure_environment` first thing; a program that uses the library and
wants the same settings calls it before its own imports::

    import scenarios.environment  # light: loads neither numpy nor MuJoCo

    scenarios.environment.configure_environment()
    import numpy, scenarios  # ...
"""

from __future__ import annotations

import os

BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def configure_environment() -> None:
    """Set headless GL and single-threaded BLAS defaults in ``os.environ`` (user settings
    win). Call it before numpy and MuJoCo are imported."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"
    for var in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(var, "1")
