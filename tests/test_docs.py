"""The documentation site: it builds with warnings as errors, and what it generates from the
code cannot drift from it (the theory-to-code check, the measured claims, the names pages
cite)."""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

from crosswbc_docs import citations, experiments, literals, theory  # noqa: E402

HAS_SPHINX = importlib.util.find_spec("sphinx") is not None and importlib.util.find_spec(
    "myst_parser"
)


def _sphinx(src: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    """The README's build of ``src`` (warnings are errors), fresh, into ``tmp_path/html``."""
    return subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-E", "-q", "-b", "html"]
        + ["-d", str(tmp_path / "doctrees"), str(src), str(tmp_path / "html")],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
    )


def test_the_site_builds_with_warnings_as_errors(tmp_path):
    """The README's test command installs the docs extra; without it (a developer's venv
    without ``.[docs]``) the build is skipped, except in CI."""
    if not HAS_SPHINX:
        if os.environ.get("CI"):
            pytest.fail("sphinx and myst-parser are not installed: the docs extra is missing")
        pytest.skip("the docs extra is not installed (pip install -e '.[docs]')")
    out = tmp_path / "html"
    start = time.perf_counter()
    build = _sphinx(DOCS, tmp_path)
    elapsed = time.perf_counter() - start
    assert build.returncode == 0, build.stderr[-4000:]
    print(f"site built in {elapsed:.1f} s")
    theory_page = (out / "theory.html").read_text()
    assert "recursion_kernel" in theory_page and "Del Prete 2018" in theory_page
    assert "balance_sine" in (out / "experiments.html").read_text()
    assert "HQPController" in (out / "api" / "hqp.html").read_text()


# -- theory to code ----------------------------------------------------------------------------
def _copy_sources(tmp_path: Path) -> Path:
    for package in theory.PACKAGES:
        shutil.copytree(ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("*.pyc"))
    return tmp_path


def _problems(root: Path) -> list[str]:
    return theory.build_table(root, DOCS / "theory.toml").problems


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def test_the_theory_table_has_no_problem_and_maps_the_thesis():
    table = theory.build_table(ROOT, DOCS / "theory.toml")
    assert table.problems == []
    assert table.mapped >= 120
    labels = {r.label for r in table.equations}
    assert {"3.30", "2.24", "6.52–6.73"} <= labels
    assert {r.label for r in table.references} >= {"Del Prete 2018", "Escande 2014", "Waltz 1967"}
    kernel = next(r for r in table.equations if r.label == "3.30")
    assert "analytic.kernels.recursion_kernel" in [s.name for s in kernel.code]


def test_the_theory_check_fails_when_a_cited_function_is_renamed(tmp_path):
    root = _copy_sources(tmp_path)
    _edit(root / "analytic" / "kernels.py", "def recursion_kernel(", "def recursion_kernel_v2(")
    problems = _problems(root)
    assert problems
    first = next(p for p in problems if "equation 3.30" in p)
    assert "analytic.kernels.recursion_kernel, which no longer exists" in first
    assert "cited now by" in first and "analytic.kernels.recursion_kernel_v2" in first


def test_the_theory_check_fails_on_an_equation_without_entry(tmp_path):
    root = _copy_sources(tmp_path)
    _edit(root / "analytic" / "prioritized.py", "F_k (3.20), n.", "F_k (3.21), n.")
    problems = _problems(root)
    assert any("cites (3.21): equation 3.21 has no entry" in p for p in problems)
    assert any(
        "3.20 names analytic.prioritized.LevelSolution, whose docstring" in p for p in problems
    )


def test_the_theory_check_fails_on_a_number_the_thesis_lacks_or_an_unknown_work(tmp_path):
    root = _copy_sources(tmp_path)
    _edit(root / "hqp" / "relax.py", '"""', '"""Featherstone\'s algorithm (Featherstone 2008). ')
    assert any("a work of 2008" in p for p in _problems(root))
    _edit(root / "analytic" / "balance.py", '"""', '"""The ZMP (3.99). ')
    assert any("the thesis has no equation 3.99" in p for p in _problems(root))


@pytest.mark.parametrize(
    ("text", "found"),
    [
        ("Γ = Σ J*ᵀ F (3.30)", ["3.30"]),
        ("(5.6, 5.18–5.21, 3.30)", ["5.6", "5.18–5.21", "3.30"]),
        ("(3.42, 5.25, the thesis's choice)", ["3.42", "5.25"]),
        ("(3.14) with (3.40)", ["3.14", "3.40"]),
        ("eqs 2.21–2.42) and", ["2.21–2.42"]),
        ("(dissertation §5.1, eq. 5.7–5.9, 5.31–5.33)", ["5.7–5.9", "5.31–5.33"]),
        ("eq. 3.42/5.25)", ["3.42", "5.25"]),
        ("(thesis: 20 on κ, §5.1, Fig. 5.4)", []),
        ("(fig. 5.7, 5.8)", []),
        ("2.5·10³ units/s²", []),
        ("stop 2.5 cm above", []),
        ("(crouched: 2.7 against −26.1)", []),
        ("(r = 3.5–8 cm on G1)", []),
        ("(the equation of motion 2.4 at rest", []),
    ],
)
def test_the_citation_parser(text, found):
    assert list(citations.find_equations(text)) == found


