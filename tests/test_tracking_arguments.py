"""Tracking's argument refusals name the argument the user passed."""

from __future__ import annotations

import re

import pytest

import nlhinf
from nlhinf import Tracking
from nlhinf.control.tracking import Move


@pytest.mark.parametrize("name", ["feedforward", "friction_feedforward"])
def test_a_flag_that_is_not_a_bool_is_refused_by_its_name(name):
    plant = nlhinf.Plant()
    pd = nlhinf.PDGravity(plant, (0.1, 0.3), kp=[200.0, 80.0], kd=[20.0, 8.0], tf=0.01)
    with pytest.raises(TypeError, match="^" + re.escape(f"{name}='yes': must be True or False") + "$"):
        Tracking(pd, Move((0.0, 0.0), (0.1, 0.3), 1.0), **{name: "yes"})
