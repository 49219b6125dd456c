"""Per-level reports of an hqp step (``Command.levels``), built only with diagnostics on.

A task level's rank is the QP's own: that of its rows in the null space of the levels above
(the closed-form pass, :mod:`hqp.hierarchy`), with those singular values as the spectrum
its rank decision reads. Its κ(J*) and κ(Λ*⁻¹) are Sentis's (3.41–3.42), rebuilt in the
dynamically consistent metric (:mod:`hqp.conditioning`) and scaled per unit block, and its
status comes from the same classification as the analytic controller's
(:mod:`scenarios.feasibility`: solved, rank deficient by construction, or infeasible),
unless the solve overrides it (:class:`scenarios.command.LevelStatus`: blocked, relaxed,
failed). The regularization levels (Gauss energy, torques) are not tasks: no κ, never
flagged. ``LevelReport.solver`` names what solved each level (``closed_form`` on the fast
path, ``hidaqp``, or the cascade's backend per level).

A level the inequalities keep from its unconstrained optimum names the rows that block it:
the active rows whose normal has a positive component along the level's descent direction
(moving toward the level's optimum would push them further across their bound): level 0's
rows and the bound rows of the levels above it.

A bound task's report: ``a_ref`` the nearest point of its acceleration interval to what the
command achieves, so that its residual is how far the command leaves that interval (0 inside;
task units/s²); its level's ``active`` lists its rows at or beyond a bound.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np

from scenarios.command import LevelReport, LevelStatus
from scenarios.feasibility import assess

from .certificate import INFEASIBLE
from .conditioning import PrioritizedSpaces
from .families import enforcement
from .hierarchy import reduce
from .inequalities import Inequalities, reached, stacked_labels
from .robust import beyond

_BLOCKING = 1e-6  # relative projection of a row's normal on the descent direction
_NAN = float("nan")


@dataclass(frozen=True)
class ReportInputs:
    """What the reports read besides the step and its solve.

    Attributes:
        M: The joint-space inertia matrix at the state (the dynamically consistent metric of
            :class:`hqp.conditioning.PrioritizedSpaces`).
        nv: The number of velocity coordinates (q̈ is ``x[:nv]``).
        rank_tol: ``HQPOptions.rank_tol``.
        robust_tol: ``HQPOptions.robust_tol`` (a level beyond it is reported blocked).
        cond_cutoff: ``HQPOptions.cond_cutoff``.
        backend: The name of the cascade's per-level QP backend.
    """

    M: np.ndarray
    nv: int
    rank_tol: float
    robust_tol: float
    cond_cutoff: float
    backend: str


def level_reports(inputs: ReportInputs, step, red, result, x, failure, stack):
    """``(reports, active)``: level 0 first, then each task and regularization level (their
    spectra from a second closed-form pass with the singular values)."""
    spectra = reduce(step, rank_tol=inputs.rank_tol, spectra=True).singular_values
    red = replace(red, singular_values=spectra)
    ineq = result.ineq if result.ineq is not None else step.ineq
    fast = result.path == "fast"
    active = () if fast or not ineq.size else ineq.active(x)
    reports = [_level_zero(inputs, step, red, result, active, stack)]
    bound_active = {} if fast else _bound_active(step, x)
    active = active + tuple(name for k in sorted(bound_active) for name in bound_active[k])
    delta = red.B0.T @ (x - red.x_closed)
    rows_delta = red.ineq if result.ineq is None else red.with_inequalities(ineq).ineq
    solved = len(result.levels) if result.levels else len(step.levels)
    if result.failed_level is not None and result.failed_level >= 0:
        solved = result.failed_level
    weighted = step.levels and step.levels[0].kind == "weighted"
    nv = inputs.nv
    qdd = x[:nv]
    spaces = PrioritizedSpaces(inputs.M, red.B0, step.T, rank_tol=inputs.rank_tol)
    for k, shape in enumerate(step.levels):
        if weighted:  # the stack's levels, solved together: the merged level's rank
            for terms, task_shape in zip(step.terms, step.task_levels, strict=True):
                a_ref, achieved, residuals = _values(task_shape, terms, qdd, step, x=x)
                reports.append(
                    LevelReport(
                        task_shape.priority,
                        task_shape.tasks,
                        a_ref,
                        achieved,
                        int(red.ranks[0]),
                        _NAN,
                        _NAN,
                        True,
                        status=LevelStatus.FAILED if failure else LevelStatus.SOLVED,
                        solver=_path_solver(inputs, result),
                        residuals=residuals,
                        note="weighted: the stack's levels solved together in one QP",
                    )
                )
            break
        terms = step.terms[k] if k < len(step.terms) else ()
        report = _report(inputs, shape, terms, qdd, red, k, spaces, stack, step=step, x=x)
        _outcome(report, inputs, result, k, solved, failure)
        report.active = bound_active.get(k, ())
        report.exactness, exactness = _exactness(result, k)
        if exactness:
            report.note = (report.note + "; " if report.note else "") + exactness
        if shape.kind == "task" and not fast and k < solved and red.has_rows(k):
            residual = red.level_cost(k, delta)
            if beyond(residual, float(red.scales[k]), inputs.robust_tol):
                relaxed = result.blocked.relaxed.get(k)
                if relaxed is None:
                    rows = _blocking(red, rows_delta, k, delta, x, ineq, step)
                    report.status = LevelStatus.BLOCKED
                else:  # read where it was blocked: the relaxed point is inside its box
                    at = result.blocked.strict_x
                    at_delta = red.B0.T @ (at - red.x_closed)
                    rows = _blocking(red, rows_delta, k, at_delta, at, ineq, step)
                report.blocked_by = rows
                report.note = (report.note + "; " if report.note else "") + (
                    f"level {shape.priority} ({', '.join(shape.tasks)}): residual "
                    f"{residual:.3g} beyond its unconstrained optimum"
                    + (
                        f" (relaxed by ±{relaxed:.3g} per row, robust hierarchy)"
                        if relaxed is not None
                        else ""
                    )
                    + (f", blocked by {', '.join(rows)}" if rows else "")
                )
        reports.append(report)
    return reports, active


def _exactness(result, k: int) -> tuple[str, str]:
    """``(word, note)``: what the step's certificate (:mod:`hqp.certificate`) says about
    level k when it is not simply exact — not certified (its reason, ``REASONS``), or
    certified but ill-determined (its warning, ``WARNINGS``) — and the sentence for the
    report's note; empty when it is exact and well-determined."""
    cert = result.certificate
    level = None if cert is None else next((c for c in cert.levels if c.level == k), None)
    if level is None:
        return "", ""
    if level.reason:
        return level.reason, (
            f"not exact: {level.reason} (KKT residual {level.residual:.2g} > {level.tolerance:.2g})"
        )
    if level.warning:
        return level.warning, (
            f"exact, {level.warning}: {level.detail}; another solver may differ below it"
        )
    return "", ""


