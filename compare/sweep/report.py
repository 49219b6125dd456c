"""The sweep report: one self-contained HTML file (``report.html``, figures embedded; layout
in ``templates/sweep.html.j2``) and a Markdown summary (``summary.md``), written into the
sweep's folder, with links to the worst runs' own compare reports (``runs/RUN_ID/``)."""

from __future__ import annotations

import base64
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jinja2
import numpy as np

from . import aggregate as agg
from . import plots

OVERVIEW_HEADER = [
    "controller / backend",
    "runs",
    "errors",
    "lost",
    "fell",
    "undeclared falls",
    "runs with a failed claim",
    "expected-equal steps",
    "agreement rate",
    "disagreeing steps",
    "max Δτ (expected equal)",
    "solve time median µs",
    "solve time p99 µs (max)",
    "yardstick median µs",
]


@dataclass(frozen=True)
class Figure:
    title: str
    src: str
    caption: str = ""


@dataclass(frozen=True)
class Kept:
    """A worst run whose own report was written: its row and its folder (relative to the
    sweep's folder)."""

    row: Mapping[str, Any]
    folder: str
    command: str
    reproduced: bool


def _fmt(x: Any, spec: str = ".3g") -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "—"
    if isinstance(x, float):
        return format(x, spec)
    return str(x)


def _median(x: np.ndarray) -> float | None:
    return float(np.median(x)) if x.size else None


def overview_rows(rows: Sequence[Mapping[str, Any]]) -> list[list[str]]:
    out = []
    for g in agg.groups(rows):
        mine = agg.select(rows, group=g)
        done = agg.finished(mine)
        equal = sum(agg.agreement(r)[0] for r in done)
        agree = sum(agg.agreement(r)[1] for r in done)
        dtau = [
            p["max_dtau_expected_equal"]
            for r in done
            for p in r["agreement"] or ()
            if p["max_dtau_expected_equal"] is not None
        ]
        p99 = agg.values(done, lambda r: r["solve_time_p99_us"])
        out.append(
            [
                g,
                str(len(mine)),
                str(sum(r["status"] == "error" for r in mine)),
                str(sum(r["status"] == "lost" for r in mine)),
                _rate(sum(bool(r["fell"]) for r in done), len(done)),
                str(sum(bool(r["fell"]) and not r["fall_meant"] for r in done)),
                str(sum((r["claims_failed"] or 0) > 0 for r in done)),
                str(equal),
                _fmt(agree / equal) if equal else "—",
                str(sum(agg.agreement(r)[2] for r in done)),
                _fmt(max(dtau), ".1e") if dtau else "—",
                _fmt(_median(agg.values(done, lambda r: r["solve_time_median_us"])), ".0f"),
                _fmt(float(p99.max()) if p99.size else None, ".0f"),
                _fmt(_median(agg.values(done, lambda r: r["yardstick_median_us"])), ".0f"),
            ]
        )
    return out


def _rate(k: int, n: int) -> str:
    return f"{k}/{n} ({k / n:.0%})" if n else "—"


def axis_header(rows: Sequence[Mapping[str, Any]], key: str) -> list[str]:
    tasks = agg.task_names(agg.finished(rows))
    return [
        key,
        "controller / backend",
        "runs",
        "fell",
        *[f"{t} RMS (median)" for t in tasks],
        "agreement rate",
        "solve time median µs",
    ]


def axis_rows(rows: Sequence[Mapping[str, Any]], key: str, values: Sequence[Any]) -> list:
    tasks = agg.task_names(agg.finished(rows))
    out = []
    for value in values:
        for g in agg.groups(rows):
            mine = agg.select(rows, group=g, **{key: value})
            if not mine:
                continue
            done = agg.finished(mine)
            equal = sum(agg.agreement(r)[0] for r in done)
            agree = sum(agg.agreement(r)[1] for r in done)
            out.append(
                [
                    agg.label(value),
                    g,
                    str(len(mine)),
                    _rate(sum(bool(r["fell"]) for r in done), len(done)),
                    *[
                        _fmt(_median(agg.values(done, lambda r, t=t: agg.task_error(r, t))))
                        for t in tasks
                    ],
                    _fmt(agree / equal) if equal else "—",
                    _fmt(_median(agg.values(done, lambda r: r["solve_time_median_us"])), ".0f"),
                ]
            )
    return out


