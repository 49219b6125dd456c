"""Videos of runs (MP4 through imageio-ffmpeg, which bundles ffmpeg; GIF through Pillow)."""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio

from .harness import Run
from .render import FrameRenderer

FPS = 30


def write_video(run: Run, path: str | Path, *, width: int = 640, height: int = 480) -> Path:
    """Render ``run`` at 30 frames per second of simulated time to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    scenario = run.scenario
    sim = scenario.make_simulator(run.robot)
    renderer = FrameRenderer(
        sim.model, width=width, height=height, base_height=float(sim.data.qpos[2])
    )
    every = max(1, round(1.0 / (FPS * scenario.dt)))
    try:
        with imageio.get_writer(path, fps=FPS) as writer:
            for k in range(0, run.steps, every):
                writer.append_data(renderer.render(run.qpos[k], mocap_pos=list(run.mocap[k])))
    finally:
        renderer.close()
    return path