_QP_METHOD = re.compile(r"qp(?: \((?:fallback )?(\S+)\))?(?: \+ (\S+) refinement)?")


def _solver(inputs, method: str) -> str:
    """The solver of a cascade level from its method (:class:`hqp.results.LevelResult`):
    ``closed_form``, ``active_set_guess``, ``active_set`` (the exact active-set method,
    :mod:`hqp.active_set`, from the levels above's point, the last step's or a hint), or
    the QP backend's name (``proxqp+quadprog`` for a backend's point refined by the exact
    fallback)."""
    if method == "closed_form":
        return method
    if method == "active-set guess":
        return "active_set_guess"
    if method.startswith("active set"):
        return "active_set"
    match = _QP_METHOD.fullmatch(method.replace(" (relaxed retry)", ""))
    if match is None:
        return method
    backend = match.group(1) or inputs.backend
    return f"{backend}+{match.group(2)}" if match.group(2) else backend


def _path_solver(inputs, result) -> str:
    """What solved a step's hierarchy as a whole: ``closed_form`` (the fast path, and the
    equality-only fallback), the one-call solver (``hidaqp``) or the cascade's backend."""
    if result.path in ("fast", "fallback"):
        return "closed_form"
    if result.path in ("cascade", "relaxed"):
        return inputs.backend
    return result.path


