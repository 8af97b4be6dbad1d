"""The campaign's worst-case search finds a worst case planted where it is known in closed form.

The search takes an ``evaluator(runs, seeds, given) -> columns``; here it is a function of the
knob values whose maximum is known: a paraboloid with its top inside the box (a search that
minimised, or ranked the other way, ends at a corner), and the same with a region that
"diverges" (the worst case by the module's rule, which must stop the search there).
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest


def campaign_package():
    """The campaign package (``nlhinf.study.campaign``)."""
    return importlib.import_module("nlhinf.study.campaign")


# Two knobs: the initial joint positions, each in [-0.05, 0.05] rad.
LO, HI = -0.05, 0.05
TOP = np.array([0.02, -0.03])  # the planted worst point, inside the box


def plan():
    c = campaign_package().campaign_from_dict(
        {
            "campaign": {"runs": 4, "seed": 5},
            "simulation": {"horizon": 0.2},
            "uncertain": {"initial.q": {"range": [LO, HI]}},
        }
    )
    return c.plan()


def planted(x: np.ndarray) -> np.ndarray:
    """1 at TOP, falling off quadratically: 1 − Σ ((x − TOP)/(HI − LO))² (x: rows of knob values)."""
    return 1.0 - np.sum(((x - TOP) / (HI - LO)) ** 2, axis=1)


class PlantedEvaluator:
    def __init__(self, metric: str, diverging=None):
        self.metric = metric
        self.diverging = diverging  # rows -> bool: the region planted as diverged
        self.points: list[np.ndarray] = []

    def __call__(self, runs, seeds, given):
        given = np.asarray(given, dtype=float)
        self.points.append(given.copy())
        n = len(given)
        value = planted(given)
        diverged = np.zeros(n, bool) if self.diverging is None else self.diverging(given)
        return {
            "run": np.asarray(runs),
            "seed": np.asarray(seeds),
            self.metric: np.where(diverged, np.nan, value),
            "diverged": diverged,
            "invalid": np.zeros(n, bool),
            "reason": ["diverged" if d else "" for d in diverged],
        }


def test_the_search_finds_the_planted_top_inside_the_box():
    cp = campaign_package()
    p = plan()
    assert p.knob_names == ["initial.q[0]", "initial.q[1]"]
    ev = PlantedEvaluator(p.rank_by)
    opts = cp.WorstCaseOptions(population=16, generations=40, seed=2, tol=1e-6)
    res = cp.worst_case_search(p, evaluator=ev, options=opts)
    found = np.array([res.parameters["initial.q[0]"], res.parameters["initial.q[1]"]])
    # The best point the search evaluated, found independently from what it was given.
    seen = np.vstack(ev.points)
    best_seen = seen[np.argmax(planted(seen))]
    np.testing.assert_array_equal(found, best_seen)  # it reports the largest score it saw, not another
    assert res.value == pytest.approx(float(planted(found[None, :])[0]), abs=1e-12)
    # DE over 40 generations of 16 points: within 5 % of the box width of the top (a search that
    # minimised would end at the far corner, 0.07/0.1 and 0.08/0.1 of the width away).
    assert np.all(np.abs(found - TOP) < 0.05 * (HI - LO)), found
    assert res.value > 1 - 2 * 0.05**2
    assert not res.diverged
    assert res.evaluations == len(seen)
    assert res.history == sorted(res.history)  # the best-so-far only grows


def test_a_planted_diverging_corner_is_the_worst_case_and_stops_the_search():
    cp = campaign_package()
    p = plan()

    def strip(x):  # q0 > 0.035 diverges (15 % of the box, away from the paraboloid's top)
        return x[:, 0] > 0.035

    ev = PlantedEvaluator(p.rank_by, diverging=strip)
    # A Latin hypercube of 40 points has one in each of 40 equal strata of q0: 6 in the strip.
    opts = cp.WorstCaseOptions(population=40, generations=60, seed=3)
    res = cp.worst_case_search(p, evaluator=ev, options=opts)
    assert strip(ev.points[0]).sum() >= 6
    assert res.diverged
    assert res.parameters["initial.q[0]"] > 0.035
    assert np.isnan(res.value)
    # A divergence stops the search at the end of the generation that follows the first
    # population (scipy calls the callback once per generation): two batches, one generation,
    # not the 60 asked for.
    assert res.generations == 1
    assert len(ev.points) == 2
    assert res.evaluations == sum(len(pts) for pts in ev.points)
