"""The paper study's L2 experiments (nlhinf.analysis.l2gain), against their definitions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import nlhinf
from nlhinf.analysis import l2gain


@pytest.fixture(scope="module")
def design():
    return nlhinf.Problem.paper().synthesize(350.0)


def test_paper_disturbances_are_the_set_at_the_peak_frequency_with_noise_cut_at_four_times_it():
    """One sinusoid at the peak frequency f [rad/s] along the peak direction, noise cut off at 4 f
    (in Hz: 4 f / 2π), both for 20 periods (formulation §9)."""
    f, d = 3.7, np.array([0.6, 0.0, 0.8, 0.0, 0.0, 0.0])
    peak = l2gain.HinfNorm(1.0, f, d, True)
    got = l2gain.paper_disturbances(1e-3, 40_000, peak, 0.05, 5)
    want = l2gain.disturbance_set(
        1e-3, 40_000, 2, 0.05, 5, frequencies=(f,), noise_cutoff_hz=4 * f / (2 * np.pi), direction=d, periods=20.0
    )
    assert list(got) == list(want)
    for name in want:
        np.testing.assert_array_equal(got[name], want[name], err_msg=name)
    # on for the shorter of 20 periods (20·2π/3.7 ≈ 34 s) and T/2 = 20 s
    t_off = min(20 * 2 * np.pi / f, 40.0 / 2)
    sine = got[f"sinusoid {f:.3g} rad/s"]
    assert np.all(sine[int(np.ceil(t_off / 1e-3)) + 1 :] == 0)


def test_empirical_l2_without_a_peak_computes_the_true_loops(design):
    short = dict(horizon=1.0, dt=1e-3)
    given = l2gain.empirical_l2(design, peak=l2gain.peak_of_true_loop(design), **short)
    found = l2gain.empirical_l2(design, **short)
    assert [dataclasses.astuple(e) for e in found] == [dataclasses.astuple(e) for e in given]


def test_a_loop_that_drives_the_conserved_dahl_quantity_even_slightly_is_refused(design):
    """ℓ A = 0 is what makes the restriction exact; a loop with ℓ A of 1e-6 ‖A‖ is refused
    (the rule's tolerance is 1e-9 ‖A‖: round-off of A's assembly, not a modelling error)."""
    n = design.model.dof
    loop = l2gain.linear_closed_loop(design, literal=True)
    inputs = slice(0, 2 * n)
    l2gain.without_conserved_dahl_mode(loop, design, inputs)  # the loop itself is accepted
    A = loop.A.copy()
    A[2 * n, 0] += 1e-6 * np.linalg.norm(loop.A)  # ṡ1 now depends a little on e1 beyond σ1 v1
    with pytest.raises(ValueError, match="conserved Dahl quantity"):
        l2gain.without_conserved_dahl_mode(l2gain.LinearLoop(A, loop.B, loop.C), design, inputs)
    B = loop.B.copy()
    B[2 * n, 0] = 1e-9  # an input on ṡ1: ℓ B ≠ 0
    with pytest.raises(ValueError, match="conserved Dahl quantity"):
        l2gain.without_conserved_dahl_mode(l2gain.LinearLoop(loop.A, B, loop.C), design, inputs)


def loop_of(A, B, C):
    return l2gain.LinearLoop(np.asarray(A, float), np.asarray(B, float), np.asarray(C, float))


def test_an_eigenvalue_at_the_stability_margin_counts_as_unstable():
    """max Re λ ≥ −1e-9 · max(1, |λ|max) is 'not Hurwitz' (inf), the boundary included."""
    at = l2gain.hinf_norm(loop_of([[-1e-9, 0.0], [0.0, -0.5]], [[1.0], [1.0]], [[1.0, 1.0]]))
    assert at.value == np.inf and not at.stable
    inside = l2gain.hinf_norm(loop_of([[-2e-9, 0.0], [0.0, -0.5]], [[1.0], [1.0]], [[1.0, 1.0]]))
    assert inside.stable and np.isfinite(inside.value)


def test_a_peak_below_the_sweeps_lowest_frequency_is_the_sweeps_value():
    """G(s) = s/(s² + 2ζω0 s + ω0²) with ω0 = 5e-5 rad/s (below w_min = 1e-4) peaks at ω0 with
    1/(2ζω0); the sweep's grid point next to 0 is the damped frequency ω0·√(1−ζ²) (from the
    eigenvalues), where the gain is within 15 % of the peak (ζ = 0.5)."""
    w0, zeta = 5e-5, 0.5
    A = [[0.0, 1.0], [-(w0**2), -2 * zeta * w0]]
    peak = l2gain.hinf_norm(loop_of(A, [[0.0], [1.0]], [[0.0, 1.0]]))
    exact = 1 / (2 * zeta * w0)
    assert peak.stable and 0.85 * exact <= peak.value <= exact * (1 + 1e-9)
    assert peak.frequency == pytest.approx(w0 * np.sqrt(1 - zeta**2), rel=1e-9)