def test_a_range_expands_and_a_backward_range_is_refused():
    assert [str(e) for e in citations.equation_range("3.26–3.28")] == ["3.26", "3.27", "3.28"]
    assert [str(e) for e in citations.equation_range("4.49–52")][-1] == "4.52"
    with pytest.raises(ValueError, match="not a range"):
        citations.equation_range("3.28–3.26")


# -- the experiments ---------------------------------------------------------------------------
def test_the_measured_values_are_those_of_the_scenarios_claims():
    """docs/measured.json (docs/gallery.py) holds an entry per library scenario with
    claims, with exactly its declared claims for analytic and hqp; a claim added, removed or
    given another bound makes it stale (the command to refresh it is in the message)."""
    _, measured, scenarios = experiments.load(DOCS)
    assert experiments.stale(scenarios, measured) == []
    with_claims = {s.name for s in scenarios if experiments.declared_keys(s)}
    assert with_claims <= set(measured["scenarios"])


def test_a_changed_claim_makes_the_measured_values_stale():
    _, measured, scenarios = experiments.load(DOCS)
    entry = measured["scenarios"]["push"]
    entry["claims"][0] = {**entry["claims"][0], "expected": "≤ 123"}
    lines = experiments.stale(scenarios, measured)
    assert len(lines) == 1 and "push" in lines[0] and "gallery.py --measure-only push" in lines[0]


def test_every_scenario_figure_is_a_figure_of_the_dissertation():
    numbers, _, scenarios = experiments.load(DOCS)
    for s in scenarios:
        assert set(s.thesis.figures) <= set(numbers["figure"]), s.name
        assert set(s.thesis.tables) <= set(numbers["table"]), s.name
    assert sum(bool(s.thesis.figures or s.thesis.tables) for s in scenarios) >= 11
    json.dumps(numbers)  # plain data


# -- names the pages cite ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "ok"),
    [
        ("hqp/robust.py", True),
        ("scenarios/library/*.toml", True),
        ("docs/scenarios.md", True),
        ("scenarios.balance_tasks()", True),
        ("hqp.HQPOptions", True),
        ("scenarios.Stack.to_toml", True),
        ("hqp/robustness.py", False),
        ("scenarios.balance_task()", False),
        ("HQPOptions(hierarchy='robust')", True),  # no package: not checked
    ],
)
def test_inline_code_must_name_what_exists(text, ok):
    assert (literals.problem(text, ROOT) is None) is ok


# -- the API reference's checks ----------------------------------------------------------------
def test_a_public_name_or_member_without_docstring_is_reported():
    pytest.importorskip("sphinx")
    from crosswbc_docs import api, resolve

    class Documented:
        """A class."""

        def method(self):
            """A method."""

        @property
        def prop(self):
            return 1

    class Bare:
        def method(self):
            """A method."""

    assert api.undocumented("m.Documented", Documented) == ["m.Documented.prop"]
    assert api.undocumented("m.Bare", Bare) == ["m.Bare"]
    import scenarios

    assert all(
        not api.undocumented(f"scenarios.{n}", getattr(scenarios, n)) for n in scenarios.__all__
    )
    assert resolve.lookup("scenarios.stack.Stack") is scenarios.Stack
    assert resolve.lookup("scenarios.stack.Stack.no_such_name") is resolve._MISSING


# -- what the site covers ----------------------------------------------------------------------
def test_a_page_in_no_toctree_is_found_unless_orphan():
    from crosswbc_docs import coverage

    includes = {"index": ["a", "api/index"], "api/index": ["api/x"]}
    docs = ["index", "a", "b", "api/index", "api/x", "api/y", "notes"]
    assert coverage.unreachable("index", docs, includes, {"notes"}) == ["api/y", "b"]


def test_a_new_page_outside_the_toctrees_fails_the_build_with_the_fix(tmp_path):
    """A page another branch adds (docs/support.md) without a toctree entry: the build's
    error names the page and the toctree to add it to."""
    if not HAS_SPHINX:
        pytest.skip("the docs extra is not installed (pip install -e '.[docs]')")
    src = tmp_path / "src"
    src.mkdir()
    (src / "conf.py").write_text(
        "import sys\n"
        f"sys.path[:0] = [{str(ROOT)!r}, {str(DOCS / '_ext')!r}]\n"
        "extensions = ['myst_parser', 'sphinx.ext.autodoc', 'crosswbc_docs']\n"
        "source_suffix = {'.md': 'markdown'}\n"
        "suppress_warnings = ['toc.not_included']\n"
    )
    (src / "index.md").write_text("# Home\n\n```{toctree}\nguide\n```\n")
    (src / "guide.md").write_text("# Guide\n\nA page in the toctree.\n")
    (src / "support.md").write_text("# Support\n\nNew.\n")
    build = _sphinx(src, tmp_path)
    assert build.returncode != 0
    assert "support.md: WARNING: this page is in no toctree: add 'support' to a toctree of " in (
        build.stderr
    )
    assert "docs/index.md" in build.stderr and "guide.md" not in build.stderr


def test_every_module_of_compare_is_in_the_api_reference_or_internal(monkeypatch):
    from crosswbc_docs import coverage

    assert coverage.undocumented_modules() == []
    assert set(coverage.API_MODULES) <= coverage.api_pages_modules(DOCS)
    monkeypatch.setattr(
        coverage, "API_MODULES", tuple(m for m in coverage.API_MODULES if m != "compare.timeline")
    )
    assert coverage.undocumented_modules() == ["compare.timeline"]
