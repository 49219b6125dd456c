"""The comparison report: one self-contained HTML file (images embedded; layout in the
Jinja2 template ``compare/templates/report.html.j2``) and a Markdown summary, written to
``reports/<scenario>/`` by default."""

from __future__ import annotations

import base64
import sys
from dataclasses import dataclass, field
from pathlib import Path

import jinja2

from scenarios.errors import RenderingUnavailable

from . import plots
from .harness import Run
from .keyframes import Target, keyframes
from .metrics import LIMIT_TOLERANCE, TASK_UNITS, pair_verdict
from .timeline import events


def _b64(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode()


def _verdict_rows(summary: dict) -> list[list[str]]:
    rows = []
    for p in summary["pairs"]:
        per_run = p.get("per_run", {})
        steps = " + ".join(str(r["steps_compared"]) for r in per_run.values()) or "0"
        a, b = p["controllers"]
        dt = p["max_dtau_expected_equal"]
        dq = p["max_dqdd_expected_equal"]
        verdict = (
            "AGREE"
            if p["disagree"] == 0 and p["expected_equal_steps"]
            else ("DISAGREE" if p["disagree"] else "not comparable")
        )
        reasons = ", ".join(f"{r} ×{n}" for r, n in list(p["reasons"].items())[:4]) or "—"
        rows.append(
            [
                f"{a} vs {b}",
                verdict,
                steps,
                str(p["expected_equal_steps"]),
                str(p["agree"]),
                str(p["disagree"]),
                "—" if dt is None else f"{dt:.1e}",
                "—" if dq is None else f"{dq:.1e}",
                reasons,
            ]
        )
    return rows


def _worst(tasks: dict, unit: str) -> str:
    """The task with the largest RMS error in ``unit`` (m or rad; a pose counts in both)."""
    rated = []
    for name, v in tasks.items():
        if v.get("unit") == unit and v.get("rms_error") is not None:
            rated.append((v["rms_error"], name))
        if v.get("unit_angular") == unit and v.get("rms_error_angular") is not None:
            rated.append((v["rms_error_angular"], name))
    if not rated:
        return "—"
    value, name = max(rated)
    return f"{name} {value:.3g}"


def _controller_rows(summary: dict) -> list[list[str]]:
    rows = []
    for name, c in summary["controllers"].items():
        st = c["solve_time_us"]
        rows.append(
            [
                name,
                _run_cell(c),
                _worst(c["tasks"], "m"),
                _worst(c["tasks"], "rad"),
                _fmt(c["max_friction_usage_predicted"]),
                _fmt(c["max_friction_usage_measured"]),
                _fmt(c["max_torsion_usage_predicted"]),
                _fmt(c["max_torsion_usage_measured"]),
                _fmt(c["max_torque_usage"]),
                f"{c['joint_limit_violations']['count']} ({c['joint_limit_violations']['max']:.3g})",
                "—"
                if st["median"] is None
                else f"{st['median']:.0f} / {st['p90']:.0f} / {st['max']:.0f}",
            ]
        )
    return rows


SOLVER_HEADER = [
    "controller",
    "QP solver",
    "how the hierarchy is solved",
    "solver settings",
    "settings",
    "enforces",
    "does not enforce",
]
SOLVER_NOTE = (
    "The backend and settings each controller ran with (summary.json: solver, method, "
    "solver_settings, settings); settings lists the hierarchy and the options that differ "
    "from the controller's defaults. Which of the stack's constraint items each enforces, and "
    "why not the others (summary.json: enforced, unenforced)."
)


def _setting(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _settings_cell(values: dict) -> str:
    return ", ".join(f"{k}={_setting(v)}" for k, v in values.items())


def _solver_rows(runs: list[Run]) -> list[list[str]]:
    """One row per controller: its QP solver, method and settings (:class:`ControllerSetup`)."""
    rows = []
    for name, track in runs[0].tracks.items():
        setup = track.setup
        if setup is None:
            continue
        shown = {k: v for k, v in setup.settings.items() if k == "hierarchy"} | setup.changed()
        rows.append(
            [
                name,
                setup.solver or "none (closed form)",
                setup.method,
                _settings_cell(setup.solver_settings) or "none",
                _settings_cell(shown) or "defaults",
                *_enforcement_cells(setup.enforcement),
            ]
        )
    return rows


def _enforcement_cells(enforcement) -> list[str]:
    """The enforced items' names, and the others with their reasons (``—`` when unknown)."""
    if enforcement is None:
        return ["—", "—"]
    unenforced = "; ".join(f"{u.name}: {u.reason}" for u in enforcement.unenforced)
    return [", ".join(enforcement.enforced) or "none", unenforced or "none"]


def _claim_rows(summary: dict) -> list[list[str]]:
    rows = []
    for c in summary.get("claims", ()):
        verdict = {True: "holds", False: "FAILS", None: "n/a"}[c["holds"]]
        measured = c["measured"]
        if isinstance(measured, list):
            shown = " → ".join(str(m) for m in measured) or "—"
        elif isinstance(measured, bool):
            shown = "yes" if measured else "no"
        else:
            shown = _fmt(measured)
        claim = c["claim"] + (" (implicit)" if c.get("implicit") else "")
        rows.append([claim, c["controller"], c["expected"], shown, verdict, c["detail"]])
    return rows


RESIDUAL_CAPTION = (
    "How far each task level is from its reference acceleration, in its own units (mixed "
    "m/s² and rad/s² for a level of several tasks); values under {floor:g} are drawn at "
    "{floor:g}. A level below a full-rank one has no room and keeps its residual."
)
BLOCKED_NOTE = (
    "Steps where a level could not reach its unconstrained optimum under the inequalities "
    "(the robust hierarchy relaxes it, the strict one leaves the residual), its largest "
    "residual ‖J q̈ + J̇ v − a_ref‖ (the level's units), and how many of those steps each row "
    "family blocked it."
)
BLOCKED_HEADER = ["controller", "level", "steps blocked", "max residual", "blocking rows"]


def _blocked_rows(summary: dict) -> list[list[str]]:
    """One row per (controller, level) the inequalities kept from its optimum."""
    rows = []
    for name, c in summary["controllers"].items():
        steps = c["steps"]
        for priority, entry in c.get("blocked_levels", {}).items():
            families = ", ".join(f"{f} ×{n}" for f, n in entry["families"].items())
            rows.append(
                [
                    name,
                    f"{priority} ({', '.join(entry['tasks'])})",
                    f"{entry['steps']} of {steps}",
                    _fmt(entry["max_residual"]),
                    families or "—",
                ]
            )
    return rows


def _md_blocked(summary: dict) -> list[str]:
    rows = _blocked_rows(summary)
    if not rows:
        return []
    return ["## Blocked levels", "", BLOCKED_NOTE, "", _md_table(BLOCKED_HEADER, rows), ""]


def _md_levels(summary: dict) -> list[str]:
    rows = _level_rows(summary)
    if not rows:
        return []
    return ["## Levels", "", LEVELS_NOTE, "", _md_table(LEVELS_HEADER, rows), ""]


CONTACT_HEADER = [
    "controller",
    "contact",
    "kind",
    "normal force measured / commanded (N, mean)",
    "share of the weight measured / commanded",
    "|f measured − f commanded| (N, RMS / max)",
]
CONTACT_NOTE = (
    "Every contact (hands included) while it is in force: MuJoCo's contact force on the "
    "contact's link (the sum over its geoms' contacts, world frame) against the force the "
    "controller commanded, normal components along the contact's normal."
)


def _contact_rows(summary: dict) -> list[list[str]]:
    rows = []
    for name, c in summary["controllers"].items():
        for frame, f in c.get("contact_forces", {}).items():
            if f is None:
                continue
            rows.append(
                [
                    name,
                    frame,
                    f["kind"],
                    f"{f['normal_measured_mean']:.1f} / {f['normal_commanded_mean']:.1f}",
                    f"{f['share_measured_mean']:.3f} / {f['share_commanded_mean']:.3f}",
                    f"{f['difference_rms']:.2f} / {f['difference_max']:.2f}",
                ]
            )
    return rows


INTERNAL_HEADER = [
    "controller",
    "contacts (a, b)",
    "squeeze measured / commanded (N, mean)",
    "|measured − commanded| (N, RMS / max)",
]
INTERNAL_NOTE = (
    "The internal force between each pair of contacts in force together: the squeeze "
    "½ eᵀ(f_a − f_b), e the unit vector from b's frame origin to a's (positive: the robot "
    "presses them toward each other), of MuJoCo's contact forces against the commanded ones."
)


def _internal_rows(summary: dict) -> list[list[str]]:
    return [
        [
            name,
            ", ".join(f["contacts"]),
            f"{f['squeeze_measured_mean']:.2f} / {f['squeeze_commanded_mean']:.2f}",
            f"{f['difference_rms']:.3f} / {f['difference_max']:.3f}",
        ]
        for name, c in summary["controllers"].items()
        for f in c.get("internal_forces", ())
    ]


def _md_contacts(rows: list[list[str]], internal: list[list[str]]) -> list[str]:
    out = []
    if rows:
        out += ["### Contact forces", "", CONTACT_NOTE, "", _md_table(CONTACT_HEADER, rows), ""]
    if internal:
        out += ["### Internal forces", "", INTERNAL_NOTE, ""]
        out += [_md_table(INTERNAL_HEADER, internal), ""]
    return out


def _md_solvers(rows: list[list[str]]) -> list[str]:
    if not rows:
        return []
    return ["### Solvers and settings", "", SOLVER_NOTE, "", _md_table(SOLVER_HEADER, rows), ""]


def _claims_line(summary: dict) -> str:
    claims = summary.get("claims", ())
    failed = sum(c["holds"] is False for c in claims)
    held = sum(c["holds"] is True for c in claims)
    skipped = len(claims) - failed - held
    text = f"{held} of {len(claims)} claims hold"
    if failed:
        text += f", {failed} FAIL"
    if skipped:
        text += f", {skipped} not applicable to this run"
    return text + "."


def _run_cell(c: dict) -> str:
    """How the run ended; a fall says whether the scenario means it."""
    if not c["fall_time"]:
        return c["end"]
    meant = "meant to" if c["fall_meant"] else "not meant to"
    return f"{c['end']} at {c['fall_time']:.2f} s ({meant})"


def _fmt(x) -> str:
    if x is None:
        return "—"
    if isinstance(x, str):
        return x
    return f"{x:.3g}"


CONTROLLER_HEADER = [
    "controller",
    "run",
    "worst task RMS error [m]",
    "worst task RMS error [rad]",
    "max friction usage (pred.)",
    "max friction usage (MuJoCo)",
    "max torsion usage (pred.)",
    "max torsion usage (MuJoCo)",
    "max |τ|/τmax",
    f"steps beyond a joint limit by > {LIMIT_TOLERANCE:g} rad (max excess, rad)",
    "solve µs median / p90 / max",
]
CLAIM_HEADER = ["claim", "controller", "expected", "measured", "verdict", "where / why"]
VERDICT_HEADER = [
    "pair",
    "verdict",
    "steps compared (per run)",
    "expected equal",
    "agree",
    "disagree",
    "max Δτ (eq.)",
    "max Δq̈ (eq.)",
    "reasons not expected equal",
]


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    def cells(r: list[str]) -> str:
        return "| " + " | ".join(c.replace("|", "\\|") for c in r) + " |"

    lines = [cells(header), "|" + "---|" * len(header)]
    lines += [cells(r) for r in rows]
    return "\n".join(lines)


@dataclass(frozen=True)
class Figure:
    """A plot of the HTML report: its title, the PNG as a ``data:`` URI, a caption."""

    title: str
    src: str  # data: URI of the PNG
    caption: str = ""


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("compare", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
    )


KAPPA_CAPTION = (
    "κ(J*) of each level's prioritized Jacobian (eq. 3.41), rows scaled per unit block (a "
    "task, or a pose's linear and angular rows: the thesis's κ for a level of one unit, "
    "independent of the units otherwise), clipped at {kmax:g}. Both controllers apply the "
    "scenario's cutoff {cutoff:g} to κ(Λ*⁻¹) (eq. 3.42, the thesis's choice) of a level with "
    "every row, so a level may be flagged (×) below the line; a level that lost a direction "
    "it should have (a singular Jacobian, a conflict with the supports or the levels above) "
    "is flagged whatever its κ, and one rank deficient by construction (a whole-body posture "
    "below the supports and higher levels) is not. Levels with rank 0 and hqp's "
    "regularization levels (not tasks) have no κ and are not plotted."
)
LEVELS_NOTE = (
    "Per controller and level, over the steps of its run: how many steps ended in each "
    "status (solved; rank_deficient: fewer directions than rows by construction; infeasible: "
    "a lost direction or κ(Λ*⁻¹) beyond the cutoff; blocked / relaxed by inequalities; "
    "failed), the steps flagged infeasible, the largest κ(Λ*⁻¹) and what solved the level."
)
LEVELS_HEADER = [
    "controller",
    "level",
    "steps by status",
    "steps infeasible",
    "max κ(Λ*⁻¹)",
    "solved by",
]


def _level_rows(summary: dict) -> list[list[str]]:
    """One row per (controller, level): its statuses, flags, κ and solvers over the run."""
    rows = []
    for name, c in summary["controllers"].items():
        for priority, entry in c.get("levels", {}).items():
            kind = " (regularization)" if entry["regularization"] else ""
            rows.append(
                [
                    name,
                    f"{priority} ({', '.join(entry['tasks'])}){kind}",
                    ", ".join(f"{s} ×{n}" for s, n in entry["status"].items()),
                    f"{entry['infeasible_steps']} of {entry['steps']}",
                    _fmt(entry["max_cond_Lambda_inv"]),
                    ", ".join(f"{s} ×{n}" for s, n in entry["solvers"].items()),
                ]
            )
    return rows


def _notes(summary: dict, runs: list[Run]) -> list[str]:
    scenario = runs[0].scenario
    c = next(iter(summary["controllers"].values()))
    units = ", ".join(f"{k} {v}" for k, v in TASK_UNITS.items())
    marks = events(runs)
    shown = (
        ["Events marked on the time plots: " + "; ".join(e.describe() for e in marks) + "."]
        if marks
        else []
    )
    return [
        *shown,
        f"Task errors in the task's unit ({units}); a pose's position part counts in m, its "
        "orientation part in rad.",
        f"Friction and torsion usage over loaded steps only: a contact is loaded when its "
        f"normal force exceeds {c['loaded_force']:.3g} N (1 % of the robot's weight).",
        f"Joint-limit violations count steps where a joint is beyond its limit by more than "
        f"{LIMIT_TOLERANCE:g} rad; the largest excess is in parentheses, tolerance or not.",
        f"dt = {scenario.dt} s, duration = {scenario.duration} s, tolerance = "
        f"{scenario.tolerance:g}, κ cutoff = {scenario.cond_cutoff:g}.",
    ]


def _figures(runs: list[Run], summary: dict) -> list[Figure]:
    scenario = runs[0].scenario
    controllers = list(summary["controllers"])
    verdicts = []
    if len(controllers) >= 2:
        a, b = controllers[:2]
        verdicts = [(r.driver, pair_verdict(r, a, b, tolerance=scenario.tolerance)) for r in runs]
    if not any(r.steps for r in runs):
        return []  # nothing was simulated (a controller failed at the first step)
    out = []
    tracking = plots.task_tracking(runs)
    if tracking is not None:
        out.append(Figure("Task tracking", _b64(tracking)))
    if verdicts:
        out.append(
            Figure(
                "Differences between controllers",
                _b64(plots.differences(verdicts, runs)),
                "Δτ / max(1, |τ|∞) and |Δq̈|∞ per step; green: steps expected equal.",
            )
        )
    out.append(
        Figure(
            "Conditioning per level",
            _b64(plots.conditioning(runs, scenario.cond_cutoff)),
            KAPPA_CAPTION.format(kmax=plots.KAPPA_MAX, cutoff=scenario.cond_cutoff),
        )
    )
    out.append(
        Figure(
            "Level residuals",
            _b64(plots.level_residuals(runs)),
            RESIDUAL_CAPTION.format(floor=plots.RESIDUAL_FLOOR),
        )
    )
    contact_fig = plots.contacts(runs)
    if contact_fig is not None:
        out.append(Figure("Contacts: friction and centre of pressure", _b64(contact_fig)))
    out.append(
        Figure(
            "Centroidal angular momentum and support", _b64(plots.centroidal(runs)), _peaks(summary)
        )
    )
    out.append(Figure("Joint limits and torques", _b64(plots.limits(runs))))
    out.append(Figure("Solve times", _b64(plots.solve_times(runs))))
    return out


def _peaks(summary: dict) -> str:
    """The caption of the centroidal figure: each controller's peak |L| and support usage."""
    parts = []
    for name, c in summary["controllers"].items():
        L, s = c["angular_momentum"], c["support_usage"]
        if L["max_norm"] is not None:
            parts.append(
                f"{name}: peak |L| {L['max_norm']:.3g} {L['unit']} at {L['time_of_max']:.2f} s, "
                f"support usage ZMP {_fmt(s['max_zmp'])}, friction {_fmt(s['max_friction'])}"
            )
    return "; ".join(parts) + (
        ". Usage above 1: the COG acceleration is reached only by angular momentum or a "
        "vertical acceleration (scenarios.support)."
    )


def top_tables(summary: dict) -> list[dict]:
    """Tables shown above the verdict: ``{title, note, header, rows}`` — the claims, and the
    levels the inequalities blocked when there are any."""
    tables = [
        {
            "title": "Claims",
            "note": _claims_line(summary),
            "header": CLAIM_HEADER,
            "rows": _claim_rows(summary),
        }
    ]
    blocked = _blocked_rows(summary)
    if blocked:
        tables.append(
            {
                "title": "Blocked levels",
                "note": BLOCKED_NOTE,
                "header": BLOCKED_HEADER,
                "rows": blocked,
            }
        )
    levels = _level_rows(summary)
    if levels:
        tables.append(
            {"title": "Levels", "note": LEVELS_NOTE, "header": LEVELS_HEADER, "rows": levels}
        )
    return tables


def write_report(
    runs: list[Run], summary: dict, out_dir: str | Path, *, render: bool = True
) -> tuple[Path, Path]:
    """Write ``report.html`` and ``summary.md`` into ``out_dir``; returns their paths.
    Keyframes are left out, with a note, when MuJoCo cannot render here."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    page = _page(runs, summary)
    md_path = out / "summary.md"
    md_path.write_text(_markdown(page, summary))
    html_path = out / "report.html"
    html_path.write_text(_html(page, runs, summary, _rendered_keyframes(runs, render)))
    return html_path, md_path


@dataclass(frozen=True)
class _Page:
    """What both files of the report show: the title, the scenario's text and the tables'
    rows, each built once."""

    title: str
    description: str
    intent: str  # what the scenario is meant to show, when that is a difference or a fall
    verdict_rows: list[list[str]]
    controller_rows: list[list[str]]
    notes: list[str]
    claim_rows: list[list[str]]
    solver_rows: list[list[str]]
    contact_rows: list[list[str]]
    internal_rows: list[list[str]]


def _page(runs: list[Run], summary: dict) -> _Page:
    """The report's title, text and table rows from the runs and their summary."""
    scenario = runs[0].scenario
    expect = summary["expect"]
    intent = ""
    if not expect["equivalence"] or expect["fall"]:
        intent = "This scenario is meant to show: " + (expect["reason"] or "a difference") + "."
    return _Page(
        title=f"{scenario.name} — {summary['robot']}, {summary['mode']} mode",
        description=scenario.description,
        intent=intent,
        verdict_rows=_verdict_rows(summary),
        controller_rows=_controller_rows(summary),
        notes=_notes(summary, runs),
        claim_rows=_claim_rows(summary),
        solver_rows=_solver_rows(runs),
        contact_rows=_contact_rows(summary),
        internal_rows=_internal_rows(summary),
    )


def _markdown(page: _Page, summary: dict) -> str:
    """The text of ``summary.md``."""
    md = [
        f"# {page.title}",
        "",
        page.description,
        "",
        page.intent,
        "",
        "## Claims",
        "",
        _claims_line(summary),
        "",
        _md_table(CLAIM_HEADER, page.claim_rows) if page.claim_rows else "(no claims)",
        "",
        *_md_blocked(summary),
        *_md_levels(summary),
        "## Verdict",
        "",
        _md_table(VERDICT_HEADER, page.verdict_rows)
        if page.verdict_rows
        else "(one controller only)",
        "",
        "## Controllers",
        "",
        _md_table(CONTROLLER_HEADER, page.controller_rows),
        "",
        *_md_contacts(page.contact_rows, page.internal_rows),
        *_md_solvers(page.solver_rows),
        *[f"{n}" for n in page.notes],
        "",
        "Full report: report.html",
    ]
    return "\n".join(md) + "\n"


@dataclass(frozen=True)
class _Keyframes:
    """The keyframe renders (PNG) per run, the targets drawn on them, and why there are
    none (``note``) when MuJoCo could not render here."""

    frames: dict[str, list[bytes]] = field(default_factory=dict)
    marked: list[Target] = field(default_factory=list)
    note: str = ""


def _rendered_keyframes(runs: list[Run], render: bool) -> _Keyframes:
    """The runs' keyframes (none when not ``render``); a warning on stderr, and the note,
    when rendering is unavailable."""
    if not render:
        return _Keyframes()
    try:
        frames, marked = keyframes(runs)
    except RenderingUnavailable as err:
        note = f"Keyframes not rendered: {err}"
        print(f"crosswbc: warning: {note}", file=sys.stderr)
        return _Keyframes(note=note)
    return _Keyframes(frames, marked)


def _html(page: _Page, runs: list[Run], summary: dict, shots: _Keyframes) -> str:
    """The text of ``report.html`` (template ``report.html.j2``, images embedded)."""
    return (
        _environment()
        .get_template("report.html.j2")
        .render(
            title=page.title,
            description=page.description,
            intent=page.intent,
            top_tables=top_tables(summary),
            verdict_header=VERDICT_HEADER,
            verdict_rows=page.verdict_rows,
            controller_header=CONTROLLER_HEADER,
            controller_rows=page.controller_rows,
            contact_note=CONTACT_NOTE,
            contact_header=CONTACT_HEADER,
            contact_rows=page.contact_rows,
            internal_note=INTERNAL_NOTE,
            internal_header=INTERNAL_HEADER,
            internal_rows=page.internal_rows,
            solver_note=SOLVER_NOTE,
            solver_header=SOLVER_HEADER,
            solver_rows=page.solver_rows,
            notes=page.notes,
            keyframes=[(d, [_b64(img) for img in images]) for d, images in shots.frames.items()],
            keyframe_note=shots.note,
            targets=[(t.task, t.kind, t.color) for t in shots.marked] if shots.frames else [],
            figures=_figures(runs, summary),
            footer=_footer(runs),
        )
    )


def _footer(runs: list[Run]) -> str:
    """How each run ended, after how many steps."""
    return "Runs: " + "; ".join(
        f"{r.driver}: {r.end} after {r.steps} steps"
        + (f" ({r.end_message})" if r.end_message else "")
        for r in runs
    )
