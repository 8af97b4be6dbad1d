"""Parameter variations of a plant (formulation §8) checked coefficient by coefficient."""

import numpy as np
import pytest

import nlhinf
from nlhinf import LuGreFriction, Plant
from nlhinf.errors import ParameterError


@pytest.mark.parametrize("base", [Plant(), Plant(friction=LuGreFriction())], ids=["dahl", "lugre"])
def test_every_coefficient_is_multiplied_by_its_factor(base):
    nominal = base.coefficients()
    assert base.varied() == base.varied("+5%")  # the default is +5 %
    for kind, factor in (("+5%", 1.05), ("-5%", 0.95), ("plus", 1.05), ("minus", 0.95)):
        varied = base.varied(kind).coefficients()
        assert varied.keys() == nominal.keys()
        for name, value in nominal.items():
            assert varied[name] == value * factor, (kind, name)
    assert base.varied("-5%", fraction=0.2).coefficients() == {k: v * 0.8 for k, v in nominal.items()}
    # random: one uniform draw in [1 − f, 1 + f] per coefficient, in the order of coefficients()
    draws = np.random.default_rng(11).uniform(0.9, 1.1, size=len(nominal))
    random = base.varied("random", seed=11, fraction=0.1).coefficients()
    for (name, value), d in zip(nominal.items(), draws):
        assert random[name] == value * d, name
    assert base.varied("random", seed=11, fraction=0.1) == base.varied("random", seed=11, fraction=0.1)
    assert base.varied("random", seed=12, fraction=0.1) != base.varied("random", seed=11, fraction=0.1)
    assert base.varied("+5%", fraction=0.0) == base.scaled(1.0)


@pytest.mark.parametrize("fraction", [1.0, 1.5, -0.1])
def test_a_fraction_outside_0_1_is_refused_by_name(fraction):
    with pytest.raises(ParameterError) as info:
        Plant().varied("+5%", fraction=fraction)
    assert info.value.name == "fraction"


def test_scaled_by_name_changes_only_the_named_coefficient():
    base = Plant()
    nominal = base.coefficients()
    scaled = base.scaled({"arm.b": 2.0, "friction.fc[1]": 0.5}).coefficients()
    for name, value in nominal.items():
        expected = value * {"arm.b": 2.0, "friction.fc[1]": 0.5}.get(name, 1.0)
        assert scaled[name] == expected, name
    with pytest.raises(ParameterError) as info:
        base.scaled({"arm.nope": 2.0})
    assert info.value.name == "factors"


def test_the_refusals_say_what_is_allowed():
    with pytest.raises(ParameterError, match="a random variation needs an integer seed >= 0") as info:
        Plant().varied("random")
    assert info.value.name == "seed"
    with pytest.raises(ParameterError, match='must be "\\+5%", "-5%" or "random"') as info:
        Plant().varied("+6%")
    assert info.value.name == "kind"


def test_a_factor_that_is_not_positive_is_refused_by_name():
    with pytest.raises(ParameterError) as info:
        Plant().scaled(0.0)
    assert info.value.name == "factors"
    with pytest.raises(ParameterError) as info:
        Plant().scaled({"arm.b": -1.0})
    assert info.value.name == "factors['arm.b']"
    with pytest.raises(ParameterError) as info:
        Plant().scaled({"arm.nope": 2.0, "arm.b": 1.0})
    assert info.value.value == ["arm.nope"] and "unknown coefficient names" in info.value.rule


def test_a_urdf_plant_takes_coefficients_by_name_as_a_campaign_sets_them():
    """Plant.with_coefficients (and the campaign's plant_with) sets a URDF arm's inertia scales
    through UrdfArm.with_coefficients (the campaign's own copy of the rule once failed on them)."""
    pytest.importorskip("nlhinf._urdf")
    from nlhinf.study.campaign.engine import plant_with

    arm = nlhinf.UrdfArm.from_urdf("example-robot-data:ur5")
    plant = nlhinf.Plant(arm, nlhinf.DahlFriction(fv=[1.0] * 6, sigma1=[10.0] * 6, fc=[2.0] * 6))
    name = f"arm.inertia_scale[{arm.joint_names[1]}]"
    varied = plant_with(plant, {name: 1.2, "friction.fc[3]": 2.5})
    assert varied.arm == arm.with_coefficients({**arm.coefficients(), name: 1.2})
    assert varied.friction.fc == (2.0, 2.0, 2.0, 2.5, 2.0, 2.0)
    assert varied.coefficients() == {**plant.coefficients(), name: 1.2, "friction.fc[3]": 2.5}
    # the mass matrix really changed, by the scaled body's share only
    q = np.zeros(6)
    assert not np.allclose(varied.arm.mass(q), plant.arm.mass(q))
    with pytest.raises(nlhinf.ParameterError, match="unknown coefficient names"):
        plant.with_coefficients({"arm.m11": 1.0})
