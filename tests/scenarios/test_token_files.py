"""Round trips of the two export formats and the errors of a malformed scenario filter."""

from __future__ import annotations

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from cafe_ad.nuplan.errors import NuPlanFormatError
from cafe_ad.scenarios.token_files import (
    SCENARIO_FILTER_TARGET,
    read_scenario_filter_tokens,
    read_token_list,
    write_scenario_filter,
    write_token_list,
)

TOKENS = st.lists(st.binary(min_size=8, max_size=8).map(bytes.hex), max_size=30, unique=True)


@settings(max_examples=25, deadline=None)
@given(tokens=TOKENS)
def test_token_list_round_trip(tmp_path_factory, tokens):
    path = tmp_path_factory.mktemp("tl") / "token_list.txt"
    write_token_list(path, tokens, header="strategy balanced\nalpha 0.5")
    assert read_token_list(str(path)) == tokens


@settings(max_examples=25, deadline=None)
@given(tokens=TOKENS)
def test_scenario_filter_round_trip_is_a_devkit_filter(tmp_path_factory, tokens):
    path = tmp_path_factory.mktemp("sf") / "filter.yaml"
    write_scenario_filter(path, tokens)
    doc = yaml.safe_load(path.read_text())
    assert doc["_target_"] == SCENARIO_FILTER_TARGET
    assert doc["scenario_types"] is None and doc["num_scenarios_per_type"] is None and doc["shuffle"] is False
    assert read_scenario_filter_tokens(path) == tokens
    assert read_token_list(path) == tokens  # what split.token_list reads: the YAML as it is


def test_published_style_entries_are_read(tmp_path):
    """Quoted tokens, upper case, and 'log_name, token' pairs all give the token."""
    path = tmp_path / "test14_hard.yaml"
    path.write_text(
        "scenario_tokens:\n  - 'AB01cd02ef03a4b5'\n  - 2021.05.12.22.00.38_veh-35_01008_01518, 0011223344556677\n"
    )
    assert read_scenario_filter_tokens(path) == ["ab01cd02ef03a4b5", "0011223344556677"]


@pytest.mark.parametrize(
    "text, problem",
    [
        ("scenario_types: [a]\n", "no 'scenario_tokens' key"),
        ("scenario_tokens: abc\n", "must be a list"),
        ("scenario_tokens:\n  - zz11\n", "scenario_tokens[0]: not a hex token"),
        ("scenario_tokens: [\n", "not valid YAML"),
    ],
)
def test_malformed_filters_name_the_file_and_the_problem(tmp_path, text, problem):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(NuPlanFormatError) as err:
        read_scenario_filter_tokens(path)
    assert str(path) in str(err.value) and problem in str(err.value)
