"""Keyframes of a comparison report: start, middle and end renders of each run (headless
MuJoCo), with the goals of its point-like tasks drawn in.

A COM, position or pose task's goal is a sphere, joined by a line to where the task is (the
COM, the frame's origin); a gaze task's goal is the point it looks at, joined to the frame.
The COM goal takes the achieved COM's coordinates on the axes the task leaves free, and has a
small mark on the floor below it (inside the feet's support polygon when balanced). Tasks
held to a bound, and tasks a phase leaves out at that step, have no goal to draw.
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
from matplotlib import colors as mcolors

from scenarios.kinematics import Kinematics
from scenarios.tasks import FrameTask, PositionTask, Task

from .harness import Run
from .render import FrameRenderer, Marker

MARKED_KINDS = ("com", "position", "pose", "gaze")
TARGET_COLORS = ("#2ca02c", "#e377c2", "#17becf", "#ffbf00", "#d62728", "#9467bd")
TARGET_RADIUS = 0.03  # m
FLOOR_MARK = 0.005  # m: height of a COM goal's floor mark


@dataclass(frozen=True)
class Target:
    """A task whose goal the keyframes draw, in ``color`` (CSS hex)."""

    task: str
    kind: str
    color: str

    @property
    def rgba(self) -> tuple[float, float, float, float]:
        """``color`` as MuJoCo's RGBA in [0, 1], slightly transparent (alpha 0.85)."""
        return (*mcolors.to_rgb(self.color), 0.85)


def targets(run: Run, pool: dict[str, Task]) -> list[Target]:
    """The tasks of ``run`` with a goal to draw, each with its colour."""
    marked = [
        name
        for name, kind in run.task_kinds.items()
        if kind in MARKED_KINDS and name in pool and not pool[name].is_bound
    ]
    return [
        Target(name, run.task_kinds[name], TARGET_COLORS[i % len(TARGET_COLORS)])
        for i, name in enumerate(marked)
    ]


def markers(run: Run, k: int, marked: list[Target], pool: dict[str, Task], kin) -> list[Marker]:
    """The goal markers of step ``k`` (``kin`` is updated to the step's state)."""
    kin.update(run.q[k], run.v[k])
    out = []
    for target in marked:
        goal = np.asarray(run.task_x_des[target.task][k], float)
        if not np.isfinite(goal).all():
            continue  # inactive at this step
        task = pool[target.task]
        if target.kind == "com":
            source = np.asarray(kin.com, float).copy()
            point = source.copy()
            point[["xyz".index(a) for a in run.task_axes[target.task]]] = goal
            # Its shadow on the floor, where it meets the support polygon.
            floor = np.array([point[0], point[1], FLOOR_MARK])
            out.append(Marker(floor, target.rgba, TARGET_RADIUS / 2, point))
        else:
            assert isinstance(task, FrameTask)  # position, pose and gaze tasks are
            source = kin.placement(task.frame_id).translation.copy()
            point = goal[:3]
            if isinstance(task, PositionTask) and task.axes != "xyz":  # the frame elsewhere
                point = source.copy()
                point[["xyz".index(a) for a in task.axes]] = goal
        out.append(Marker(point, target.rgba, TARGET_RADIUS, source))
    return out


def keyframes(
    runs: list[Run], *, width: int = 400, height: int = 300
) -> tuple[dict[str, list[bytes]], list[Target]]:
    """Start, middle and end renders (PNG) of each driver's run, and the targets drawn."""
    from PIL import Image

    if not runs or not runs[0].qpos:
        return {}, []
    scenario = runs[0].scenario
    robot = runs[0].robot
    pool = {t.name: t for t in scenario.build_stack(robot).pool if isinstance(t, Task)}
    marked = targets(runs[0], pool)
    kin = Kinematics(robot)
    sim = scenario.make_simulator(robot)
    renderer = FrameRenderer(
        sim.model, width=width, height=height, base_height=float(sim.data.qpos[2])
    )
    out: dict[str, list[bytes]] = {}
    try:
        for run in runs:
            if not run.steps:
                continue
            frames = []
            for k in sorted({0, run.steps // 2, run.steps - 1}):
                image = renderer.render(
                    run.qpos[k],
                    mocap_pos=list(run.mocap[k]),
                    markers=markers(run, k, marked, pool, kin),
                )
                buf = io.BytesIO()
                Image.fromarray(image).save(buf, format="PNG")
                frames.append(buf.getvalue())
            out[run.driver] = frames
    finally:
        renderer.close()
    return out, marked
