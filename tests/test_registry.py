"""The one controller registry (nlhinf.control.registry): every kind by name in scenario files,
simulate, the tuner's families, compare's contenders and campaigns."""

import json

import numpy as np
import pytest

import nlhinf
from nlhinf.control.registry import KINDS, tunable
from nlhinf.study.scenario import load_scenario, scenario_from_dict, scenario_to_toml

TABLES = [
    {"type": "hinf", "initial_estimate": "measurement", "anti_windup": False, "torque_limit": [30.0, 20.0]},
    {"type": "pd_gravity", "kp": [900.0, 60.0], "kd": 40.0, "tf": 0.005},
    {"type": "pid", "kp": 900.0, "ki": 300.0, "kd": 90.0, "anti_windup": "conditional", "gravity": "target"},
    {"type": "friction_observer", "kp": 900.0, "kd": 90.0, "ko": 3.0},
    {"type": "hinf_paper", "rho": 1.45, "eps": 0.8, "v_bar": 0.05, "gamma_ratio": 2.0},
    {"type": "hinf_weighted", "u": 0.006, "e": 70.0, "v": 5.0, "i": 9.0, "noise": 0.002, "friction": 300.0},
    {"type": "adrc", "omega_o": [150.0, 300.0], "omega_c": 20.0},
]


@pytest.mark.parametrize("table", TABLES, ids=lambda t: t["type"])
def test_every_kind_runs_from_a_scenario_file_through_simulate(tmp_path, table):
    from nlhinf.cli import main

    s = scenario_from_dict({"robot": {"torque_limit": 40.0}, "controller": table, "simulation": {"horizon": 0.2}})
    for key, value in table.items():  # every given key reaches the params, as given
        if key != "type":
            assert s.controller_params[key] == (tuple(value) if isinstance(value, list) else value)
    path = tmp_path / "s.toml"
    path.write_text(scenario_to_toml(s))
    again = load_scenario(path)
    assert again.controller == s.controller and again.controller_params == s.controller_params
    assert main(["simulate", str(path), "--out", str(tmp_path / "out")]) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["scenario"] == str(path)
    r = nlhinf.simulate(s.true_plant(), s.make_controller(), horizon=0.2, q0=s.q0)
    assert np.all(np.isfinite(r.x)) and np.max(np.abs(r.tau)) <= 40.0 + 1e-9


def test_the_registry_is_the_one_list_of_families_contenders_and_scenario_types():
    from nlhinf.study import compare
    from nlhinf.tuning import FAMILIES, default_spec

    assert set(tunable()) <= set(KINDS) and "hinf" in KINDS and "hinf" not in tunable()
    assert tuple(default_spec().families) == tunable()
    assert set(FAMILIES) >= set(tunable())
    assert [k for k, _ in compare.CONTENDERS] == ["paper"] + [k for k in tunable() if KINDS[k].hinf] + [
        k for k in tunable() if not KINDS[k].hinf
    ]
    assert set(compare.HINF_KEYS) == {"paper"} | {k for k in tunable() if KINDS[k].hinf}


def test_a_family_builds_what_the_scenario_kind_builds_from_the_same_params():
    """The tuner's family is the kind at its search space's params: the same controller."""
    from nlhinf.tuning import get_family
    from nlhinf.tuning.families import DesignContext

    plant, q_d = nlhinf.Plant(torque_limit=40.0), (0.1, 0.3)
    point = {"omega": 20.0, "zeta": 0.9, "alpha_ratio": 0.2, "tf": 0.01}
    by_family = get_family("pid").make(point, DesignContext(plant, q_d))
    kind = KINDS["pid"]
    by_kind = kind.make(plant, q_d, kind.search.params(point, plant, q_d))
    for attr in ("kp", "ki", "kd", "tf", "tt", "torque_limit"):
        np.testing.assert_array_equal(getattr(by_family, attr), getattr(by_kind, attr))
    m = np.diag(plant.arm.mass(np.array(q_d)))  # Kp = M(ω² + 2ζωα), the modal formula
    np.testing.assert_allclose(by_kind.kp, m * (20.0**2 + 2 * 0.9 * 20.0 * 4.0), rtol=1e-14)


def test_a_campaign_uses_its_scenarios_controller():
    s = scenario_from_dict({"controller": {"type": "pid", "kp": 900.0, "ki": 300.0, "kd": 90.0}})
    plan = nlhinf.Campaign(scenario=s, runs=2).plan()
    assert plan.controller == "pid" and plan.controller_params == s.controller_params
    built = plan.builder(plan.recipe)
    assert isinstance(built, nlhinf.PID)
    np.testing.assert_array_equal(built.ki, [300.0, 300.0])
    with pytest.raises(nlhinf.CampaignError, match="names another controller"):
        nlhinf.Campaign(scenario=s, controller="pd_gravity", controller_params={"kp": 1.0, "kd": 1.0}).plan()


def test_a_kind_built_for_its_period_gets_the_scenarios_period():
    # formulation §11: a period belongs to a design; the scenario's dt·control_every is the one
    from nlhinf.control.registry import KINDS

    assert {name for name, k in KINDS.items() if k.periodic} == {"hinf", "hinf_weighted"}
    # slow enough for the weighted design's RK4 check at 2 ms
    table = {"type": "hinf_weighted", "u": 0.0033, "e": 21.0, "v": 1.0, "i": 10.0, "noise": 0.01, "friction": 30.0}
    s = scenario_from_dict({"controller": table, "simulation": {"horizon": 0.2, "dt": 5e-4, "control_every": 4}})
    reg = s.make_controller()
    assert reg.period == pytest.approx(2e-3)
    with pytest.raises(nlhinf.ParameterError, match="period"):
        nlhinf.simulate(s.true_plant(), reg, horizon=0.2, dt=1e-3)
    assert nlhinf.simulate(s.true_plant(), reg, horizon=0.2, dt=5e-4, control_every=4).control_every == 4