def _outcome(report: LevelReport, inputs, result, k: int, solved: int, failure) -> None:
    """What the solve did to level k: its solver, iterations and time, and the status it
    imposes (failed, relaxed) over the structural one."""
    if k >= solved:
        report.status, report.solver = LevelStatus.FAILED, ""
        report.note = (report.note + "; " if report.note else "") + (failure or "not solved")
        return
    if result.levels and k < len(result.levels):
        lr = result.levels[k]
        report.solver = _solver(inputs, lr.method)
        report.iterations, report.solve_time = lr.iterations, lr.time
        if lr.status.startswith("degraded"):  # a regularization QP failed: point kept
            report.status = LevelStatus.FAILED
            report.note = (report.note + "; " if report.note else "") + lr.status
    else:
        report.solver = _path_solver(inputs, result)
    if k in result.blocked.relaxed:
        report.status = LevelStatus.RELAXED


def _level_zero(inputs, step, red, result, active, stack) -> LevelReport:
    ok = result.failed_level != -1
    if ok:
        status = LevelStatus.SOLVED
    else:  # relaxed by its least violation (hqp.relax), or the equality-only fallback
        status = LevelStatus.RELAXED if result.path == "relaxed" else LevelStatus.FAILED
    note = "; ".join(f"{u.name}: {u.reason}" for u in enforcement(stack.constraints).unenforced)
    if not ok:
        note = "; ".join(n for n in (result.failure_status, note) if n)
    return LevelReport(
        priority=0,
        tasks=tuple(t.name for t in stack.constraints)
        + tuple(f"contact:{c.frame}" for c in stack.contacts),
        a_ref=np.zeros(0),
        achieved=np.zeros(0),
        rank=red.rank0,
        cond_J=_NAN,
        cond_Lambda_inv=_NAN,
        feasible=ok,
        active=active,
        status=status,
        solver=_path_solver(inputs, result),
        residuals={"equalities": red.residual0},
        note="; ".join(n for n in (note, _fallback_note(result)) if n),
        exactness=INFEASIBLE if _infeasible(result.certificate) else "",
    )


def _infeasible(cert) -> bool:
    """Whether a certificate finds the hard rows violated beyond its tolerance."""
    return cert is not None and cert.violation > cert.feasibility_tol


def _fallback_note(result) -> str:
    """Why the one-call solver's answer was replaced by the exact cascade's, and whether the
    hard rows hold (an infeasible certificate)."""
    notes = []
    if result.fallback:
        notes.append(f"solved by the exact cascade: {result.fallback}")
    cert = result.certificate
    if _infeasible(cert):
        notes.append(f"not exact: {cert.describe()}")
    return "; ".join(notes)


def _bound_active(step, x) -> dict[int, tuple[str, ...]]:
    """Per level, the names of its soft rows at or beyond a bound at x."""
    out: dict[int, tuple[str, ...]] = {}
    for k, soft in enumerate(step.soft):
        if soft.size and (names := soft.active(x)):
            out[k] = names
    return out


def _reference(term, achieved, step):
    """The reference a level report shows for a term: its ``a_ref``, or for a bound task the
    nearest point of its acceleration interval to ``achieved``."""
    if not term.is_bound:
        return term.a_ref
    family = step.task_families.get(term.name)
    return achieved.copy() if family is None else family.reference(achieved)


def _values(shape, terms, qdd, step=None, k=None, x=None):
    """(a_ref, achieved, residuals) of a level in its task coordinates."""
    if terms:
        wrenches = step.wrenches(x) if any(t.forces is not None for t in terms) else {}
        parts = [_value(t, qdd, wrenches) for t in terms]
        refs = [_reference(t, p, step) for t, p in zip(terms, parts, strict=True)]
        achieved = np.concatenate(parts)
        a_ref = np.concatenate(refs)
        residuals = {
            t.name: float(np.linalg.norm(p - r)) for t, p, r in zip(terms, parts, refs, strict=True)
        }
        return a_ref, achieved, residuals
    rows = slice(step.offsets[k], step.offsets[k + 1])
    achieved = step.A[rows] @ x
    a_ref = step.b[rows].copy()
    return a_ref, achieved, {shape.tasks[0]: float(np.linalg.norm(achieved - a_ref))}


def _value(term, qdd, wrenches):
    """A task's achieved value: ``J q̈ + J̇v``, or for a force task its rows on the contact
    wrenches (N; its goal when its contacts are not in force: it asked for nothing)."""
    if term.forces is not None and not all(frame in wrenches for frame, _ in term.forces):
        return term.a_ref.copy()
    return term.value(qdd, wrenches)


