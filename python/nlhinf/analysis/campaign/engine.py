"""Evaluating runs of a campaign in chunks: what a worker does with one task.

A chunk is a list of runs, each given by its seed and (for the Monte Carlo) its index; the
worker draws the run's knob values from its seed (or takes given values, for the worst-case
search), builds the true plant, the initial state and the disturbance, simulates every run of
the chunk in one :func:`nlhinf.simulate_batch` call, and reduces each run's samples to its
metrics and the chunk's samples to a min/max envelope. Only those small tables leave the
worker; the trajectories are dropped when the chunk is done, so memory stays bounded by the
chunk size whatever the number of runs.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import numpy as np

from ...control.base import Controller
from ...errors import ParameterError
from ...sim.simulate import simulate_batch
from .disturbances import disturbance_table
from .metrics import failed, metric_names, nan_metrics, run_metrics
from .spec import CampaignPlan, plant_with
from .uncertainty import draw_uniforms, run_seed

#: Time bins of the chunk envelopes (min and max of e and τ over the runs, per bin).
ENVELOPE_BINS = 200

_CONTROLLERS: dict[str, Controller] = {}
_LOCK = threading.Lock()


def controller_for(plan: CampaignPlan) -> Controller:
    """The plan's controller, built once per process from its recipe."""
    with _LOCK:
        ctrl = _CONTROLLERS.get(plan.digest)
        if ctrl is None:
            ctrl = plan.builder(plan.recipe)
            _CONTROLLERS[plan.digest] = ctrl
        return ctrl


def run_values(plan: CampaignPlan, seed: int, given=None):
    """(values by knob name, the run's generator after the draws) for one run.

    The generator's uniforms are always drawn (so the noise that follows is the same for given
    values as for drawn ones); ``given`` (K values in knob order) replaces the drawn values.
    """
    rng, u = draw_uniforms(seed, len(plan.knobs))
    if given is None:
        values = {k.name: k.value(float(u[i])) for i, k in enumerate(plan.knobs)}
    else:
        values = {k.name: float(given[i]) for i, k in enumerate(plan.knobs)}
    return values, rng


def run_inputs(plan: CampaignPlan, values: dict, rng):
    """The run's true plant, initial (q0, v0, s0) and disturbance; ParameterError when the
    models refuse the sampled plant."""
    coefficients = {k: v for k, v in values.items() if k.startswith(("arm.", "friction."))}
    plant = plant_with(plan.nominal, coefficients)
    q0, v0, s0 = plan.q0.copy(), plan.v0.copy(), plan.s0.copy()
    for name, value in values.items():
        if name.startswith("initial."):
            vec = {"q": q0, "v": v0, "s": s0}[name[8]]
            vec[int(name[name.index("[") + 1 : -1])] = value
    w = disturbance_table(plan.disturbances, plan.disturbance_labels, plan.dof, plan.steps, plan.dt, values, rng)
    return plant, q0, v0, s0, w


def monte_carlo_chunk(plan: CampaignPlan, start: int, stop: int, threads: int = 1) -> dict:
    """Runs start..stop-1 of the Monte Carlo (a Dask task): their columns and envelope."""
    runs = np.arange(start, stop, dtype=np.int64)
    seeds = np.array([run_seed(plan.seed, int(i)) for i in runs], dtype=np.int64)
    return evaluate(plan, runs, seeds, None, threads=threads)


