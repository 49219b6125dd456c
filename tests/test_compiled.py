"""The compiled kernels: built controllers leave nothing for numba to compile or load inside a
control step, the cache works wherever the package is installed (a read-only package folder
falls back to the user cache folder; with no writable folder at all the kernels compile in
memory), compiling is announced, and the harness keeps the garbage collector out of the timed
steps."""

from __future__ import annotations

import gc
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

from scenarios import compiled, load_scenario

ROOT = Path(__file__).resolve().parents[1]

# Every numba dispatcher of the kernel modules, with its compiled signatures, after building
# both controllers; then the control steps of every library scenario (and of Talos in each
# support) must not add any: a new signature is a compile or a cache load inside a step.
WARM_UP_SCRIPT = """
import importlib, json, sys
import scenarios.environment
scenarios.environment.configure_environment()
import numpy as np
from numba.core.registry import CPUDispatcher
import scenarios as sc
from analytic import NullSpaceController
from hqp import HQPController
from compare.timing import state_sequence
from compare.harness import compare_runs
from compare.peers.stacks import standard_stack

MODULES = (
    "analytic.kernels",
    "hqp.kernels",
    "hqp.step_rows",
    "hqp.reduced_rows",
    "hqp.families.joints",
)

def signatures():
    out = {}
    for name in MODULES:
        for key, value in vars(importlib.import_module(name)).items():
            if isinstance(value, CPUDispatcher):
                out[f"{name}.{key}"] = sorted(map(str, value.signatures))
    return out

g1 = sc.load_robot("g1")
NullSpaceController(g1), HQPController(g1)
before = signatures()
for name in sc.library_names():
    compare_runs(sc.load_scenario(name, duration=0.01), controllers=["analytic", "hqp"],
                 mode="lockstep")
talos = sc.load_robot("talos")
for support in ("double", "single", "free"):
    stack = standard_stack(talos, support=support)
    states = state_sequence(talos, 2)
    kin = sc.Kinematics(talos)
    kin.update(states[0].q, states[0].v)
    stack.start(kin)
    for controller in (NullSpaceController(talos), HQPController(talos)):
        for state in states:
            controller.compute(state, stack)
after = signatures()
json.dump({k: sorted(set(v) - set(before.get(k, []))) for k, v in after.items()}, sys.stdout)
"""


def _python(script: str, *, env: dict[str, str], cwd: Path | None = None) -> str:
    run = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=900,
        env=env,
        cwd=cwd,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return run.stdout


def test_built_controllers_compile_nothing_inside_a_step():
    """A fresh process (the suite's own may have compiled anything already)."""
    new = json.loads(_python(WARM_UP_SCRIPT, env=dict(os.environ)))
    assert new, "no kernel found"
    assert {k: v for k, v in new.items() if v} == {}


def _read_only_copy(tmp_path: Path) -> Path:
    """The packages copied to ``tmp_path/site`` with no usable ``__pycache__`` folder next to
    the kernels: a file of that name, so that numba cannot create or write one there (the
    same for numba as a read-only site-packages, and also when the suite runs as root)."""
    site = tmp_path / "site"
    for package in ("scenarios", "analytic", "hqp"):
        shutil.copytree(
            ROOT / package, site / package, ignore=shutil.ignore_patterns("__pycache__")
        )
    for folder in (site / "analytic", site / "hqp", site / "hqp" / "families", site / "scenarios"):
        (folder / "__pycache__").write_text("not a folder")
    return site


CACHE_SCRIPT = """
import json
import numpy as np
from analytic import kernels
from scenarios.compiled import cache_location
assert kernels.fro(np.ones(4)) == 2.0
print(json.dumps({"file": kernels.__file__, "cache": cache_location(kernels.fro)}))
"""


