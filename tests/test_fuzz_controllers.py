"""Issue #13, class 4 on the path a real-time user relies on most: ``controller.step(y, dt)``.

It never returns a non-finite torque. A measurement that is not finite or beyond the
controller's ``state_bound``, and a step whose torque would not be finite or whose state would
leave the bound, raise ``nlhinf.ControllerFault`` with the state exactly as before the call; the
controller keeps working with the next good measurement. (Before: ``step((1e300, 1e300), dt)``
left ξ NaN and every later step returned NaN torques without an error.)

The oracle of "state unchanged" is a twin controller that is given only the calls that were
accepted: after any sequence, the two must agree to the bit.
"""

import math
import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nlhinf
from nlhinf import ControllerFault, ParameterError, Plant

SCALE = float(os.environ.get("NLHINF_FUZZ_SCALE", "1"))
Q_D = np.array([0.1, 0.3])


@pytest.fixture(scope="module")
def design():
    return nlhinf.Problem.paper().synthesize(350.0)


def make(kind, design):
    if kind == "hinf":
        return nlhinf.HinfRegulator(design)
    if kind == "hinf-lugre":
        return nlhinf.HinfRegulator(nlhinf.Problem(Plant(friction=nlhinf.LuGreFriction()), Q_D).synthesize(350.0))
    return nlhinf.PDGravity(Plant(), Q_D, kp=50.0, kd=10.0)


KINDS = ["hinf", "pd"]


def faults(c, y, dt=1e-3):
    """c.step(y, dt) raises ControllerFault and leaves the state (bit for bit) as it was."""
    before = c.state.copy()
    with pytest.raises(ControllerFault) as info:
        c.step(y, dt)
    assert np.array_equal(c.state, before, equal_nan=False)
    return str(info.value)


def works(c, y=Q_D, dt=1e-3):
    tau = c.step(y, dt)
    assert tau.shape == (2,) and np.all(np.isfinite(tau)) and np.all(np.isfinite(c.state))
    return tau


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("y", [(math.nan, 0.3), (0.1, math.inf), (-math.inf, -math.inf), (math.nan, math.nan)])
def test_non_finite_measurement(design, kind, y):
    c = make(kind, design)
    works(c, (0.12, 0.28))
    message = faults(c, y)
    assert "not finite" in message and "unchanged" in message
    works(c, (0.12, 0.28))


@pytest.mark.parametrize("kind", KINDS)
def test_huge_measurement(design, kind):
    """The issue's y = (1e300, 1e300)."""
    c = make(kind, design)
    twin = c.copy()
    for k in range(5):
        assert np.array_equal(works(c, Q_D + 0.01 * k), works(twin, Q_D + 0.01 * k))
    message = faults(c, (1e300, 1e300))
    assert "bound" in message
    for k in range(5):  # the fault left no trace: c and its twin agree to the bit
        assert np.array_equal(works(c, Q_D - 0.01 * k), works(twin, Q_D - 0.01 * k))
        assert np.array_equal(c.state, twin.state)


@pytest.mark.parametrize("kind", KINDS)
def test_a_refused_first_step_does_not_start_the_controller(design, kind):
    """A first measurement beyond the bound used to reset the controller at it (PD: its filter
    state at 1e7), so every later step faulted. Now the next good first step is a fresh start."""
    c, fresh = make(kind, design), make(kind, design)
    faults(c, (1e7, 0.0))
    faults(c, (math.nan, 0.0))
    assert np.array_equal(works(c, (0.05, 0.25)), works(fresh, (0.05, 0.25)))
    assert np.array_equal(c.state, fresh.state)


def test_a_state_that_would_blow_up(design):
    """A state within the bound whose step gives a non-finite state, and one whose step leaves
    the bound: undone, and a reset brings the controller back."""
    c = make("hinf", design)
    c.state_bound = 1e300
    c.set_state(np.full(6, 1e100))  # ξ ~ 1e100: the cubic terms of the observer overflow
    message = faults(c, Q_D)
    assert "not finite" in message and "undone" in message
    c.state_bound = 1e6
    c.set_state(np.full(6, 9e5))
    assert "left the bound" in faults(c, Q_D)
    c.reset()
    works(c)


def test_states_and_initial_measurements_beyond_the_bound_are_refused(design):
    for kind in KINDS:
        c = make(kind, design)
        before = c.state.copy()
        with pytest.raises(ParameterError, match="state_bound"):
            c.set_state(np.full(len(before), 1e300))
        with pytest.raises(ParameterError, match="y0"):
            c.reset((1e7, 0.0))
        assert np.array_equal(c.state, before)
        works(c)


def test_dt_and_shape_errors_leave_the_state(design):
    c = make("hinf", design)
    works(c)
    before = c.state.copy()
    for y, dt, error in (
        ((0.1, 0.3), 0.0, ParameterError),
        ((0.1, 0.3), -1e-3, ParameterError),
        ((0.1, 0.3), math.nan, ParameterError),
        ((0.1, 0.3), True, TypeError),
        ((0.1, 0.3, 0.0), 1e-3, ParameterError),
        ((0.1 + 0j, 0.3), 1e-3, TypeError),
        ([True, False], 1e-3, TypeError),
        ("ab", 1e-3, TypeError),
        (None, 1e-3, TypeError),
    ):
        with pytest.raises(error):
            c.step(y, dt)
        assert np.array_equal(c.state, before)
    works(c)


measurement = st.one_of(
    st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)).map(lambda y: Q_D + np.array(y)),
    st.tuples(st.floats(), st.floats()).map(np.array),
    st.sampled_from([(1e300, 1e300), (1e7, 0.0), (5e5, -5e5), (math.nan, 0.0), (0.0, -math.inf)]).map(np.array),
)
period = st.one_of(
    st.just(1e-3), st.floats(1e-6, 0.1), st.sampled_from([0.0, -1e-3, math.nan, math.inf, 1e300, 5e-324, True])
)


@settings(max_examples=int(60 * SCALE), deadline=None)
@given(
    st.sampled_from(KINDS + ["hinf-lugre"]),
    st.lists(st.tuples(measurement, period), min_size=1, max_size=25),
    st.sampled_from([1e6, 1e3, 1e300]),
)
def test_any_sequence_of_measurements(design, kind, calls, bound):
    """Whatever arrives: a finite torque, or a refusal that changes nothing (checked against a
    twin given only the accepted calls), and the next good measurement still works."""
    c = make(kind, design)
    c.state_bound = bound
    twin = c.copy()
    for y, dt in calls:
        try:
            tau = c.step(y, dt)
        except (ControllerFault, ParameterError, TypeError):
            assert np.array_equal(c.state, twin.state)
            continue
        assert np.all(np.isfinite(tau)) and np.all(np.abs(c.state) <= bound)
        assert np.array_equal(tau, twin.step(y, dt))
        assert np.array_equal(c.state, twin.state)
    c.reset()
    works(c)
