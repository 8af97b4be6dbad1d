"""Fuzzing campaigns from the Python API (issue #23, classes 5 and 9).

- class 5, internal errors for bad input: ``Campaign(controller=..., controller_params=...)``
  with generated subsets of a kind's keys and generated values (plausible or hostile) plans,
  or is refused by a CampaignError naming ``[controller] <key>`` — the Python path fills the
  same defaults as a file (a bare ``KeyError: 'tf'`` was the issue's example);
- class 9, the chunk-wide construction of a campaign's inputs and metrics: for generated
  disturbance declarations (every class, channel and joint subset, ranges or fixed values) and
  a generated split of the runs into chunks, each run's table is the documented formula of its
  sampled knobs (constant, step, sinusoid exactly; the noise by its RMS and band), and each
  run's columns are the same, bit for bit, whatever chunk it is computed in.
"""

import math
import os
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import nlhinf
from nlhinf.control.registry import KINDS
from nlhinf.study.campaign import (
    CampaignError,
    ConstantDisturbance,
    NoiseDisturbance,
    SinusoidDisturbance,
    StepDisturbance,
    Uncertain,
    engine,
)
from nlhinf.study.campaign.engine import chunk_inputs, chunk_values, evaluate
from nlhinf.study.campaign.uncertainty import run_seed