def _env(site: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    return {**env, "PYTHONPATH": str(site), "PYTHONDONTWRITEBYTECODE": "1", **extra}


def test_a_read_only_package_keeps_its_kernels_in_the_user_cache_folder(tmp_path):
    site = _read_only_copy(tmp_path)
    user = tmp_path / "user-cache"
    got = json.loads(_python(CACHE_SCRIPT, env=_env(site, XDG_CACHE_HOME=str(user)), cwd=tmp_path))
    assert got["file"].startswith(str(site))
    assert got["cache"].startswith(str(user / "numba"))
    assert list(Path(got["cache"]).glob("kernels.fro-*.nbi")), "nothing cached there"


def test_without_any_writable_cache_folder_the_kernels_compile_in_memory(tmp_path):
    site = _read_only_copy(tmp_path)
    blocked = tmp_path / "not-a-folder"
    blocked.write_text("")
    got = json.loads(
        _python(CACHE_SCRIPT, env=_env(site, XDG_CACHE_HOME=str(blocked)), cwd=tmp_path)
    )
    assert got["file"].startswith(str(site)) and got["cache"] is None


def _tiny_kernels(tmp_path: Path):
    """A module of one small kernel, new to numba's cache (compiles in well under a second)."""
    source = tmp_path / "tiny_kernels.py"
    source.write_text(
        textwrap.dedent(
            """
            from scenarios.compiled import njit

            @njit()
            def twice(x):
                return 2.0 * x
            """
        )
    )
    spec = importlib.util.spec_from_file_location("tiny_kernels", source)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return spec, module


def test_a_warm_up_that_compiles_says_so_and_one_that_loads_is_silent(tmp_path):
    spec, module = _tiny_kernels(tmp_path)
    lines: list[str] = []
    with compiled.announce(lines.append):
        done = compiled.warm_up("tiny", lambda: module.twice(1.0), about_s=1.0, kernel=module.twice)
        again = compiled.warm_up("tiny", lambda: 1 / 0, about_s=1.0, kernel=module.twice)
    assert again is done and done in compiled.warm_ups()
    assert done.compiled >= 1 and done.cache == compiled.cache_location(module.twice)
    assert lines[0].startswith("tiny: compiling the kernels once, about 1 s")
    assert f"kept in {done.cache}" in lines[0]
    assert lines[1].startswith("tiny: kernels compiled in") and len(lines) == 2
    # Another process (here: a new dispatcher of the same source) loads it: nothing to say.
    spec.loader.exec_module(module)
    lines.clear()
    with compiled.announce(lines.append):
        loaded = compiled.warm_up(
            "tiny again", lambda: module.twice(1.0), about_s=1.0, kernel=module.twice
        )
    assert loaded.compiled == 0 and lines == []


def test_the_command_line_says_when_it_compiles(tmp_path, monkeypatch, capsys):
    import compare.cli

    _, module = _tiny_kernels(tmp_path)

    def command(args) -> int:
        compiled.warm_up("tiny cli", lambda: module.twice(1.0), about_s=2.0, kernel=module.twice)
        return 0

    monkeypatch.setattr(compare.cli, "_cmd_list", command)
    assert compare.cli.main(["list"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("tiny cli: compiling the kernels once, about 2 s")
    assert err[1].startswith("tiny cli: kernels compiled in")


def test_the_harness_keeps_the_collector_out_of_the_timed_steps(monkeypatch):
    """No collection can start inside a controller's step (the collector is paused there),
    the setup's objects are frozen for the run, and both are undone afterwards. Where the
    interpreter starts with objects frozen already (CPython 3.12.1 starts with a few
    hundred), the harness leaves that freeze alone."""
    from analytic import NullSpaceController
    from compare.harness import simulate

    seen = []
    compute = NullSpaceController.compute

    def spy(self, state, stack):
        seen.append((gc.isenabled(), gc.get_freeze_count() > 0))
        return compute(self, state, stack)

    monkeypatch.setattr(NullSpaceController, "compute", spy)
    assert gc.isenabled()
    before = gc.get_freeze_count()
    run = simulate(
        load_scenario("reach_gaze", duration=0.01),
        driver="analytic",
        evaluate=["analytic"],
        mode="closed",
    )
    assert run.steps == 5 and seen == [(False, True)] * 5
    assert gc.isenabled() and gc.get_freeze_count() == before


# The numerics-heavy files, run again with numba's portable code generation (no FMA, no AVX:
# another rounding of every compiled kernel, as on another CPU) in a cache of its own. BLAS is
# left as the environment sets it.
PORTABLE_FILES = (
    "tests/test_analytic_kernels.py",
    "tests/test_hqp_kernels.py",
    "tests/test_hqp_equivalence.py",
    "tests/test_twin.py",
    "tests/test_bounds.py",
    "tests/test_robust_hierarchy.py",
    "tests/test_analytic_regression.py",
    "tests/test_force_tasks.py",
)


def test_the_numerics_hold_under_a_second_code_generation(tmp_path):
    cache = ROOT / "tests" / "__pycache__" / "numba-generic"  # git-ignored, kept between runs
    try:
        cache.mkdir(parents=True, exist_ok=True)
    except OSError:
        cache = tmp_path / "numba-generic"
    env = {**os.environ, "NUMBA_CPU_NAME": "generic", "NUMBA_CACHE_DIR": str(cache)}
    run = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *PORTABLE_FILES],
        capture_output=True,
        text=True,
        timeout=1800,
        env=env,
        cwd=ROOT,
    )
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-2000:]
    assert " passed" in run.stdout.splitlines()[-1]
