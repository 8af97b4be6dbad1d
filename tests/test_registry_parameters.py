"""A searched parameter's box must be finite with low < high (and low > 0 on a log scale)."""

from __future__ import annotations

import math

import pytest

from nlhinf.control.registry import Parameter
from nlhinf.errors import ParameterError


@pytest.mark.parametrize(
    "low, high", [(2.0, 1.0), (1.0, 1.0), (-math.inf, 1.0), (1.0, math.inf), (math.nan, 1.0), (1.0, math.nan)]
)
def test_a_box_that_is_not_finite_with_low_below_high_is_refused(low, high):
    with pytest.raises(ParameterError, match=r"kp\.low/high=.*must be finite with low < high"):
        Parameter("kp", low, high, log=False)


def test_a_log_scale_needs_a_positive_low_and_a_good_box_is_accepted():
    with pytest.raises(ParameterError, match=r"kp\.low=0\.0: must be > 0 on a log scale"):
        Parameter("kp", 0.0, 1.0)
    p = Parameter("kp", 1.0, 100.0)
    assert (p.value(0.0), p.value(0.5), p.value(1.0)) == pytest.approx((1.0, 10.0, 100.0), rel=1e-12)


def test_an_unknown_kind_is_refused_naming_type_its_value_and_the_kinds():
    from nlhinf.control.registry import KINDS, get_kind

    with pytest.raises(ParameterError) as info:
        get_kind("pdd")
    assert (info.value.name, info.value.value) == ("type", "pdd")
    assert info.value.rule == "expected one of " + ", ".join(repr(k) for k in KINDS)
    assert "'pid'" in info.value.rule and "'hinf'" in info.value.rule


def test_a_key_of_no_kind_is_refused_with_the_kinds_keys_and_one_of_another_kind_with_its_kind():
    from nlhinf.control.registry import get_kind, read_params

    with pytest.raises(ParameterError) as info:
        read_params(get_kind("pd_gravity"), {"kp": 1.0, "kd": 1.0, "zeta": 2.0}, 2)
    assert (info.value.name, info.value.value) == ("zeta", 2.0)
    assert info.value.rule == "unknown key; expected one of type, kp, kd, tf, torque_limit"
    with pytest.raises(ParameterError) as info:
        read_params(get_kind("pd_gravity"), {"kp": 1.0, "kd": 1.0, "ki": 2.0}, 2)
    assert info.value.rule == 'only for type = "pid" (not a key of type = "pd_gravity")'


def test_a_kind_at_a_point_needs_exactly_its_search_parameters_and_builds_the_kinds_controller():
    import nlhinf
    from nlhinf.control.registry import get_kind

    plant, q_d = nlhinf.Plant(torque_limit=(40.0, 40.0)), (0.1, 0.3)
    pd = get_kind("pd_gravity")
    names = sorted(p.name for p in pd.search.parameters)
    point = {name: 0.5 for name in names}
    c = pd.tuned(point, plant, q_d)
    assert isinstance(c, nlhinf.PDGravity)
    # the point's params, built by make: the same controller
    again = pd.make(plant, q_d, pd.search.params(dict(point), plant, q_d))
    assert repr(c) == repr(again)
    with pytest.raises(ParameterError) as info:
        pd.tuned({names[0]: 0.5}, plant, q_d)
    assert info.value.name == "params" and info.value.rule == f"family 'pd_gravity' needs exactly {names}"
    with pytest.raises(ParameterError) as info:
        get_kind("hinf").tuned({}, plant, q_d)
    assert (info.value.name, info.value.value) == ("family", "hinf")
    assert info.value.rule == "this controller kind has no tuning search space"
