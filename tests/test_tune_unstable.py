"""The tuner's objective for a candidate none of whose runs is stable (issue #20): graded by how
far its runs got (the time before divergence, or how near to rest), so that a first generation
of such candidates is not flat; still worse than any candidate with a stable run and better than
one that cannot be built."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import nlhinf
from nlhinf.tuning import Case, Requirements, Spec
from nlhinf.tuning import evaluate as evaluate_spec
from nlhinf.tuning.tune import FAILED, UNSTABLE_SPAN, unstable_progress

Q_D = (0.1, 0.3)
HORIZON = 2.0
PLANT = nlhinf.Plant(torque_limit=40.0)


def pd(kp, kd):
    return nlhinf.PDGravity(PLANT, Q_D, kp=kp, kd=kd, tf=1e-3)


def one_run_spec() -> Spec:
    return Spec(
        name="test",
        plant=PLANT,
        requirements=Requirements(settling_time=2.0, overshoot=20.0, final_error=5e-3),
        corners=0.0,
        cases=(Case("still", (0.0,) * 6),),
        horizon=HORIZON,
        budget=4,
        families=("pd_gravity",),
    ).checked()


def test_progress_of_diverged_and_of_bounded_runs():
    # three runs of 2001 samples: diverged after 500 and after 1500 samples, bounded at 4× the rest speed
    result = SimpleNamespace(t=np.zeros(2001), rows=np.array([500, 1500, 2001]), diverged=np.array([1, 1, 0], bool))
    tail = np.array([[np.inf, np.inf], [np.inf, np.inf], [0.04, 0.01]])
    expected = np.mean([0.5 * 500 / 2001, 0.5 * 1500 / 2001, 0.5 + 0.5 / 4])
    assert unstable_progress(result, tail, 0.01) == pytest.approx(expected, rel=1e-14)
    # the later a divergence and the slower a bounded run, the further it got; never 1 (at rest)
    one = SimpleNamespace(t=np.zeros(2001), rows=np.array([2001]), diverged=np.array([True]))
    assert unstable_progress(one, np.array([[np.inf]]), 0.01) < 0.5
    still = SimpleNamespace(t=np.zeros(2001), rows=np.array([2001]), diverged=np.array([False]))
    assert 0.5 <= unstable_progress(still, np.array([[0.01]]), 0.01) < 1.0


def test_a_bounded_run_not_at_rest_scores_by_its_speed_between_stable_and_failed():
    spec = one_run_spec()
    stiff = evaluate_spec(pd((3898.0, 248.0), (390.0, 24.8)), spec)  # ω = 20, ζ = 1 on M_ii: at rest
    soft, softer = evaluate_spec(pd(20.0, 10.0), spec), evaluate_spec(pd(2.0, 1.0), spec)
    assert stiff.values["stable"] == 1.0
    assert soft.values["stable"] == softer.values["stable"] == 0.0
    # the worst speed over the last 10 % of the run (the tuner's rest test), by a plain simulate
    speeds = []
    for kp, kd in ((20.0, 10.0), (2.0, 1.0)):
        run = nlhinf.simulate(PLANT, pd(kp, kd), horizon=HORIZON, q0=spec.q0)
        speeds.append(float(np.max(np.abs(run.v[-200:]))))
    progress = [0.5 + 0.5 * spec.requirements.rest_speed / s for s in speeds]
    # every margin of both is −inf: they differ by the progress term only
    assert softer.objective - soft.objective == pytest.approx(UNSTABLE_SPAN * (progress[0] - progress[1]), rel=1e-9)
    assert stiff.objective < min(soft.objective, softer.objective) and max(soft.objective, softer.objective) < FAILED
    assert speeds[0] != speeds[1]  # two different grades, not one constant
