"""nlhinf's linear models as python-control StateSpace objects, cross-checked with python-control
and SLICOT (through slycot): H∞ norms, interconnections by signal name, γ* of the augmented
(integral) problem at ε = 0."""

import math

import numpy as np
import pytest

import nlhinf
from nlhinf.analysis.l2gain import LinearLoop, hinf_norm
from nlhinf.design.closed_loop import implemented_closed_loop
from nlhinf.interop import python_control as pc

control = pytest.importorskip("control")
slycot = pytest.importorskip("slycot")

QD = np.array(nlhinf.PAPER_Q_DESIRED)
LIMITED = nlhinf.Plant(torque_limit=40.0)
W = nlhinf.Weights(u=0.0147, e=46.2, v=0.5, i=33.9, noise=1.6e-3, torque=1.77, friction=0.274)


@pytest.fixture(scope="module")
def designs():
    return {
        "paper": nlhinf.Problem.paper().synthesize(350.0),
        "weighted-integral": nlhinf.Problem(LIMITED, QD, weights=W).synthesize(60.0),
        "weighted": nlhinf.Problem(LIMITED, QD, weights=nlhinf.Weights(**{**W.to_dict(), "i": 0.0})).synthesize(60.0),
        "tuned": nlhinf.weighted_design(LIMITED, QD),
    }


@pytest.mark.parametrize("name", ["paper", "weighted-integral", "weighted", "tuned"])
@pytest.mark.parametrize("implemented", [True, False], ids=["implemented", "synthesized"])
def test_hinf_norm_of_the_closed_loop_agrees_with_python_control(designs, name, implemented):
    sys = pc.closed_loop(designs[name], implemented=implemented)
    ours = hinf_norm(LinearLoop(sys.A, sys.B, sys.C))
    theirs = control.norm(sys, "inf", tol=1e-12)  # SLICOT ab13dd
    assert ours.stable
    assert ours.value == pytest.approx(theirs, rel=1e-9)  # (the issue asks for 1e-6)
    if not implemented:
        assert theirs < designs[name].gamma  # the synthesized loop keeps its bound


def test_closed_loop_signals_are_named(designs):
    d = designs["weighted-integral"]
    sys = pc.closed_loop(d)
    assert sys.input_labels == ["w0_1", "w0_2", "w1_1", "w1_2", "w2_1", "w2_2"]
    assert sys.output_labels == ["z_u1", "z_u2", "z_e1", "z_e2", "z_v1", "z_v2", "z_i1", "z_i2"]
    assert sys.state_labels[:6] == ["e1", "e2", "v1", "v2", "F1", "F2"]
    assert sys.state_labels[6:] == nlhinf.HinfRegulator(d).state_labels
    syn = pc.closed_loop(d, implemented=False)
    assert syn.input_labels[-2:] == ["w3_1", "w3_2"] and syn.nstates == 16
    g = pc.generalized_plant(d)
    assert g.input_labels == list(d.model.disturbance_labels) + ["ut1", "ut2"]
    assert g.output_labels[-4:] == ["yt_y1", "yt_y2", "yt_sigma1", "yt_sigma2"]


def test_interconnecting_plant_and_regulator_by_name_gives_the_closed_loop(designs):
    # python-control closes the loop from the named signals; its poles are our closed loop's.
    for name in ("paper", "weighted-integral", "tuned"):
        d = designs[name]
        plant, reg = pc.plant(d), pc.regulator(d)
        loop = control.interconnect(
            [plant, reg], inplist=["d0_1", "d0_2", "d1_1", "d1_2", "d2_1", "d2_2"], outlist=["y1", "y2"]
        )
        ours = np.linalg.eigvals(implemented_closed_loop(d).A)
        theirs = loop.poles()
        np.testing.assert_allclose(
            np.sort_complex(theirs), np.sort_complex(ours), rtol=1e-7, atol=1e-9 * np.max(np.abs(ours))
        )


def test_plant_statespace_is_the_physical_linearization(designs):
    d = designs["weighted-integral"]
    plant = pc.plant(d)
    m = d.model
    np.testing.assert_array_equal(plant.A, m.A1[:6, :6])
    np.testing.assert_allclose(plant.B[:, :2], m.B2_physical[:6], rtol=1e-15)
    # the physical torque disturbance enters like u; the friction one as ṡ += d2; d0 only in y
    np.testing.assert_allclose(plant.B[:, 4:6], plant.B[:, :2], rtol=1e-14)
    np.testing.assert_array_equal(plant.B[4:6, 6:8], np.eye(2))
    np.testing.assert_array_equal(plant.B[:, 2:4], 0.0)
    np.testing.assert_array_equal(plant.D[:, 2:4], np.eye(2))
    # the same with the paper's unit weights and with a zero friction weight (column rebuilt)
    p0 = pc.plant(nlhinf.Problem(LIMITED, QD, weights=nlhinf.Weights(**{**W.to_dict(), "friction": 0.0})))
    np.testing.assert_allclose(p0.B, plant.B, rtol=1e-14, atol=1e-15)
    lit = pc.plant(d, literal=True)
    np.testing.assert_array_equal(lit.A, m.A1_literal[:6, :6])


def sb10ad_gamma(P, ncon, nmeas):
    """γ_opt of SLICOT's sb10ad on a generalized plant, refined as in tests/test_synthesis.py."""
    n, m, p = P.nstates, P.ninputs, P.noutputs
    coarse = slycot.sb10ad(n, m, p, ncon, nmeas, 1e3, P.A, P.B, P.C, P.D, job=1, gtol=1e-6)[0]
    gtol = 1e-9 * coarse
    out = slycot.sb10ad(n, m, p, ncon, nmeas, 2.0 * coarse, P.A, P.B, P.C, P.D, job=1, gtol=gtol)
    return out[0], gtol, out[-1]


@pytest.mark.parametrize(
    "weights",
    [
        nlhinf.Weights(u=0.05, e=10.0, i=5.0, noise=1e-2, torque=1.0, friction=0.5),
        nlhinf.Weights(u=0.1, e=3.0, v=1.0, i=2.0, noise=3e-2, torque=0.5, friction=1.0),
    ],
    ids=["integral", "integral+velocity"],
)
def test_gamma_star_of_the_augmented_problem_at_eps0_equals_sb10ad(weights):
    pr = nlhinf.Problem(LIMITED, QD, eps=0.0, weights=weights)
    P = pc.generalized_plant(pr)
    m = nlhinf.linearize(pr)
    g_sb, gtol, rcond = sb10ad_gamma(P, ncon=2, nmeas=m.C2.shape[0])
    assert np.all(rcond[2:] > 1e-13)
    search = pr.gamma_iteration(rtol=1e-6)
    tol_sb = 2.0 * gtol / g_sb
    assert -tol_sb - 1e-6 <= search.gamma_star / g_sb - 1.0 <= 1e-6 + tol_sb
    assert math.isfinite(search.gamma_star)


def test_interop_refuses_what_it_cannot_convert(designs):
    with pytest.raises(TypeError):
        pc.plant("not a model")
    with pytest.raises(TypeError):
        pc.regulator(designs["paper"].model)
    with pytest.raises(TypeError):
        pc.closed_loop(nlhinf.Problem.paper())
