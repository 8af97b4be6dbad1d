"""The signal names of nlhinf.interop.python_control's systems are those its docstring states:
states e1 … v1 … F1 …, inputs u1 … then d0_1 … d1_1 … d2_1 …, outputs y1 … (two joints here)."""

from __future__ import annotations

import pytest

import nlhinf

pytest.importorskip("control")
from nlhinf.interop import python_control as pc  # noqa: E402


def test_plant_signal_names():
    sys = pc.plant(nlhinf.Problem(nlhinf.Plant(), (0.1, 0.3)))
    assert sys.state_labels == ["e1", "e2", "v1", "v2", "F1", "F2"]
    assert sys.input_labels == ["u1", "u2", "d0_1", "d0_2", "d1_1", "d1_2", "d2_1", "d2_2"]
    assert sys.output_labels == ["y1", "y2"]
