"""The study's step-response measures (nlhinf.analysis.metrics) on trajectories made by hand."""

import numpy as np
import pytest

from nlhinf.analysis.metrics import MIN_STEP, overshoot, settling_time


def test_overshoot_is_the_excursion_past_the_target_in_percent_of_the_step():
    q_d, q0 = np.array([1.0, -2.0]), np.zeros(2)
    q = np.array([[0.0, 0.0], [1.2, -2.1], [0.9, -2.3], [1.0, -2.0]])
    assert overshoot(q, q_d, q0) == pytest.approx([20.0, 15.0], rel=1e-12)
    # Never below 0: a response that stays short of the target has no overshoot.
    assert overshoot(q[:1], q_d, q0) == [0.0, 0.0]


def test_a_step_below_min_step_is_no_step():
    # Found by the scenario fuzzer: q_d = 2.2e-313 rad made the percentage overflow (and the CLI
    # report an internal error). filterwarnings = error: any RuntimeWarning fails here.
    q_d, q0 = np.array([2.2250738585e-313, 0.5 * MIN_STEP]), np.zeros(2)
    q = np.array([[0.0, 0.0], [1e-3, 1e-3]])
    assert overshoot(q, q_d, q0) == [0.0, 0.0]
    assert overshoot(q, np.array([2 * MIN_STEP, 0.0]), q0)[0] == pytest.approx(
        (1e-3 - 2 * MIN_STEP) / (2 * MIN_STEP) * 100
    )


def test_settling_time_is_the_first_time_after_which_the_error_stays_in_the_band():
    t = np.arange(5) * 0.1
    q_d, q0 = np.array([1.0, 1.0]), np.zeros(2)
    # Joint 1 enters the 2 % band at t = 0.2, leaves it at 0.3 and is back at 0.4; joint 2 ends outside.
    q = np.array([[0.0, 0.0], [0.5, 0.5], [0.99, 0.99], [1.05, 0.99], [1.01, 0.9]])
    assert settling_time(t, q, q_d, q0) == [0.4, None]
    assert settling_time(t, np.ones((5, 2)), q_d, q0) == [0.0, 0.0]