def _report(inputs, shape, terms, qdd, red, k, spaces, stack, *, step=None, x=None):
    """Level k's report from its structure (:func:`scenarios.feasibility.assess` for a task
    level; a regularization level is never flagged); the solve's outcome comes after."""
    a_ref, achieved, residuals = _values(shape, terms, qdd, step, k, x)
    rank = int(red.ranks[k])
    dim = shape.rows
    S = red.singular_values[red.offsets[k] : red.offsets[k] + dim].copy()
    report = LevelReport(
        priority=shape.priority,
        tasks=shape.tasks,
        a_ref=a_ref,
        achieved=achieved,
        rank=rank,
        cond_J=_NAN,
        cond_Lambda_inv=_NAN,
        feasible=True,
        residuals=residuals,
        singular_values=S,
        rank_threshold=float(red.thresholds[k]),
        regularization=shape.kind != "task",
    )
    if report.regularization:
        return report
    rows = [t for t in terms if not t.is_bound and t.forces is None]
    forces = sum(t.dim for t in terms if t.forces is not None)
    if forces and not rows:
        return _force_verdict(report, forces)
    # The force rows act on the contact-force variables, independent of the motion rows:
    # they take as many directions of the level's rank as they have rows.
    rank = max(rank - forces, 0)
    J = np.vstack([t.J for t in rows]) if rows else np.zeros((0, inputs.nv))
    blocks = tuple(b for t in rows for b in stack.task(t.name).unit_blocks)
    cond = spaces.level(J, rank, blocks)
    verdict = assess(
        rows=dim - forces,
        rank=rank,
        available=cond.available,
        kappa=cond.cond_Lambda_inv,
        cutoff=inputs.cond_cutoff,
        supports_remove=spaces.removed,
        above=cond.above,
        operational=not all(stack.task(t.name).joint_space for t in rows),
    )
    report.cond_J, report.cond_Lambda_inv = cond.cond_J, cond.cond_Lambda_inv
    report.feasible, report.status, report.note = verdict.feasible, verdict.status, verdict.note
    report.available = cond.available
    return report


def _force_verdict(report: LevelReport, rows: int) -> LevelReport:
    """A level of force tasks only (:mod:`scenarios.tasks.forces`): feasible when the levels
    above leave its rows their directions (rank = rows); a row the motion decides (e.g. the
    sum of two soles' moments about the line through them) makes it infeasible."""
    if report.rank < rows:
        report.feasible, report.status = False, LevelStatus.INFEASIBLE
        report.note = f"force rows: rank {report.rank} of {rows} (the motion decides the others)"
    return report


def _blocking(red, rows_delta, k, delta, x, ineq, step) -> tuple[str, ...]:
    """Names of the active rows along the level's descent direction (see module doc): level
    0's rows, then the bound rows of the levels above k."""
    R = red.level_rows(k)
    d = -(R.T @ (R @ delta - red.level_targets(k)))
    soft = red.soft[k]
    if soft.size:  # the gradient of the rows' squared violation
        y = soft.C @ delta
        d -= soft.C.T @ (np.maximum(y - soft.upper, 0.0) - np.maximum(soft.lower - y, 0.0))
    dn = float(np.linalg.norm(d))
    if dn == 0.0:
        return ()
    names = _along(ineq, rows_delta.C, x, d, dn) if ineq.size else []
    above = [j for j in range(k) if step.soft[j].size]
    if above:  # as one set of rows: their upper names, then their lower names
        parts = [step.soft[j] for j in above]
        rows_x = Inequalities(
            np.vstack([p.C for p in parts]),
            np.concatenate([p.lower for p in parts]),
            np.concatenate([p.upper for p in parts]),
            *stacked_labels(parts),
        )
        names += _along(rows_x, np.vstack([red.soft[j].C for j in above]), x, d, dn)
    return tuple(names)


def _along(ineq, C, x, d, dn) -> list[str]:
    """Names of the rows of ``ineq`` (in x; ``C`` the same rows in δ) active at x whose
    normal points along d."""
    y = ineq.C @ x
    tol = 1e-6
    proj = (C @ d) / (np.linalg.norm(C, axis=1) * dn + 1e-300)
    at_up, at_lo = reached(y, ineq.lower, ineq.upper, tol)
    up = at_up & (proj > _BLOCKING)
    lo = at_lo & (proj < -_BLOCKING)
    names = [ineq.upper_names[i] for i in np.flatnonzero(up)]
    names += [ineq.lower_names[i] for i in np.flatnonzero(lo)]
    return names
