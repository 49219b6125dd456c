"""The comparison report: one self-contained HTML file (images embedded) and a Markdown
summary, written to ``reports/<scenario>/`` by default."""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

from . import plots
from .harness import Run
from .metrics import pair_verdict


def _b64(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode()


def keyframes(runs: list[Run], *, width: int = 400, height: int = 300) -> dict[str, list[bytes]]:
    """Start, middle and end renders of each driver's run (headless MuJoCo)."""
    from PIL import Image

    from .render import FrameRenderer

    if not runs or not runs[0].qpos:
        return {}
    scenario = runs[0].scenario
    sim = scenario.make_simulator(runs[0].robot)
    renderer = FrameRenderer(sim.model, width=width, height=height)
    out: dict[str, list[bytes]] = {}
    try:
        for run in runs:
            frames = []
            for k in sorted({0, run.steps // 2, run.steps - 1}):
                image = renderer.render(run.qpos[k], mocap_pos=list(run.mocap[k]))
                buf = io.BytesIO()
                Image.fromarray(image).save(buf, format="PNG")
                frames.append(buf.getvalue())
            out[run.driver] = frames
    finally:
        renderer.close()
    return out


def _verdict_rows(summary: dict) -> list[list[str]]:
    rows = []
    for p in summary["pairs"]:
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
                str(p["steps_compared"]),
                str(p["expected_equal_steps"]),
                str(p["agree"]),
                str(p["disagree"]),
                "—" if dt is None else f"{dt:.1e}",
                "—" if dq is None else f"{dq:.1e}",
                reasons,
            ]
        )
    return rows


def _controller_rows(summary: dict) -> list[list[str]]:
    rows = []
    for name, c in summary["controllers"].items():
        rated = [(k, v) for k, v in c["tasks"].items() if v["rms_error"] is not None]
        worst = max(rated, key=lambda kv: kv[1]["rms_error"], default=(None, None))
        task = "—" if worst[0] is None else f"{worst[0]} {worst[1]['rms_error']:.3g}"
        st = c["solve_time_us"]
        rows.append(
            [
                name,
                _run_cell(c),
                task,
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
    "worst task RMS error",
    "max friction usage (pred.)",
    "max friction usage (MuJoCo)",
    "max torsion usage (pred.)",
    "max torsion usage (MuJoCo)",
    "max |τ|/τmax",
    "joint-limit violations",
    "solve µs median / p90 / max",
]
CLAIM_HEADER = ["claim", "controller", "expected", "measured", "verdict", "where / why"]
VERDICT_HEADER = [
    "pair",
    "verdict",
    "steps",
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


def _html_table(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def write_report(
    runs: list[Run], summary: dict, out_dir: str | Path, *, render: bool = True
) -> tuple[Path, Path]:
    """Write ``report.html`` and ``summary.md`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scenario = runs[0].scenario
    controllers = list(summary["controllers"])
    verdicts = []
    for run in runs:
        if len(controllers) >= 2:
            verdicts.append(
                (
                    run.driver,
                    pair_verdict(run, controllers[0], controllers[1], tolerance=scenario.tolerance),
                )
            )
    figures: list[tuple[str, bytes]] = [("Task tracking", plots.task_tracking(runs))]
    if verdicts:
        figures.append(("Differences between controllers", plots.differences(verdicts, runs)))
    figures.append(("Conditioning per level", plots.conditioning(runs, scenario.cond_cutoff)))
    contact_fig = plots.contacts(runs)
    if contact_fig is not None:
        figures.append(("Contacts: friction and centre of pressure", contact_fig))
    figures.append(("Joint limits and torques", plots.limits(runs)))
    figures.append(("Solve times", plots.solve_times(runs)))
    frames = keyframes(runs) if render else {}

    expect = summary["expect"]
    intent = ""
    if not expect["equivalence"] or expect["fall"]:
        intent = "This scenario is meant to show: " + (expect["reason"] or "a difference") + "."
    verdict_rows = _verdict_rows(summary)
    controller_rows = _controller_rows(summary)
    claim_rows = _claim_rows(summary)
    md = [
        f"# {scenario.name} — {summary['robot']}, {summary['mode']} mode",
        "",
        scenario.description,
        "",
        intent,
        "",
        "## Claims",
        "",
        _claims_line(summary),
        "",
        _md_table(CLAIM_HEADER, claim_rows) if claim_rows else "(no claims)",
        "",
        "## Verdict",
        "",
        _md_table(VERDICT_HEADER, verdict_rows) if verdict_rows else "(one controller only)",
        "",
        "## Controllers",
        "",
        _md_table(CONTROLLER_HEADER, controller_rows),
        "",
        f"dt = {scenario.dt} s, duration = {scenario.duration} s, tolerance = "
        f"{scenario.tolerance:g}, κ cutoff = {scenario.cond_cutoff:g}. Full report: report.html",
    ]
    md_path = out / "summary.md"
    md_path.write_text("\n".join(md) + "\n")

    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>crosswbc — {html.escape(scenario.name)}</title>",
        "<style>body{font-family:sans-serif;max-width:1150px;margin:auto;padding:1em}"
        "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;"
        "padding:3px 7px;font-size:13px}th{background:#eee}img{max-width:100%}"
        ".frames img{width:32%;margin-right:1%}</style></head><body>",
        f"<h1>{html.escape(scenario.name)} — {html.escape(summary['robot'])}, "
        f"{html.escape(summary['mode'])} mode</h1>",
        f"<p>{html.escape(scenario.description)}</p>",
        f"<p><b>{html.escape(intent)}</b></p>" if intent else "",
        "<h2>Claims</h2>",
        f"<p>{html.escape(_claims_line(summary))}</p>",
        _html_table(CLAIM_HEADER, claim_rows) if claim_rows else "<p>no claims</p>",
        "<h2>Verdict</h2>",
        _html_table(VERDICT_HEADER, verdict_rows) if verdict_rows else "<p>one controller</p>",
        "<h2>Controllers</h2>",
        _html_table(CONTROLLER_HEADER, controller_rows),
    ]
    for driver, images in frames.items():
        parts.append(f"<h3>Keyframes — {html.escape(driver)} (start, middle, end)</h3>")
        parts.append(
            "<div class='frames'>"
            + "".join(f"<img src='{_b64(img)}'>" for img in images)
            + "</div>"
        )
    for title, png in figures:
        parts.append(f"<h2>{html.escape(title)}</h2><img src='{_b64(png)}'>")
    parts.append(
        f"<p>dt = {scenario.dt} s, steps = {max(r.steps for r in runs)}, tolerance = "
        f"{scenario.tolerance:g}. Runs: "
        + "; ".join(
            f"{r.driver}: {r.end}" + (f" ({r.end_message})" if r.end_message else "") for r in runs
        )
        + "</p></body></html>"
    )
    html_path = out / "report.html"
    html_path.write_text("\n".join(parts))
    return html_path, md_path
