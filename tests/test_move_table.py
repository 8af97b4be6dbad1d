"""A [move] table written by MoveSpec.to_toml_lines reads back as the same MoveSpec, in both of
its forms (a given duration; "auto" with the two fractions), alone and inside a scenario file."""

from __future__ import annotations

import pytest

import nlhinf
from nlhinf.study.move_table import MoveSpec, read_move
from nlhinf.study.scenario import scenario_to_toml

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib


@pytest.mark.parametrize("spec", [MoveSpec(duration=1.9), MoveSpec(velocity_fraction=0.37, torque_fraction=0.49)])
def test_to_toml_lines_reads_back_as_the_same_move(spec):
    table = tomllib.loads("\n".join(spec.to_toml_lines()))
    assert list(table) == ["move"]
    assert read_move(table["move"], nlhinf.ScenarioError) == spec


def test_a_scenario_with_a_timed_move_reads_back(tmp_path):
    s = nlhinf.Scenario(controller="pd_gravity", controller_params={"kp": 200.0, "kd": 20.0}, move=MoveSpec(1.9))
    path = tmp_path / "s.toml"
    path.write_text(scenario_to_toml(s))
    assert nlhinf.load_scenario(path).move == MoveSpec(duration=1.9)
