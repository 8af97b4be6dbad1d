"""Argument checks of the public design functions: a bad argument is refused by name."""

import numpy as np
import pytest

import nlhinf
from nlhinf import Problem, gamma_iteration
from nlhinf.design.riccati import solve_game_are
from nlhinf.errors import ParameterError

I2 = np.eye(2)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(A=np.ones((2, 3))), "A"),
        (dict(Bw=np.ones((3, 1))), "Bw"),
        (dict(Bu=np.ones((3, 2))), "Bu"),
        (dict(Q=np.ones((3, 3))), "Q"),
        (dict(gamma=0.0), "gamma"),
    ],
)
def test_solve_game_are_refuses_a_bad_shape_by_name(kwargs, name):
    args = dict(A=-I2, Bw=I2, Bu=I2, Q=I2, gamma=2.0) | kwargs
    with pytest.raises(ParameterError) as info:
        solve_game_are(args["A"], args["Bw"], args["Bu"], args["Q"], args["gamma"], definite=True)
    assert info.value.name == name


def test_solve_game_are_scalar_closed_form():
    # aᵀx + xa + q + x(γ⁻²bw² − bu²)x = 0 with a = −1, q = 1, γ = 2, bw = bu = 1:
    # −0.75 x² − 2x + 1 = 0, stabilizing root x = (−2 + √7) / 1.5
    s = solve_game_are(-np.eye(1), np.eye(1), np.eye(1), np.eye(1), 2.0, definite=True)
    assert s.ok and s.X[0, 0] == pytest.approx((-2.0 + np.sqrt(7.0)) / 1.5, rel=1e-12)


@pytest.mark.parametrize("gamma_range", [(5.0, 5.0), (6.0, 5.0), (0.0, 5.0)])
def test_gamma_range_must_be_increasing_and_positive(gamma_range):
    problem = Problem(nlhinf.Plant(), nlhinf.PAPER_Q_DESIRED, rho=1.45, eps=0.8, v_bar=0.05)
    with pytest.raises(ParameterError) as info:
        gamma_iteration(problem, gamma_range=gamma_range)
    assert info.value.name == "gamma_range"


def test_a_failed_riccati_record_says_false_and_why():
    # a = 1 with no input at all: the stable subspace is not a graph, X does not exist
    s = solve_game_are(np.eye(1), np.zeros((1, 1)), np.zeros((1, 1)), np.eye(1), 2.0, definite=True)
    assert s.ok is False and s.reason.startswith("C1: the stable invariant subspace of (13) is not a graph")


@pytest.mark.parametrize(
    "friction, entry, origin",
    [
        (nlhinf.DahlFriction(fc=(1e-300, 1.0)), "A1[4, 4]", "the friction's leak Λ at v_bar"),
        (nlhinf.DahlFriction(sigma1=(1e300, 1.0)), "A1[4, 2]", "the friction's ∂ṡ/∂v"),
        (nlhinf.LuGreFriction(sigma0=(1e-300, 1e5)), "B1[2, 4]", "M(q_d)⁻¹ and the friction's ∂F/∂w2"),
        # ∂ż/∂w2 = 1/σ0 has no entry in the table of origins
        (nlhinf.LuGreFriction(sigma0=(1e-300, 1e5), sigma1=(0.0, 316.0)), "B1[4, 4]", "the plant's coefficients"),
    ],
)
def test_an_unrepresentable_linearization_names_the_entry_and_its_origin(friction, entry, origin):
    problem = Problem(nlhinf.Plant(friction=friction), nlhinf.PAPER_Q_DESIRED, rho=1.45, eps=0.8, v_bar=0.05)
    with pytest.raises(ParameterError) as info:
        nlhinf.linearize(problem)
    assert info.value.name == "plant"
    assert f"<synthesis model entry {entry}" in str(info.value.value)
    assert f"(this one is {origin})" in info.value.rule
