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
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...control.base import Controller
from ...errors import ParameterError
from ...models.plant import Plant
from ...sim.simulate import simulate_batch
from .disturbances import disturbance_tables
from .metrics import chunk_metrics, failed, metric_names, sample_reductions, settling_tolerance
from .plan import CampaignPlan
from .uncertainty import draw_uniforms, run_seed

#: Time bins of the chunk envelopes (min and max of e and τ over the runs, per bin).
ENVELOPE_BINS = 200
#: Samples per array of a block of runs whose metrics are computed together: 256 kB of float64,
#: so the block's temporaries stay in a core's cache (measured: at 20 s and 1 ms, blocks of one
#: run cost half as much as blocks of two or more; short runs are many to a block).
BLOCK_SAMPLES = 1 << 15

_CONTROLLERS: dict[str, Controller] = {}
_LOCK = threading.Lock()


def plant_with(nominal: Plant, values: dict) -> Plant:
    """The nominal plant with some coefficients (names of :meth:`Plant.coefficients`) set to values."""
    return nominal.with_coefficients(values) if values else nominal


def controller_for(plan: CampaignPlan) -> Controller:
    """The plan's controller, built once per process from its recipe."""
    with _LOCK:
        ctrl = _CONTROLLERS.get(plan.digest)
        if ctrl is None:
            ctrl = plan.builder(plan.recipe)
            _CONTROLLERS[plan.digest] = ctrl
        return ctrl


def run_values(plan: CampaignPlan, seed: int, given=None):
    """(values by knob name, the run's generator after the draws) for one run (see :func:`chunk_values`)."""
    values, rngs = chunk_values(plan, [seed], None if given is None else [given])
    return dict(zip(plan.knob_names, values[0].tolist())), rngs[0]


def chunk_values(plan: CampaignPlan, seeds, given=None) -> tuple[np.ndarray, list]:
    """The (m, K) knob values of m runs (K knobs, in knob order) and their generators after the draws.

    The generator's uniforms are always drawn (so the noise that follows is the same for given
    values as for drawn ones); ``given`` (m rows of K values) replaces the drawn values. A knob's
    value is its inverse CDF at the run's uniform number, in scalar arithmetic (so it does not
    depend on how runs are grouped).
    """
    knobs = plan.knobs
    values = np.empty((len(seeds), len(knobs)))
    rngs = []
    for i, seed in enumerate(seeds):
        rng, u = draw_uniforms(int(seed), len(knobs))
        rngs.append(rng)
        if given is None:
            values[i] = [k.value(x) for k, x in zip(knobs, u.tolist())]
        else:
            values[i] = np.asarray(given[i], dtype=float)
    return values, rngs


def run_inputs(plan: CampaignPlan, values: dict, rng):
    """The run's true plant, initial (q0, v0, s0) and disturbance (None, (3n,) or (steps, 3n));
    ParameterError when the models refuse the sampled plant (see :func:`chunk_inputs`)."""
    row = np.array([[values[k] for k in plan.knob_names]])
    plants, refused, (q0, v0, s0), w = chunk_inputs(plan, row, [rng])
    if refused[0] is not None:
        raise refused[0]
    return plants[0], q0[0], v0[0], s0[0], None if w is None else w[0]


