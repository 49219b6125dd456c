"""The bench's ``backends`` table: every QP backend of hqp on the states of one pushed run.

A pushed run (the library's ``push`` scenario by default: G1 balancing while a force pushes
its torso) is driven in MuJoCo by the default controller, hqp with ``hidaqp``; at every step
hqp with each cascade backend (:func:`hqp.solvers.cascade_solvers`) computes τ on the same state
(lockstep, :func:`compare.harness.compare_runs`), each with its own warm starts carried from
step to step, as in a control loop. Per backend the table gives its own state-to-torque time
(``Command.solve_time``) on the steps where the driver's QP ran — the inequalities bind
there, and a backend's cost shows — and how far its τ lands from the default's on every
step: ``max |Δτ| / max(1, |τ|)``, and on how many steps that exceeds ``1e-6``.

The contract: the same hierarchy gives the same τ to ``1e-6`` relative with
every backend, or the default's level reports say which level the solutions part at and why.
A differing step is *explained* when a level of the default's reports at or above the level
where the two commands part (:func:`parting_level`) carries a word of its certificate
(``LevelReport.exactness``: :data:`hqp.certificate.REASONS` or :data:`~hqp.certificate.WARNINGS`).
Two exact solvers can only part below a level whose optimum is ill-determined — a
lexicographic level's optimal value is unique, and its optimal set's points are determined
only to the conditioning of the rows that fix them (Escande, Mansard, Wieber, *Hierarchical
quadratic programming*, IJRR 2014, §IV: a level's multipliers pin the levels below) — so an
unexplained step is a solver defect.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from scenarios.toml_reader import load_scenario

from .controllers import make_controller
from .harness import LevelRow, compare_runs
from .timing import Row, families_of, timing_row

BACKENDS_SCENARIO = "push"
REFERENCE = "hqp"  # the default controller: hqp with its default solver (hidaqp)
AGREEMENT = 1e-6  # relative τ agreement every backend is expected to reach


def measure_backends(
    *,
    scenario: str = BACKENDS_SCENARIO,
    duration: float | None = None,
    push: float | None = None,
    solvers: Sequence[str] | None = None,
    warmup: int = 20,
) -> tuple[list[Row], str]:
    """``(rows, note)``: one row per backend (the default first), its times (µs) over the
    steps where the driver left its closed-form fast path, after ``warmup`` steps, and its
    ``tau_rel_max`` / ``tau_steps_over`` against the default on every step after them.
    ``push``: the push's force (N, along its direction) instead of the file's; ``solvers``:
    the cascade backends (default every installed one)."""
    from hqp.solvers import cascade_solvers

    sc = load_scenario(scenario, duration=duration)
    if push is not None and sc.pushes:
        pushes = []
        for p in sc.pushes:
            f = np.asarray(p.force, float)
            unit = f / max(float(np.linalg.norm(f)), 1e-300)
            pushes.append(dataclasses.replace(p, force=tuple(float(c) for c in push * unit)))
        sc = dataclasses.replace(sc, pushes=tuple(pushes))
    names = [
        REFERENCE,
        *(f"hqp:{s}" for s in solvers or [s for s in cascade_solvers() if ":" not in s]),
    ]
    (run,) = compare_runs(sc, controllers=names, mode="lockstep", reference=REFERENCE)
    ref = run.tracks[REFERENCE]
    qp = np.array(
        [any(lv.priority and lv.solver != "closed_form" for lv in step) for step in ref.levels]
    )
    qp[:warmup] = False
    stack = sc.build_stack(run.robot)
    rows = []
    for name in names:
        track = run.tracks[name]
        tau, tau_ref = np.asarray(track.tau[warmup:]), np.asarray(ref.tau[warmup:])
        scale = np.maximum(1.0, np.abs(tau_ref).max(axis=1))
        rel = np.abs(tau - tau_ref).max(axis=1) / scale
        us = np.asarray(track.solve_time)[qp] * 1e6
        _, families = families_of(make_controller(name, run.robot, sc), stack)
        solver = name.partition(":")[2] or "hidaqp"
        key = (run.robot.name, sc.name, "double", len(stack.levels), "hqp", solver)
        rows.append(
            timing_row(
                key,
                us if us.size else np.full(1, np.nan),
                families,
                table="backends",
                hierarchy=sc.hierarchy,
                tau_rel_max=float(rel.max()) if rel.size else 0.0,
                tau_steps_over=int((rel > AGREEMENT).sum()),
                tau_steps_explained=sum(
                    bool(explanation(ref.levels[warmup + i], track.levels[warmup + i]))
                    for i in np.flatnonzero(rel > AGREEMENT)
                ),
                tau_steps_own=sum(
                    not explanation(ref.levels[warmup + i], track.levels[warmup + i])
                    and bool(explanation(track.levels[warmup + i], ref.levels[warmup + i]))
                    for i in np.flatnonzero(rel > AGREEMENT)
                ),
            )
        )
    steps = run.steps - warmup
    force = max((float(np.linalg.norm(p.force)) for p in sc.pushes), default=0.0)
    note = (
        f"{sc.name} (push {force:.0f} N): {steps} steps driven by hqp (hidaqp), every backend "
        f"on the same states; the QP ran on {int(qp.sum())} ({100 * qp.sum() / max(1, steps):.0f}"
        f" %), the times are over those; Δτ over every step, relative to max(1, |τ|)"
    )
    return rows, note


def parting_level(levels: Sequence[LevelRow], reference: Sequence[LevelRow]) -> int:
    """The index of the first level (in ``Command.levels`` order, level 0 first) whose
    objective — the sum of its tasks' squared residuals — differs between two commands of
    the same hierarchy by more than :data:`AGREEMENT` relative; the last level when none
    does (the last level, ``‖τ‖²``, is strictly convex in τ: two commands with the same
    objectives everywhere have the same τ, so a difference is then in the optimal sets of
    the levels above, not in a value)."""
    for i, (mine, ref) in enumerate(zip(levels, reference, strict=True)):
        if i and abs(mine.residual**2 - ref.residual**2) > AGREEMENT * (1.0 + ref.residual**2):
            return i
    return len(reference) - 1


def explanation(reference: Sequence[LevelRow], levels: Sequence[LevelRow]) -> str:
    """Why a command (``levels``) may differ from the default's (``reference``): the first
    word of the default's certificate (``LevelRow.exactness``) on a level at or above the
    one where they part, as ``"level 2 (posture): weakly active rows"``; empty when the
    default's reports name none. With the two swapped: whether the other command's own
    reports say it is not a well-determined optimum there (that backend's defect, named)."""
    last = parting_level(levels, reference)
    for lv in reference[: last + 1]:
        if lv.exactness:
            return f"level {lv.priority} ({', '.join(lv.tasks)}): {lv.exactness}"
    return ""


def format_backends(rows: list[Row], note: str) -> str:
    """The backends table: per backend its median and max ms per binding step and its τ
    agreement with the default."""
    lines = [
        "\nQP backends on a pushed run (lockstep, own solve times on the binding steps)",
        f"{'solver':<12}{'median ms':>10}{'p99 ms':>9}{'max ms':>9}{'steps':>7}"
        f"{'max Δτ rel':>12}{f'> {AGREEMENT:g}':>8}{'explained':>11}{'own':>5}"
        f"{'unexplained':>13}",
    ]
    for r in rows:
        lines.append(
            f"{r.solver:<12}{r.median_us / 1e3:>10.2f}{r.p99_us / 1e3:>9.2f}"
            f"{r.max_us / 1e3:>9.2f}{r.steps:>7}{r.tau_rel_max:>12.2g}{r.tau_steps_over:>8}"
            f"{r.tau_steps_explained:>11}{r.tau_steps_own:>5}"
            f"{r.tau_steps_over - r.tau_steps_explained - r.tau_steps_own:>13}"
        )
    lines.append(note)
    lines.append(
        "explained: the default's level reports name, at or above the level where the two "
        "commands part, why its optimum is not well-determined (LevelReport.exactness); own: "
        "the default's do not, the backend's own reports do (its point is not the optimum)"
    )
    return "\n".join(lines)
