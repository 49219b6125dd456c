"""The experiments page and the gallery, from the scenarios' own metadata.

Each library scenario's ``[thesis]`` table names the dissertation's figures and tables it
reproduces (``docs/figures.toml`` lists those that show a behavior); its ``[expect]`` claims
say what it shows; ``docs/measured.json``, written by ``docs/gallery.py``, holds the values
they were last measured at. A figure number that is not the dissertation's, or a measured
entry whose claims are not the scenario's claims any more (stale), is a build warning.
"""

from __future__ import annotations

import json
import math
import tomllib
from collections.abc import Iterable
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

from .tables import table

logger = logging.getLogger(__name__)
COMMAND = ".venv/bin/python docs/gallery.py --measure-only"


def declared_keys(scenario) -> list[tuple[str, str, str]]:
    """``(claim, controller, expected)`` of each declared claim of the scenario for the
    gallery's controllers (analytic, hqp), as ``summary.json`` names them: a pair claim
    once for its pair (``analytic vs hqp``), the others once per controller."""
    from scenarios.claims import Agreement, ExpectedEqual

    out = []
    for claim in scenario.expect.claims:
        if isinstance(claim, Agreement | ExpectedEqual):
            pair = set(claim.controllers) <= {"analytic", "hqp"}
            names = [" vs ".join(claim.controllers)] if pair else []
        else:
            names = [c for c in claim.controllers if c in ("analytic", "hqp")]
        out += [(claim.describe(), name, claim.expected()) for name in names]
    return out


def measured_keys(entry: dict) -> list[tuple[str, str, str]]:
    """The same keys of a docs/measured.json entry."""
    return [(c["claim"], c["controller"], c["expected"]) for c in entry.get("claims", [])]


def stale(scenarios: Iterable, measured: dict) -> list[str]:
    """One line per library scenario whose measured claims are not its claims."""
    out = []
    entries = measured.get("scenarios", {})
    names = set()
    for s in scenarios:
        names.add(s.name)
        want = declared_keys(s)
        if not want:
            continue
        have = measured_keys(entries.get(s.name, {}))
        if sorted(want) != sorted(have):
            missing = sorted(set(want) - set(have))
            extra = sorted(set(have) - set(want))
            what = f"missing {missing[0]}" if missing else f"no longer claimed {extra[0]}"
            out.append(
                f"docs/measured.json: {s.name}: the measured claims are stale ({what}); "
                f"run {COMMAND} {s.name}"
            )
    for name in sorted(set(entries) - names):
        out.append(f"docs/measured.json: {name} is not a library scenario; remove its entry")
    return out


def _value(x) -> str:
    if x is None:
        return "n/a"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return "inf" if math.isinf(x) else f"{x:.3g}"
    if isinstance(x, list):
        return ", ".join(_value(v) for v in x)
    return str(x)


def _claims_cell(scenario, entry: dict | None) -> list[nodes.Node]:
    measured = {
        (c["claim"], c["controller"], c["expected"]): c for c in (entry or {}).get("claims", [])
    }
    items = nodes.bullet_list()
    grouped: dict[tuple[str, str], list[str]] = {}
    for claim, controller, expected in declared_keys(scenario):
        got = measured.get((claim, controller, expected))
        if got is None:
            text = f"{controller}: not measured"
        else:
            mark = {True: "holds", False: "FAILS", None: "n/a"}[got["holds"]]
            text = f"{controller} {_value(got['measured'])} ({mark})"
        grouped.setdefault((claim, expected), []).append(text)
    for (claim, expected), results in grouped.items():
        item = nodes.list_item()
        item += nodes.paragraph(text=f"{claim} {expected}: " + "; ".join(results))
        items += item
    return [items] if len(items) else [nodes.paragraph(text="—")]


def load(srcdir: Path) -> tuple[dict, dict, list]:
    """The figures and tables of docs/figures.toml, docs/measured.json, the scenarios."""
    from scenarios import library_names, load_scenario

    curated = tomllib.loads((srcdir / "figures.toml").read_text(encoding="utf-8"))
    numbers = {
        "figure": {f["number"]: f["title"] for f in curated.get("figure", [])},
        "table": {t["number"]: t["title"] for t in curated.get("table", [])},
    }
    path = srcdir / "measured.json"
    measured = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
    return numbers, measured, [load_scenario(n) for n in library_names()]