def chunk_inputs(plan: CampaignPlan, values: np.ndarray, rngs: list):
    """The inputs of m runs from their (m, K) knob values and generators.

    Returns (plants, refused, (Q0, V0, S0), W): each run's true plant, or None and the models'
    ParameterError in ``refused`` (else None); the (m, n) initial positions, velocities and friction states; and the
    disturbances of :func:`~nlhinf.study.campaign.disturbances.disturbance_tables` (the
    refused runs' rows are left zero, and their generators are not drawn from).
    """
    m = len(values)
    names = plan.knob_names
    column = {name: values[:, k] for k, name in enumerate(names)}
    coefficient_knobs = [name for name in names if name.startswith(("arm.", "friction."))]
    plants: list = []
    refused: list[ParameterError | None] = [None] * m
    for i in range(m):
        try:
            plants.append(plant_with(plan.nominal, {k: float(column[k][i]) for k in coefficient_knobs}))
        except ParameterError as exc:
            plants.append(None)
            refused[i] = exc
    initial = {key: np.tile(getattr(plan, key + "0"), (m, 1)) for key in ("q", "v", "s")}
    for name in names:
        if name.startswith("initial."):
            initial[name[8]][:, int(name[name.index("[") + 1 : -1])] = column[name]
    ok = [i for i, p in enumerate(plants) if p is not None]
    w = None
    if plan.disturbances and ok:
        w = disturbance_tables(
            plan.disturbances,
            plan.disturbance_labels,
            plan.dof,
            plan.steps,
            plan.dt,
            lambda name: _rows(column[name], ok, m),
            [rngs[i] for i in ok],
        )
        if len(ok) < m:
            full = np.zeros((m,) + w.shape[1:])
            full[ok] = w
            w = full
    return plants, refused, (initial["q"], initial["v"], initial["s"]), w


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
    knob_values, rngs = chunk_values(plan, seeds, given)
    plants, refused, (Q0, V0, S0), W = chunk_inputs(plan, knob_values, rngs)
    outcome = _Outcome.empty(plan, m, refused)
    ok_rows = np.flatnonzero(~outcome.invalid).tolist()
    result = None
    if ok_rows:
        Q0k, V0k, S0k = (_rows(a, ok_rows, m) for a in (Q0, V0, S0))
        Wk = None if W is None else _rows(W, ok_rows, m)
        result = _simulate(
            plan, [plants[i] for i in ok_rows], Q0k, V0k, S0k, Wk, [int(seeds[i]) for i in ok_rows], threads
        )
        done = outcome.record_divergences(result, ok_rows)
        outcome.reduce_finished(plan, result, done, ok_rows, Q0, Q0k, Wk)
    columns: dict = {"run": np.asarray(runs, dtype=np.int64), "seed": np.asarray(seeds, dtype=np.int64)}
    for k, name in enumerate(plan.knob_names):
        columns[name] = knob_values[:, k].copy()
    columns.update(outcome.columns(plan))
    out: dict[str, Any] = {"columns": columns, "envelope": {"t": outcome.edges * plan.dt, **outcome.envelope}}
    if keep:
        out["result"] = result
        out["rows"] = ok_rows
    return out


def _simulate(plan: CampaignPlan, plants: list, q0, v0, s0, w, seeds: list, threads: int):
    """The batch of the runs whose plants the models accept (their rows of the chunk's inputs)."""
    ctrl = controller_for(plan)
    fx = plan.implementation
    return simulate_batch(
        plants,
        ctrl,
        horizon=plan.horizon,
        dt=plan.dt,
        control_every=plan.control_every,
        q0=q0,
        v0=v0,
        s0=s0,
        # a noisy or quantized first measurement: the batch's reset, which measures as its loop does
        controller_state0=controller_states0(plan, ctrl, q0, w)
        if fx.noise_rms == 0 and fx.counts_per_rev == 0
        else None,
        disturbances=batch_disturbances(w),
        state_bound=plan.state_bound,
        threads=threads,
        implementation=fx,
        seeds=seeds,
    )


