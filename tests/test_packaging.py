"""The wheel holds every package and data file the installed program needs (an editable
install hides what the wheel lacks), and pyproject's ranges agree with constraints.txt."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("scenarios", "analytic", "hqp", "compare")
IGNORED = shutil.ignore_patterns("__pycache__", "*.pyc")


def _source_files() -> set[str]:
    """The files a wheel must hold: every module of the packages and their data."""
    out = set()
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*"):
            if path.suffix in (".py", ".toml", ".j2") and "__pycache__" not in path.parts:
                out.add(path.relative_to(ROOT).as_posix())
    return out


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel built from a clean copy of the sources (an in-tree build/ may hold stale
    modules that would hide a missing one)."""
    src = tmp_path_factory.mktemp("src")
    for name in ("pyproject.toml", "README.md", *PACKAGES):
        copy = shutil.copytree if (ROOT / name).is_dir() else shutil.copy2
        copy(ROOT / name, src / name, **({"ignore": IGNORED} if (ROOT / name).is_dir() else {}))
    out = tmp_path_factory.mktemp("wheel")
    build = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(out),
            str(src),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert build.returncode == 0, build.stderr[-2000:]
    (path,) = out.glob("crosswbc-*.whl")
    return path


def test_the_wheel_holds_every_module_and_data_file(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    missing = sorted(_source_files() - names)
    assert not missing, f"not in the wheel: {missing}"
    assert "compare/peers/placo_adapter.py" in names
    assert "compare/templates/report.html.j2" in names
    assert any(n.startswith("scenarios/library/") and n.endswith(".toml") for n in names)
    assert not any(n.startswith("tests/") for n in names)
    entry = next(n for n in names if n.endswith("entry_points.txt"))
    assert "crosswbc = compare.cli:main" in zipfile.ZipFile(wheel).read(entry).decode()


def test_constraints_pin_every_dependency_inside_its_range():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, version = line.split("==")
            pins[re.sub(r"[-_.]+", "-", name).lower()] = version
    from packaging.requirements import Requirement

    extras = [spec for specs in project["optional-dependencies"].values() for spec in specs]
    for spec in project["dependencies"] + extras:
        req = Requirement(spec)
        name = re.sub(r"[-_.]+", "-", req.name).lower()
        assert name in pins, f"{name} is not pinned in constraints.txt"
        assert req.specifier.contains(pins[name], prereleases=True), (name, pins[name])
    assert not any("==" in d for d in project["dependencies"]), "ranges, not pins"
    names = [Requirement(d).name.lower() for d in project["dependencies"]]
    assert len(names) == len(set(names)), "a dependency listed twice"


def test_code_speaks_of_the_project_only():
    """No docstring or comment points at a session artefact (an issue number) or at a path
    outside the project."""
    pattern = re.compile(r"\bissue \d+|/work/|shared/notes")
    offenders = []
    for package in ("scenarios", "analytic", "hqp", "compare", "docs"):
        for path in (ROOT / package).rglob("*"):
            if path.suffix in (".py", ".md", ".toml", ".j2"):
                for n, line in enumerate(path.read_text().splitlines(), 1):
                    if pattern.search(line):
                        offenders.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not offenders, "\n".join(offenders)


def test_the_installed_wheel_runs_the_bench_and_placo(wheel, tmp_path):
    """The wheel installed on its own (not the source tree, not the editable install) runs
    ``crosswbc bench`` and a comparison with the PlaCo controller."""
    target = tmp_path / "site"
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), wheel],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert install.returncode == 0, install.stderr[-2000:]
    script = (
        "import sys, compare; from compare.cli import main\n"
        f"assert compare.__file__.startswith({str(target)!r}), compare.__file__\n"
        "code = main(['bench', '--sections', 'standard', '--steps', '3'])\n"
        "code = code or main(['compare', 'reach_gaze', '--controllers', 'analytic,placo',"
        " '--duration', '0.02', '--no-render', '--out', 'out'])\n"
        "sys.exit(code)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(target)}
    run = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
        env=env,
    )
    assert run.returncode == 0, (run.stdout[-1500:], run.stderr[-1500:])
    assert "placo" in run.stdout and (tmp_path / "out" / "report.html").is_file()
