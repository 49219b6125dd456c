"""Mutated scenario files never end in a traceback.

Each file is a library scenario with one change (tests/scenario_mutants.py): a key dropped, a
value of another type, a huge or non-finite number, an unknown name, an empty list, a task kind
swapped. Every outcome must be a scenario or a :class:`CrossWBCError` with a one-line message;
through the command line, a run or exit 2 with one line on stderr.

Most mutations are caught while the file is read, so the bulk of the files only go through
what ``crosswbc compare`` does before simulating (load, ``--duration``, the controller names
of ``[expect]``); a small sample goes through the whole command.
"""

from __future__ import annotations

import collections
import random
import time

import pytest

from compare.cli import main
from compare.controllers import check_expect_names
from scenarios.errors import CrossWBCError
from scenarios.toml_reader import load_scenario
from scenarios.toml_writer import dumps

from .scenario_mutants import LIBRARY, Mutant, mutants, parent_of, value_paths

SEED = 20261222
FILES = 300  # parsed and validated in-process
CLI_SAMPLE = 5  # of which through `crosswbc compare FILE --duration 0.02 --no-render`
NON_STRINGS = ([1, 2], {"x": 1})


def _validate(path) -> str:
    """``ok`` or ``error`` (a one-line CrossWBCError); anything else raises."""
    try:
        scenario = load_scenario(path).with_duration(0.02)
        check_expect_names(scenario)
    except CrossWBCError as err:
        assert "\n" not in str(err), str(err)
        return "error"
    return "ok"


def _write(tmp_path, i: int, mutant: Mutant):
    path = tmp_path / f"m{i:04d}_{mutant.source}.toml"
    path.write_text(mutant.text)
    return path


@pytest.fixture(scope="module")
def validated(tmp_path_factory) -> list[tuple[Mutant, str]]:
    """Each mutant with its outcome: ``ok``, ``error`` or ``crash: ...`` (the finding)."""
    folder = tmp_path_factory.mktemp("mutants")
    start = time.perf_counter()
    out = []
    for i, mutant in enumerate(mutants(FILES, seed=SEED)):
        try:
            outcome = _validate(_write(folder, i, mutant))
        except Exception as err:
            outcome = f"crash: {type(err).__name__}: {err}"
        out.append((mutant, outcome))
    counts = collections.Counter(o if not o.startswith("crash") else "crash" for _, o in out)
    print(f"{FILES} mutated files: {dict(counts)} in {time.perf_counter() - start:.1f} s")
    return out


def test_mutated_files_give_a_scenario_or_a_one_line_error(validated):
    crashes = [f"{m.describe()}: {o}" for m, o in validated if o.startswith("crash")]
    assert not crashes, "\n".join(crashes)
    outcomes = collections.Counter(o for _, o in validated)
    # A fuzz that no longer reaches the parser's checks, or no longer makes a usable file,
    # tests nothing: both outcomes must stay common.
    assert outcomes["error"] > FILES // 2 and outcomes["ok"] > FILES // 20, outcomes


def _string_sites() -> list[tuple[str, tuple]]:
    """Each string-valued key of the library, once per place in the format (``tasks[].kind``
    is one place, whatever the file or index)."""
    import tomllib

    seen, out = set(), []
    for path in sorted(LIBRARY.glob("*.toml")):
        document = tomllib.loads(path.read_text())
        for site in value_paths(document):
            if not isinstance(parent_of(document, site)[site[-1]], str):
                continue
            pattern = tuple("[]" if isinstance(p, int) else p for p in site)
            if pattern not in seen:
                seen.add(pattern)
                out.append((path.stem, site))
    return out


@pytest.mark.parametrize("value", NON_STRINGS, ids=["list", "table"])
def test_every_name_key_refuses_a_list_or_table_in_one_line(tmp_path, value):
    """Names are looked up in registries (claim and task kinds, frames, poses, controllers):
    a list or table there must be refused by type, never hashed (issue 29: ``kind = [1, 2]``
    in a claim was ``TypeError: unhashable type``)."""
    import tomllib

    sites = _string_sites()
    assert len(sites) > 20
    crashes = []
    for i, (source, site) in enumerate(sites):
        document = tomllib.loads((LIBRARY / f"{source}.toml").read_text())
        parent_of(document, site)[site[-1]] = value
        mutant = Mutant(source, "retype", site, value, dumps(document))
        try:
            assert _validate(_write(tmp_path, i, mutant)) in ("ok", "error")
        except Exception as err:
            crashes.append(f"{mutant.describe()}: {type(err).__name__}: {err}")
    assert not crashes, "\n".join(crashes)


def test_mutated_files_through_the_command_line(validated, tmp_path, capsys):
    """A sample of the files, most of them refused at parse time (cheap) and some that run,
    through ``crosswbc compare FILE --duration 0.02 --no-render``: exit 2 with one line on
    stderr, or a finished run (its exit code says how the claims fared)."""
    runnable = [m for m, o in validated if o == "ok"]
    refused = [m for m, o in validated if o == "error"]
    rng = random.Random(SEED)
    sample = rng.sample(refused, CLI_SAMPLE - 1) + rng.sample(runnable, 1)
    for i, mutant in enumerate(sample):
        path = _write(tmp_path, i, mutant)
        out = tmp_path / f"out{i}"
        code = main(["compare", str(path), "--duration", "0.02", "--no-render", "--out", str(out)])
        err = capsys.readouterr().err
        if code == 2:
            lines = [line for line in err.splitlines() if line.strip()]
            assert len(lines) == 1 and "Traceback" not in err, (mutant.describe(), err)
        else:
            assert code in (0, 1, 3, 4), (mutant.describe(), code, err)
            assert (out / "summary.json").is_file(), mutant.describe()
