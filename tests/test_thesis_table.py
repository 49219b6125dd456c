"""The optional [thesis] table of scenario files: which figures of the dissertation a scenario
reproduces and how it departs from them (docs/scenarios.md)."""

from __future__ import annotations

import tomllib

import pytest

import scenarios as sc


@pytest.fixture(scope="module")
def base() -> dict:
    return tomllib.loads(sc.load_scenario("push").to_toml())


def _parse(base: dict, thesis) -> sc.Scenario:
    return sc.parse_scenario({**base, "thesis": thesis}, file="my.toml")


def test_the_table_is_read_and_written_back(base):
    s = _parse(base, {"figures": ["4.13", "4.12"], "tables": ["3.1"], "departs": "G1"})
    assert s.thesis.figures == ("4.13", "4.12") and s.thesis.tables == ("3.1",)
    again = sc.parse_scenario(tomllib.loads(s.to_toml()), file="my.toml")
    assert again.thesis == s.thesis
    bare = {k: v for k, v in base.items() if k != "thesis"}
    assert sc.parse_scenario(bare, file="my.toml").thesis == sc.scenario.Thesis()
    assert "[thesis]" not in sc.parse_scenario(bare, file="my.toml").to_toml()


@pytest.mark.parametrize(
    ("thesis", "message"),
    [
        ({"figures": ["fig 2.9"]}, "key 'thesis.figures': expected the dissertation's figures"),
        ({"figures": ["2.9", 3]}, "key 'thesis.figures': expected a list of figure numbers"),
        ({"figures": ["2.9", "2.9"]}, "'2.9' is listed twice"),
        ({"figures": []}, "expected a non-empty list of figure numbers"),
        ({"tables": ["1.1"]}, "key 'thesis.tables': expected the dissertation's tables"),
        ({"figure": ["2.9"]}, "did you mean 'figures'?"),
        ({"departs": 3}, "key 'thesis.departs': expected a string, got 3"),
        (3, "key 'thesis': expected a table"),
    ],
)
def test_a_bad_table_is_a_one_line_error(base, thesis, message):
    with pytest.raises(sc.ScenarioError) as err:
        _parse(base, thesis)
    assert message in str(err.value) and "\n" not in str(err.value)
    assert str(err.value).startswith("my.toml: ")