@dataclass
class _Outcome:
    """What a chunk's runs gave, filled as the batch is read: each run's metrics, divergence and
    reason (a refused sample's or a diverged run's), and the min/max envelope over the runs."""

    invalid: np.ndarray
    reason: list
    metrics: dict
    diverged: np.ndarray
    diverged_at: np.ndarray
    edges: np.ndarray
    envelope: dict

    @classmethod
    def empty(cls, plan: CampaignPlan, m: int, refused: list) -> _Outcome:
        n = plan.dof
        bins = min(ENVELOPE_BINS, plan.steps + 1)
        return cls(
            invalid=np.array([exc is not None for exc in refused], dtype=bool),
            reason=["" if exc is None else f"sample refused by the model: {exc}" for exc in refused],
            metrics={name: np.full(m, math.nan) for name in metric_names(n)},
            diverged=np.zeros(m, dtype=bool),
            diverged_at=np.full(m, math.nan),
            edges=(np.arange(bins, dtype=np.int64) * (plan.steps + 1)) // bins,
            envelope={key: np.full((n, bins), math.nan) for key in ("e_min", "e_max", "tau_min", "tau_max")},
        )

    def record_divergences(self, result, ok_rows: list) -> list:
        """The batch's diverged runs marked (time, reason); returns the batch positions of the others."""
        errors = result.errors or [None] * len(ok_rows)
        done = []  # positions in the batch of the runs that finished
        for j, i in enumerate(ok_rows):
            err = errors[j]
            if err is None:
                done.append(j)
                continue
            self.diverged[i] = True
            self.diverged_at[i] = float(err.time)
            text = str(err)
            prefix = f"run {j}: "
            self.reason[i] = text[len(prefix) :] if text.startswith(prefix) else text
        return done

    def reduce_finished(self, plan: CampaignPlan, result, done: list, ok_rows: list, Q0, Q0k, Wk) -> None:
        """The finished runs' samples reduced in blocks of about BLOCK_SAMPLES per array (their
        temporaries then stay in cache: the chunk's arrays are far larger), the metrics once."""
        n = plan.dof
        block = max(1, BLOCK_SAMPLES // (n * (plan.steps + 1)))
        finished = [ok_rows[j] for j in done]
        tolerance = settling_tolerance(plan.q_d, Q0k, plan.settling_band, plan.settling_tol)
        reduced: list[dict] = []
        for b0 in range(0, len(done), block):
            part = done[b0 : b0 + block]
            pick: list | slice = part
            if part[-1] - part[0] == len(part) - 1:  # consecutive runs: views, not copies
                pick = slice(part[0], part[-1] + 1)
            # one contiguous row per run and joint: every reduction runs over contiguous memory
            e_t = np.ascontiguousarray(result.x[pick, :, :n].transpose(0, 2, 1))
            tau_t = np.ascontiguousarray(result.tau[pick].transpose(0, 2, 1))
            reduced.append(
                sample_reductions(e_t, result.u[pick], tau_t, None if Wk is None else Wk[pick], tolerance[part])
            )
            self._fold_envelope(e_t, tau_t, len(part))
        if done:
            sums = {key: np.concatenate([red[key] for red in reduced]) for key in reduced[0]}
            for name, column in chunk_metrics(plan.dt, sums, plan.q_d, Q0[finished], plan.rho).items():
                self.metrics[name][finished] = column

    def _fold_envelope(self, e_t: np.ndarray, tau_t: np.ndarray, runs: int) -> None:
        env = self.envelope
        for key, arr in (("e", e_t), ("tau", tau_t)):
            low, high = np.minimum.reduceat(arr, self.edges, axis=2), np.maximum.reduceat(arr, self.edges, axis=2)
            for r in range(runs):  # folded run by run, in run order
                env[f"{key}_min"] = np.fmin(env[f"{key}_min"], low[r])
                env[f"{key}_max"] = np.fmax(env[f"{key}_max"], high[r])

    def columns(self, plan: CampaignPlan) -> dict:
        """The chunk's columns after the knob values: metrics, divergence, validity, failure, reason."""
        return {
            **self.metrics,
            "diverged": self.diverged,
            "invalid": self.invalid,
            "failed": failed(self.metrics, self.diverged, plan.failure),
            "diverged_at": self.diverged_at,
            "reason": self.reason,
        }


def controller_states0(plan: CampaignPlan, ctrl: Controller, q0: np.ndarray, w) -> np.ndarray:
    """Each run's controller state at its reset from its first measurement, given explicitly to
    the batch: the state the batch's own reset gives (and independent of how the binding treats
    a missing state). ``q0``: (m, n); ``w``: as :func:`chunk_inputs` returns it."""
    n = plan.dof
    # the first measurements exactly as the simulator forms them: q_d + (q0 - q_d) + w0(0)
    y0 = plan.q_d + (q0 - plan.q_d)
    if w is not None:
        y0 = y0 + (w[:, :n] if w.ndim == 2 else w[:, 0, :n])
    twin = ctrl.copy()
    out = np.empty((len(q0), len(ctrl.state_labels)))
    for j in range(len(q0)):
        twin.reset(y0[j])
        out[j] = twin.state
    return out


def batch_disturbances(w):
    """The chunk's disturbances as simulate_batch takes them: None; one (3n,) array when every run
    has the same constant one (the batch then keeps one view); else one entry per run."""
    if w is None:
        return None
    if w.ndim == 2 and np.all(w == w[0]):
        return w[0]
    return list(w)


def _rows(a: np.ndarray, rows: list, total: int) -> np.ndarray:
    """a[rows], without a copy when rows are all ``total`` rows in order."""
    return a if len(rows) == total else a[rows]
