"""The signal names of nlhinf.interop.python_control's systems are those its docstring states:
states e1 … v1 … F1 …, inputs u1 … then d0_1 … d1_1 … d2_1 …, outputs y1 … (two joints here)."""

from __future__ import annotations

import numpy as np
import pytest

import nlhinf

pytest.importorskip("control")
from nlhinf.interop import python_control as pc  # noqa: E402


def test_plant_signal_names():
    sys = pc.plant(nlhinf.Problem(nlhinf.Plant(), (0.1, 0.3)))
    assert sys.state_labels == ["e1", "e2", "v1", "v2", "F1", "F2"]
    assert sys.input_labels == ["u1", "u2", "d0_1", "d0_2", "d1_1", "d1_2", "d2_1", "d2_2"]
    assert sys.output_labels == ["y1", "y2"]


@pytest.fixture(scope="module")
def design():
    return nlhinf.Problem.paper().synthesize(350.0)


def test_the_synthesized_closed_loops_states_are_the_plants_then_xi(design):
    sys = pc.closed_loop(design, implemented=False)
    plant_states = ["e1", "e2", "v1", "v2", "F1", "F2"]
    assert sys.state_labels == plant_states + ["xi_" + s for s in plant_states]


@pytest.mark.parametrize("implemented", [True, False])
def test_the_literal_closed_loop_keeps_the_conserved_friction_modes_at_zero(design, implemented):
    """literal=True: the leak-free plant and drift keep n = 2 eigenvalues at 0 (not stable); the
    synthesis model's leak ε moves them into the left half-plane."""
    lit = np.linalg.eigvals(pc.closed_loop(design, implemented=implemented, literal=True).A)
    leak = np.linalg.eigvals(pc.closed_loop(design, implemented=implemented, literal=False).A)
    scale = np.max(np.abs(lit))
    assert np.sum(np.abs(lit) < 1e-8 * scale) >= 2
    assert np.max(leak.real) < 0


def test_the_systems_are_named(design):
    assert pc.plant(design).name == "nlhinf_plant"
    assert pc.generalized_plant(design).name == "nlhinf_generalized_plant"
    assert pc.closed_loop(design).name == "nlhinf_closed_loop"


def test_without_python_control_a_call_says_how_to_install_it(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "control", None)  # `import control` now raises ImportError
    with pytest.raises(ImportError) as info:
        pc.plant(nlhinf.Problem.paper())
    assert str(info.value) == (
        "nlhinf.interop.python_control needs python-control: pip install control "
        "(and slycot for control.norm(sys, 'inf') and hinfsyn)"
    )