def pair_tables(rows: Sequence[Mapping[str, Any]], axes: Mapping[str, Sequence[Any]]) -> list:
    """For each pair of axes and each group: the fall rate over the pair's grid
    (``{title, header, rows}``, a row per value of the first axis)."""
    keys = list(axes)
    out = []
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            for g in agg.groups(rows):
                cells = []
                for va in axes[a]:
                    line = [agg.label(va)]
                    for vb in axes[b]:
                        done = agg.finished(agg.select(rows, group=g, **{a: va, b: vb}))
                        line.append(_rate(sum(bool(r["fell"]) for r in done), len(done)))
                    cells.append(line)
                out.append(
                    {
                        "title": f"Fall rate of {g}: {a} × {b}",
                        "header": [f"{a} \\ {b}", *[agg.label(v) for v in axes[b]]],
                        "rows": cells,
                    }
                )
    return out


WORST_HEADER = ["rank", "run", "combination", "end", "failed claims", "disagreeing steps"]
FAILED_HEADER = ["run", "combination", "status", "error"]


def _combination(row: Mapping[str, Any]) -> str:
    c = agg.combo(row)
    return ", ".join(f"{k} = {agg.label(v)}" for k, v in c.items() if v is not None)


def _end(row: Mapping[str, Any]) -> str:
    if row["end"] == "fell":
        return f"fell at {row['fall_time']:.2f} s" + (" (declared)" if row["fall_meant"] else "")
    return row["end"] or row["status"]


def worst_rows(kept: Sequence[Kept]) -> list[list[str]]:
    return [
        [
            str(i),
            k.row["run_id"],
            _combination(k.row),
            _end(k.row),
            str(k.row["claims_failed"]),
            str(agg.agreement(k.row)[2]),
        ]
        for i, k in enumerate(kept, 1)
    ]


def failed_rows(rows: Sequence[Mapping[str, Any]]) -> list[list[str]]:
    return [
        [r["run_id"], _combination(r), r["status"], r["error"] or ""]
        for r in rows
        if r["status"] != "ok"
    ]


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _b64(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode()


DTAU_CAPTION = (
    "Each point: one run, one number of active inequality rows (the larger of the two "
    "controllers' counts at a step), the largest Δτ / max(1, |τ|∞) over those steps of the "
    "run, against each controller it was evaluated with. Δτ = 0 is drawn at {floor:g}."
)


def write_sweep_report(
    rows: Sequence[Mapping[str, Any]],
    out_dir: str | Path,
    *,
    title: str,
    description: str,
    facts: Sequence[str],
    kept: Sequence[Kept] = (),
) -> tuple[Path, Path]:
    """Write ``report.html`` and ``summary.md`` for ``rows`` into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    groups = agg.groups(rows)
    by_axis = agg.axes(rows)
    sections = []
    for key, values in by_axis.items():
        sections.append(
            {
                "key": key,
                "header": axis_header(rows, key),
                "rows": axis_rows(rows, key, values),
                "figure": _b64(plots.axis_figure(rows, key, values, groups)),
            }
        )
    dtau = plots.dtau_figure(rows)
    figures = (
        [
            Figure(
                "Δτ against active inequality rows",
                _b64(dtau),
                DTAU_CAPTION.format(floor=plots.DTAU_FLOOR),
            )
        ]
        if dtau is not None
        else []
    )
    pairs = pair_tables(rows, by_axis)
    overview = overview_rows(rows)
    md = [f"# {title}", "", description, "", *facts, "", "## Per controller and backend", ""]
    md += [_md_table(OVERVIEW_HEADER, overview), ""]
    for s in sections:
        md += [f"## Against {s['key']}", "", _md_table(s["header"], s["rows"]), ""]
    for p in pairs:
        md += [f"## {p['title']}", "", _md_table(p["header"], p["rows"]), ""]
    if kept:
        md += ["## Worst runs", "", _md_table(WORST_HEADER, worst_rows(kept)), ""]
    failed = failed_rows(rows)
    if failed:
        md += ["## Runs that did not finish", "", _md_table(FAILED_HEADER, failed), ""]
    md_path = out / "summary.md"
    md_path.write_text("\n".join(md) + "\n")
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("compare.sweep", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
    )
    html = env.get_template("sweep.html.j2").render(
        title=title,
        description=description,
        facts=facts,
        overview_header=OVERVIEW_HEADER,
        overview=overview,
        sections=sections,
        pairs=pairs,
        figures=figures,
        worst_header=WORST_HEADER,
        worst=[(k, cells) for k, cells in zip(kept, worst_rows(kept), strict=True)],
        failed_header=FAILED_HEADER,
        failed=failed,
    )
    html_path = out / "report.html"
    html_path.write_text(html)
    return html_path, md_path