class ExperimentsDirective(SphinxDirective):
    """The dissertation's figures and tables with the scenarios that reproduce them, then
    the scenarios beyond the dissertation."""

    def run(self) -> list[nodes.Node]:
        srcdir = Path(self.env.srcdir)
        for name in ("figures.toml", "measured.json"):
            self.env.note_dependency(str(srcdir / name))
        numbers, measured, scenarios = load(srcdir)
        warn = lambda text: logger.warning(text, location=self.get_location())  # noqa: E731
        for line in stale(scenarios, measured):
            warn(line)
        entries = measured.get("scenarios", {})
        by_number: dict[tuple[str, str], object] = {}
        for s in scenarios:
            for kind, values in (("figure", s.thesis.figures), ("table", s.thesis.tables)):
                for n in values:
                    if n not in numbers[kind]:
                        warn(
                            f"{s.file}: thesis.{kind}s names {n}, not one of the dissertation's "
                            f"{kind}s that show a behavior (docs/figures.toml)"
                        )
                    by_number[(kind, n)] = s
        rows, done = [], set()
        for kind in ("figure", "table"):
            for number in numbers[kind]:
                s = by_number.get((kind, number))
                if s is None or s.name in done:
                    continue
                done.add(s.name)
                own = [f"fig. {n}" for n in s.thesis.figures] + [
                    f"table {n}" for n in s.thesis.tables
                ]
                titles = [numbers["figure"].get(n, "") for n in s.thesis.figures] + [
                    numbers["table"].get(n, "") for n in s.thesis.tables
                ]
                label = [nodes.strong(text=", ".join(own)), nodes.Text(" — " + "; ".join(titles))]
                entry = entries.get(s.name)
                rows.append(
                    [label, [nodes.literal(text=s.name)], _claims_cell(s, entry), s.thesis.departs]
                )
        out: list[nodes.Node] = [
            table(
                [
                    "dissertation",
                    "scenario",
                    "claims: last measured",
                    "departs from the dissertation",
                ],
                rows,
                [22, 12, 40, 26],
            )
        ]
        missing = [
            f"{kind[:3]}. {n} ({t})" if kind == "figure" else f"table {n} ({t})"
            for kind in ("figure", "table")
            for n, t in numbers[kind].items()
            if (kind, n) not in by_number
        ]
        out.append(nodes.rubric(text="Not reproduced yet"))
        out.append(nodes.paragraph(text="; ".join(missing) + "."))
        beyond = [s for s in scenarios if not s.thesis.figures and not s.thesis.tables]
        out.append(nodes.rubric(text="Beyond the dissertation"))
        out.append(
            table(
                ["scenario", "what it shows", "claims: last measured"],
                [
                    [
                        [nodes.literal(text=s.name)],
                        s.description,
                        _claims_cell(s, entries.get(s.name)),
                    ]
                    for s in beyond
                ],
                [14, 46, 40],
            )
        )
        when = sorted({e.get("measured_at", "") for e in entries.values()} - {""})
        commits = sorted({e.get("commit", "") for e in entries.values()} - {""})
        out.append(
            nodes.paragraph(
                text=(
                    f"Measured {when[0]} to {when[-1]} at {', '.join(commits)}."
                    if when
                    else "No measured values yet."
                )
                + f" Remeasure with {COMMAND} [SCENARIO ...]."
            )
        )
        return out


class GalleryDirective(SphinxDirective):
    """The pictures ``docs/gallery.py`` wrote into ``docs/_gallery``, per scenario; a note
    where it has not run."""

    PLOTS = (
        "tracking",
        "differences",
        "conditioning",
        "residuals",
        "contacts",
        "limits",
        "solve_times",
    )

    def run(self) -> list[nodes.Node]:
        from scenarios import library_names

        gallery = Path(self.env.srcdir) / "_gallery"
        lines: list[str] = []
        made = [n for n in library_names() if (gallery / n).is_dir()]
        if not made:
            lines += [
                "The gallery has not been generated in this checkout: run",
                "`.venv/bin/python docs/gallery.py` (about a minute per scenario), then build",
                "the site again.",
                "",
            ]
        for name in made:
            folder = gallery / name
            lines += [f"```{{rubric}} {name}", "```", ""]
            frames = sorted(folder.glob("keyframe_*.png"))
            for png in frames:
                lines.append(f"![{name} {png.stem}](_gallery/{name}/{png.name})")
            lines.append("")
            for key in self.PLOTS:
                if (folder / f"{key}.png").exists():
                    lines += [f"![{name}: {key}](_gallery/{name}/{key}.png)", ""]
            if (folder / "report.html").exists():
                lines += [f"{{download}}`The full report <_gallery/{name}/report.html>`", ""]
        container = nodes.container()
        self.state.nested_parse(StringList(lines, source="<crosswbc-gallery>"), 0, container)
        return container.children


class AgreementDirective(SphinxDirective):
    """Per library scenario, from docs/measured.json: the steps the two controllers were
    compared on, those expected equal, how many agreed, the largest relative Δτ on them and
    the most frequent reasons the others were not expected equal."""

    def run(self) -> list[nodes.Node]:
        path = Path(self.env.srcdir) / "measured.json"
        self.env.note_dependency(str(path))
        measured = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
        rows = []
        for name, entry in measured.get("scenarios", {}).items():
            for pair in entry.get("pairs", []):
                reasons = pair.get("reasons") or {}
                rows.append(
                    [
                        [nodes.literal(text=name)],
                        f"{pair.get('steps_compared')}",
                        f"{pair.get('expected_equal_steps')}",
                        f"{pair.get('agree')} / {pair.get('disagree')}",
                        _value(pair.get("max_dtau_expected_equal")),
                        "; ".join(f"{r} ({n})" for r, n in reasons.items()) or "—",
                    ]
                )
        if not rows:
            return [nodes.paragraph(text="No measured values yet (docs/gallery.py).")]
        return [
            table(
                [
                    "scenario",
                    "steps",
                    "expected equal",
                    "agree / disagree",
                    "max Δτ (rel.)",
                    "most frequent reasons not expected equal",
                ],
                rows,
                [14, 8, 10, 10, 10, 48],
            )
        ]