def evaluate(plan: CampaignPlan, runs, seeds, given=None, *, threads: int = 1, keep: bool = False) -> dict:
    """Simulate runs (their indices and seeds; ``given``: an (m, K) array of knob values, or
    None to draw them) and return ``{"columns": {...}, "envelope": {...}}`` — and, with
    ``keep``, the batch's :class:`~nlhinf.SimulationResult` under ``"result"`` (index ``rows``)."""
    m = len(runs)
    n = plan.dof
    names = plan.knob_names
    columns: dict = {"run": np.asarray(runs, dtype=np.int64), "seed": np.asarray(seeds, dtype=np.int64)}
    knob_cols = np.full((m, len(names)), math.nan)
    metrics = [nan_metrics(n) for _ in range(m)]
    diverged = np.zeros(m, dtype=bool)
    invalid = np.zeros(m, dtype=bool)
    diverged_at = np.full(m, math.nan)
    reason = [""] * m
    plants, q0s, v0s, s0s, ws, ok_rows = [], [], [], [], [], []
    for i in range(m):
        values, rng = run_values(plan, int(seeds[i]), None if given is None else given[i])
        knob_cols[i] = [values[k] for k in names]
        try:
            plant, q0, v0, s0, w = run_inputs(plan, values, rng)
        except ParameterError as exc:
            invalid[i] = True
            reason[i] = f"sample refused by the model: {exc}"
            continue
        plants.append(plant)
        q0s.append(q0)
        v0s.append(v0)
        s0s.append(s0)
        ws.append(w)
        ok_rows.append(i)
    bins = min(ENVELOPE_BINS, plan.steps + 1)
    edges = (np.arange(bins, dtype=np.int64) * (plan.steps + 1)) // bins
    env = {key: np.full((n, bins), math.nan) for key in ("e_min", "e_max", "tau_min", "tau_max")}
    result = None
    if plants:
        ctrl = controller_for(plan)
        fx = plan.implementation
        Q0, V0, S0 = np.array(q0s), np.array(v0s), np.array(s0s)
        # each run's controller state at its reset from its first measurement, given explicitly: the same
        # state the batch's own reset gives (and independent of how the binding treats a missing state)
        twin = ctrl.copy()
        C0 = np.empty((len(plants), len(ctrl.state_labels)))
        for j in range(len(plants)):
            # the first measurement exactly as the simulator forms it: q_d + (q0 - q_d) + w0(0)
            y0 = plan.q_d + (Q0[j] - plan.q_d)
            if ws[j] is not None:
                y0 = y0 + (ws[j][:n] if ws[j].ndim == 1 else ws[j][0, :n])
            twin.reset(y0)
            C0[j] = twin.state
        result = simulate_batch(
            plants,
            ctrl,
            horizon=plan.horizon,
            dt=plan.dt,
            control_every=plan.control_every,
            q0=Q0,
            v0=V0,
            s0=S0,
            # a noisy or quantized first measurement: the batch's reset, which measures as its loop does
            controller_state0=C0 if fx.noise_rms == 0 and fx.counts_per_rev == 0 else None,
            disturbances=_shared(ws),
            state_bound=plan.state_bound,
            threads=threads,
            implementation=fx,
            seeds=[int(seeds[i]) for i in ok_rows],
        )
        errors = result.errors or [None] * len(ok_rows)
        for j, i in enumerate(ok_rows):
            err = errors[j]
            if err is not None:
                diverged[i] = True
                diverged_at[i] = float(err.time)
                text = str(err)
                prefix = f"run {j}: "
                reason[i] = text[len(prefix) :] if text.startswith(prefix) else text
                continue
            e_t = np.ascontiguousarray(result.x[j][:, :n].T)
            tau_t = np.ascontiguousarray(result.tau[j].T)
            metrics[i] = run_metrics(
                plan.dt,
                e_t,
                result.u[j],
                tau_t,
                ws[j],
                plan.q_d,
                Q0[j],
                plan.rho,
                plan.settling_band,
                plan.settling_tol,
            )
            for key, arr in (("e", e_t), ("tau", tau_t)):
                env[f"{key}_min"] = np.fmin(env[f"{key}_min"], np.minimum.reduceat(arr, edges, axis=1))
                env[f"{key}_max"] = np.fmax(env[f"{key}_max"], np.maximum.reduceat(arr, edges, axis=1))
    for k, name in enumerate(names):
        columns[name] = knob_cols[:, k]
    for name in metric_names(n):
        columns[name] = np.array([r[name] for r in metrics], dtype=np.float64)
    columns["diverged"] = diverged
    columns["invalid"] = invalid
    columns["failed"] = np.array([failed(metrics[i], bool(diverged[i]), plan.failure) for i in range(m)], dtype=bool)
    columns["diverged_at"] = diverged_at
    columns["reason"] = reason
    out: dict[str, Any] = {"columns": columns, "envelope": {"t": edges * plan.dt, **env}}
    if keep:
        out["result"] = result
        out["rows"] = ok_rows
    return out


def _shared(ws: list):
    """None when no run has a disturbance; one array when every run has the same constant one
    (the batch then keeps one view), else the list."""
    if all(w is None for w in ws):
        return None
    first = ws[0]
    if (
        first is not None
        and first.ndim == 1
        and all(w is not None and w.ndim == 1 and np.array_equal(w, first) for w in ws)
    ):
        return first
    return ws