SCALE = float(os.environ.get("NLHINF_FUZZ_SCALE", "1"))
FUZZ = settings(
    max_examples=int(25 * SCALE), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
DT = 1e-3

# ----------------------------------------------------------------- class 9


@st.composite
def disturbance(draw):
    kind = draw(st.sampled_from(["constant", "step", "sinusoid", "noise"]))
    channel = draw(st.sampled_from(["w0", "w1", "w2"]))
    joints = draw(st.sampled_from([None, (0,), (1,), (1, 0)]))
    lo = draw(st.floats(0.0 if kind in ("sinusoid", "noise") else -1.0, 1.0))
    hi = draw(st.one_of(st.just(lo), st.floats(lo, 1.0)))
    common = dict(channel=channel, amplitude=(lo, hi), joints=joints)
    if kind == "constant":
        return ConstantDisturbance(**common)
    if kind == "step":
        at0 = draw(st.floats(0.0, 0.04))
        return StepDisturbance(**common, at=(at0, draw(st.floats(at0, 0.05))))
    if kind == "sinusoid":
        f0 = draw(st.floats(0.1, 400.0))
        return SinusoidDisturbance(**common, frequency=(f0, draw(st.floats(f0, 500.0))))
    b0 = draw(st.sampled_from([0.0, 20.0, 100.0]))
    return NoiseDisturbance(**common, band=(b0, draw(st.sampled_from([b0 + 40.0, 500.0]))))


def campaign_with(entries, runs: int, seed: int) -> nlhinf.Campaign:
    return nlhinf.Campaign(
        runs=runs,
        seed=seed,
        controller="pd_gravity",
        controller_params={"kp": 200.0, "kd": 20.0},
        parameters={"arm.m11": Uncertain.percent(5), "initial.q[1]": Uncertain.between(-0.05, 0.05)},
        disturbances=tuple(entries),
        scenario=nlhinf.Scenario(horizon=0.05, dt=DT),
        failure={"final_error": 0.05},
    )


def expected_table(plan, values: dict, steps: int):
    """A run's disturbance from the module docstring's formulas, column by column; the noise
    columns are returned apart (checked by their RMS and spectrum)."""
    n = plan.dof
    w = np.zeros((steps, 3 * n))
    t = np.arange(steps) * DT
    noise = []
    for entry, label in zip(plan.disturbances, plan.disturbance_labels):
        col0 = ("w0", "w1", "w2").index(entry.channel) * n
        for j in entry.selected(n):
            knob = {k: values.get(f"disturbances.{label}.{k}[{j}]") for k in ("amplitude", "at", "frequency", "phase")}
            a = knob["amplitude"]
            if entry.kind == "constant":
                w[:, col0 + j] += a
            elif entry.kind == "step":
                w[:, col0 + j] += np.where(t >= knob["at"], a, 0.0)
            elif entry.kind == "sinusoid":
                w[:, col0 + j] += a * np.sin(2 * np.pi * knob["frequency"] * t + knob["phase"])
            else:
                noise.append((col0 + j, a, entry.band))
    return w, noise


@FUZZ
@given(
    entries=st.lists(disturbance(), min_size=1, max_size=4),
    runs=st.integers(1, 7),
    seed=st.integers(0, 2**32),
)
def test_chunk_disturbances_are_each_runs_formula(entries, runs, seed):
    plan = campaign_with(entries, runs, seed).plan()
    seeds = [run_seed(seed, i) for i in range(runs)]
    values, rngs = chunk_values(plan, seeds)
    plants, refused, _, w = chunk_inputs(plan, values, rngs)
    assert all(r is None for r in refused)
    steps = plan.steps
    constants = all(e.kind == "constant" for e in entries)
    assert w.shape == ((runs, 3 * plan.dof) if constants else (runs, steps, 3 * plan.dof))
    for i in range(runs):
        row = dict(zip(plan.knob_names, values[i].tolist()))
        want, noise = expected_table(plan, row, steps)
        got = np.broadcast_to(w[i], want.shape)
        noisy = {c for c, _, _ in noise}
        clean = [c for c in range(want.shape[1]) if c not in noisy]
        # the same few operations on the same numbers (a sum of at most 4 terms per sample): equal
        # to a few rounding errors of the largest term, |w| <= 4
        np.testing.assert_allclose(got[:, clean], want[:, clean], rtol=0, atol=4 * 4 * 2.3e-16)
        freqs = np.fft.rfftfreq(steps, DT)
        for c in noisy:
            extra = got[:, c] - want[:, c]
            parts = [(a, band) for cc, a, band in noise if cc == c]
            if len(parts) == 1:  # one noise in this column: its RMS is its amplitude, its band its own
                a, (lo, hi) = parts[0]
                assert math.sqrt(np.mean(extra**2)) == pytest.approx(a, rel=1e-9, abs=1e-15)
                spectrum = np.abs(np.fft.rfft(extra)) ** 2
                outside = (freqs < lo) | (freqs > hi) | (freqs == 0)
                assert spectrum[outside].sum() <= 1e-18 * max(spectrum.sum(), 1e-300)


@FUZZ
@given(
    entries=st.lists(disturbance(), max_size=3),
    runs=st.integers(2, 7),
    cuts=st.sets(st.integers(1, 6), max_size=3),
    block=st.integers(1, 4),
    seed=st.integers(0, 2**32),
)
def test_a_runs_columns_do_not_depend_on_its_chunk(entries, runs, cuts, block, seed):
    """... nor on the block of runs whose metrics are computed together (made small here: at
    the horizon of this test the default block holds every run of a chunk)."""
    plan = campaign_with(entries, runs, seed).plan()
    idx = np.arange(runs, dtype=np.int64)
    seeds = np.array([run_seed(seed, i) for i in range(runs)], dtype=np.int64)
    with mock.patch.object(engine, "BLOCK_SAMPLES", block * plan.dof * (plan.steps + 1)):
        whole = evaluate(plan, idx, seeds)["columns"]
    bounds = [0] + sorted(c for c in cuts if c < runs) + [runs]
    parts = [evaluate(plan, idx[a:b], seeds[a:b])["columns"] for a, b in zip(bounds, bounds[1:])]
    for name, column in whole.items():
        if name == "reason":
            assert sum((list(p[name]) for p in parts), []) == list(column)
        else:
            split = np.concatenate([p[name] for p in parts])
            assert split.dtype == column.dtype and split.tobytes() == column.tobytes(), name  # bit for bit
    # one run alone, from its given knob values (the worst-case search's path), is the same run
    given_values = np.array([whole[k] for k in plan.knob_names]).T
    k = runs - 1
    alone = evaluate(plan, idx[k:], seeds[k:], given_values[k:])["columns"]
    for name in plan.metric_names:
        assert alone[name].tobytes() == whole[name][k:].tobytes(), name


# ----------------------------------------------------------------- class 5

#: The controller kinds whose design is quick (no H∞ synthesis), with every key of the registry.
KIND_KEYS = {
    kind: [key.name for key in KINDS[kind].keys] for kind in ("pd_gravity", "pid", "friction_observer", "adrc")
}
CHOICES = sorted({c for kind in KIND_KEYS for key in KINDS[kind].keys for c in key.choices})
value = st.one_of(
    st.floats(0.1, 500.0),
    st.lists(st.floats(0.1, 500.0), min_size=1, max_size=3),
    st.sampled_from(CHOICES),
    st.sampled_from([math.nan, math.inf, -1.0, 0.0, 1e308, 10**400, True, None, "", "x", [], {}, [[1.0]]]),
)


@FUZZ
@given(
    kind=st.sampled_from(sorted(KIND_KEYS)),
    data=st.data(),
)
def test_python_controller_params_plan_or_name_the_key(kind, data):
    keys = data.draw(st.lists(st.sampled_from(KIND_KEYS[kind] + ["extra"]), unique=True, max_size=4))
    params = {k: data.draw(value) for k in keys}
    campaign = nlhinf.Campaign(
        runs=2, controller=kind, controller_params=params, scenario=nlhinf.Scenario(horizon=0.01)
    )
    try:
        plan = campaign.plan()
    except CampaignError as exc:
        message = str(exc)
        named = [k for k in KIND_KEYS[kind] + ["extra"] if f"[controller] {k}:" in message]
        # a key given is named, or one left out that has no default is named as required
        assert named and (named[0] in keys or "required" in message), (params, message)
        return
    # planned: then it runs (every default filled in), finite
    out = evaluate(plan, np.arange(2), np.array([run_seed(0, i) for i in range(2)]))["columns"]
    assert not out["invalid"].any()
    assert all(np.isfinite(out[m]).all() or out["diverged"].any() for m in ("iae", "peak_tau"))
