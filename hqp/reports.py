"""Per-level reports of an hqp step (``Command.levels``), built only with diagnostics on.

A level's rank and singular values are those of its rows in the null space of the levels
above (the closed-form pass, :mod:`hqp.hierarchy`): κ(J*) = σ₁/σ_rank over the kept ones, and
κ(Λ*⁻¹) = κ(J*)² as for the analytic controller. A level the inequalities keep from its
unconstrained optimum names the rows that block it: the active rows whose normal has a
positive component along the level's descent direction (moving toward the level's optimum
would push them further across their bound): level 0's rows and the bound rows of the levels
above it.

A bound task's report: ``a_ref`` the nearest point of its acceleration interval to what the
command achieves, so that its residual is how far the command leaves that interval (0 inside;
task units/s²); its level's ``active`` lists its rows at or beyond a bound.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from scenarios.command import LevelReport

from .hierarchy import reduce

_BLOCKING = 1e-6  # relative projection of a row's normal on the descent direction


def level_reports(ctrl, layout, step, red, result, x, failure, stack):
    """``(reports, active)``: level 0 first, then each task and regularization level (their
    spectra from a second closed-form pass with the singular values)."""
    spectra = reduce(step, rank_tol=ctrl.options.rank_tol, spectra=True).singular_values
    red = replace(red, singular_values=spectra)
    ineq = result.ineq if result.ineq is not None else step.ineq
    fast = result.path == "fast"
    active = () if fast or not ineq.size else ineq.active(x)
    reports = [_level_zero(ctrl, step, red, result, active, stack)]
    bound_active = _bound_active(step, x) if not fast and step.bounds.size else {}
    active = active + tuple(name for k in sorted(bound_active) for name in bound_active[k])
    delta = red.B0.T @ (x - red.x_closed)
    rows_delta = red.ineq if result.ineq is None else red.with_inequalities(ineq).ineq
    solved = len(result.levels) if result.levels else len(step.levels)
    if result.failed_level is not None and result.failed_level >= 0:
        solved = result.failed_level
    weighted = step.levels and step.levels[0].kind == "weighted"
    nv = ctrl.robot.nv
    qdd = x[:nv]
    for k, shape in enumerate(step.levels):
        if weighted:  # the stack's levels, solved together: the merged level's rank
            for terms, task_shape in zip(step.terms, step.task_levels, strict=True):
                a_ref, achieved, residuals = _values(task_shape, terms, qdd, step)
                reports.append(
                    LevelReport(
                        task_shape.priority,
                        task_shape.tasks,
                        a_ref,
                        achieved,
                        int(red.ranks[0]),
                        float("nan"),
                        float("nan"),
                        True,
                        status="solved (weighted)",
                        residuals=residuals,
                    )
                )
            break
        terms = step.terms[k] if k < len(step.terms) else ()
        if k >= solved:
            reports.append(_unsolved(shape, terms, qdd, step, k, x, failure))
            continue
        status = _status(result, k)
        report = _report(ctrl, shape, terms, qdd, red, k, status, failure, step=step, x=x)
        report.active = bound_active.get(k, ())
        exactness = _exactness(result, k)
        if exactness:
            report.note = (report.note + "; " if report.note else "") + exactness
        if shape.kind == "task" and not fast and red.has_rows(k):
            residual = red.level_cost(k, delta)
            if residual > ctrl.options.robust_tol * (1.0 + float(red.scales[k])):
                relaxed = result.blocked.relaxed.get(k)
                if relaxed is None:
                    rows = _blocking(red, rows_delta, k, delta, x, ineq, step)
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


def _exactness(result, k: int) -> str:
    """What the step's certificate (:mod:`hqp.certificate`) says about level k, when it is
    not simply exact: not certified (why), or certified but ill-determined."""
    cert = result.certificate
    level = None if cert is None else next((c for c in cert.levels if c.level == k), None)
    if level is None:
        return ""
    if level.reason:
        return (
            f"not exact: {level.reason} (KKT residual {level.residual:.2g} > {level.tolerance:.2g})"
        )
    if level.warning:
        return f"exact, {level.warning}: {level.detail}; another solver may differ below it"
    return ""


def _status(result, k: int) -> str:
    if result.path == "fast":
        return "solved (closed form)"
    if result.levels and k < len(result.levels):
        lr = result.levels[k]
        status = f"{lr.status} ({lr.method})"
    else:
        status = f"solved ({result.path})"
    if k in result.blocked.relaxed:
        status = f"blocked, relaxed ({result.path})"
    return status


def _level_zero(ctrl, step, red, result, active, stack) -> LevelReport:
    from .controller import level0_note

    ok = result.failed_level != -1
    return LevelReport(
        priority=0,
        tasks=tuple(t.name for t in stack.constraints)
        + tuple(f"contact:{c.frame}" for c in stack.contacts),
        a_ref=np.zeros(0),
        achieved=np.zeros(0),
        rank=red.rank0,
        cond_J=float("nan"),
        cond_Lambda_inv=float("nan"),
        feasible=ok,
        active=active,
        status="solved" if ok else result.failure_status,
        residuals={"equalities": red.residual0},
        note="; ".join(n for n in (level0_note(stack), _fallback_note(result)) if n),
    )


def _fallback_note(result) -> str:
    """Why the one-call solver's answer was replaced by the exact cascade's, and whether the
    hard rows hold (an infeasible certificate)."""
    notes = []
    if result.fallback:
        notes.append(f"solved by the exact cascade: {result.fallback}")
    cert = result.certificate
    if cert is not None and cert.violation > cert.feasibility_tol:
        notes.append(f"not exact: {cert.describe()}")
    return "; ".join(notes)


def _bound_active(step, x) -> dict[int, tuple[str, ...]]:
    """Per level, the names of its bound rows at or beyond a bound at x."""
    b, offsets = step.bounds, step.bound_offsets
    out: dict[int, tuple[str, ...]] = {}
    for k in range(len(offsets) - 1):
        rows = slice(offsets[k], offsets[k + 1])
        if rows.stop > rows.start:
            names = b.select(rows).active(x)
            if names:
                out[k] = names
    return out


def _reference(term, achieved, step):
    """The reference a level report shows for a term: its ``a_ref``, or for a bound task the
    nearest point of its acceleration interval to ``achieved``."""
    if not term.is_bound:
        return term.a_ref
    ref = achieved.copy()
    rows = step.task_bounds.by_task.get(term.name)
    if rows is not None:
        lower, upper = step.task_bounds.accelerations[term.name]
        ref[rows.axes] = np.clip(achieved[rows.axes], lower, upper)
    return ref


def _values(shape, terms, qdd, step=None, k=None, x=None):
    """(a_ref, achieved, residuals) of a level in its task coordinates."""
    if terms:
        parts = [t.J @ qdd + t.drift for t in terms]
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


def _report(ctrl, shape, terms, qdd, red, k, status, failure, *, step=None, x=None):
    a_ref, achieved, residuals = _values(shape, terms, qdd, step, k, x)
    rank = int(red.ranks[k])
    dim = shape.rows
    S = red.singular_values[red.offsets[k] : red.offsets[k] + dim].copy()
    if dim == 0:  # bound tasks only: no equality row to condition
        cond = float("nan")
    else:
        cond = float(S[0] / S[rank - 1]) if rank > 0 and S[rank - 1] > 0 else float("inf")
    feasible = rank == dim and (dim == 0 or cond <= ctrl.options.cond_cutoff)
    note = (
        "" if rank == dim else f"rank deficient: rank {rank} < {dim} rows in the null space above"
    )
    return LevelReport(
        priority=shape.priority,
        tasks=shape.tasks,
        a_ref=a_ref,
        achieved=achieved,
        rank=rank,
        cond_J=cond,
        cond_Lambda_inv=cond * cond,
        feasible=feasible,
        status=status,
        residuals=residuals,
        singular_values=S,
        rank_threshold=float(red.thresholds[k]),
        note=note,
    )


def _unsolved(shape, terms, qdd, step, k, x, failure) -> LevelReport:
    a_ref, achieved, residuals = _values(shape, terms, qdd, step, k, x)
    return LevelReport(
        shape.priority,
        shape.tasks,
        a_ref,
        achieved,
        0,
        float("inf"),
        float("inf"),
        False,
        (),
        "not solved",
        residuals=residuals,
        note=failure or "",
    )


def _blocking(red, rows_delta, k, delta, x, ineq, step) -> tuple[str, ...]:
    """Names of the active rows along the level's descent direction (see module doc): level
    0's rows, then the bound rows of the levels above k."""
    R = red.level_rows(k)
    d = -(R.T @ (R @ delta - red.level_targets(k)))
    G, lower, upper = red.level_bounds(k)
    if G.shape[0]:  # the gradient of the rows' squared violation
        y = G @ delta
        d -= G.T @ (np.maximum(y - upper, 0.0) - np.maximum(lower - y, 0.0))
    dn = float(np.linalg.norm(d))
    if dn == 0.0:
        return ()
    names = _along(ineq, rows_delta.C, x, d, dn) if ineq.size else []
    above = slice(0, int(step.bound_offsets[k]))
    if above.stop:
        b = step.bounds
        names += _along(b.select(above), red.bounds.C[above], x, d, dn)
    return tuple(names)


def _along(ineq, C, x, d, dn) -> list[str]:
    """Names of the rows of ``ineq`` (in x; ``C`` the same rows in δ) active at x whose
    normal points along d."""
    y = ineq.C @ x
    tol = 1e-6
    proj = (C @ d) / (np.linalg.norm(C, axis=1) * dn + 1e-300)
    with np.errstate(invalid="ignore"):
        up = (y >= ineq.upper - tol * (1.0 + np.abs(ineq.upper))) & (proj > _BLOCKING)
        lo = (y <= ineq.lower + tol * (1.0 + np.abs(ineq.lower))) & (proj < -_BLOCKING)
    names = [ineq.upper_names[i] for i in np.flatnonzero(up)]
    names += [ineq.lower_names[i] for i in np.flatnonzero(lo)]
    return names
