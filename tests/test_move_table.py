"""A [move] table written by MoveSpec.to_toml_lines reads back as the same MoveSpec, in both of
its forms (a given duration; "auto" with the two fractions), alone and inside a scenario file."""

from __future__ import annotations

import numpy as np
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


@pytest.mark.parametrize(
    "table, message",
    [
        ({"duration": "soon"}, "[move] duration: expected a time [s] or \"auto\", got 'soon'"),
        ({"duration": -2.5}, "[move] duration: must be a finite time > 0 [s], got -2.5"),
        ({"velocity_fraction": 0}, "[move] velocity_fraction: must be a number in (0, 1], got 0"),
        ({"torque_fraction": 0.0}, "[move] torque_fraction: must be a number in (0, 1], got 0.0"),
        ({"torque_fraction": 1.25}, "[move] torque_fraction: must be a number in (0, 1], got 1.25"),
    ],
)
def test_read_move_refuses_naming_the_key_the_value_and_the_rule(table, message):
    with pytest.raises(nlhinf.ScenarioError) as info:
        read_move(table, nlhinf.ScenarioError)
    assert str(info.value) == message


def test_an_auto_move_keeps_its_peak_speed_within_the_fraction_of_the_velocity_limits():
    """The speed rule in closed form (control/tracking.py): a minimum-jerk move of duration T
    peaks at (15/8)|Δq|/T, so T ≥ (15/8)|Δq|/(fraction · v_max) on every joint with a limit."""
    model = nlhinf.robot_example("ur5").model
    v_max = np.asarray(model.arm.velocity_limit, dtype=float)
    q0 = np.zeros(model.dof)
    q_d = np.array([1.5, -1.0, 1.2, 0.8, -0.9, 1.1])
    durations = {}
    for f in (0.2, 0.5):
        move = MoveSpec(velocity_fraction=f, torque_fraction=1.0).resolve(model, q0, q_d)
        bound = float(np.max(15 / 8 * np.abs(q_d - q0) / (f * v_max)))
        assert move.duration >= bound * (1 - 1e-12), f
        durations[f] = move.duration
    assert durations[0.2] > durations[0.5]  # the speed binds: a smaller fraction, a slower move
