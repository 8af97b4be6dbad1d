"""The metrics of one campaign run, computed from its samples on the worker.

For a run with joint errors e_i(t_k) = q_i − q_d,i, k = 0..N (N = horizon/dt):

=================  ==================================================================================
settling_time[i]   first time after which |e_i| stays within tol_i = max(band·|q_d,i − q0,i|, settling_tol)
                   [s] (as :func:`nlhinf.analysis.metrics.settling_time`); inf when joint i is outside
                   its band at the horizon ("not settled")
overshoot_pct[i]   largest excursion past q_d,i in the direction of the step, % of the step (0 when the
                   joint starts at its target), as :func:`nlhinf.analysis.metrics.overshoot`
iae[i]             ∫|e_i| dt, rectangle rule on rows 0..N−1 [rad s]
final_error[i]     |e_i(T)| [rad]
peak_tau[i]        max_k |τ_i(t_k)|, the applied torque after the plant's limits [N m]
energy_ratio       √(∫|z|² dt / ∫|w|² dt), z = [u; ρ e], rows 0..N−1 (as
                   :meth:`nlhinf.SimulationResult.energy_ratio`); NaN when w ≡ 0
=================  ==================================================================================

The aggregate of a per-joint metric is its maximum over the joints (the sum for ``iae``). A run
that diverges has NaN metrics, ``diverged = True``, the time in ``diverged_at`` and the
simulator's message in ``reason``. The metrics of a chunk's runs are computed together, each
reduction over all the runs at once (:func:`chunk_metrics`); every one runs along one run's own
contiguous row of samples, so a run's numbers do not depend on which chunk it was computed in.
The reductions over the samples (:func:`sample_reductions`) run on blocks of runs small enough
to stay in cache; the metrics follow from them once per chunk (:func:`chunk_metrics`).
"""

from __future__ import annotations

import math

import numpy as np

#: Per-joint metrics (columns ``name[i]``) and their aggregate over the joints.
PER_JOINT = ("settling_time", "overshoot_pct", "iae", "final_error", "peak_tau")
AGGREGATE = {"settling_time": "max", "overshoot_pct": "max", "iae": "sum", "final_error": "max", "peak_tau": "max"}
#: The aggregated metrics, in report order.
METRICS = ("settling_time", "overshoot_pct", "iae", "final_error", "peak_tau", "energy_ratio")
UNITS = {
    "settling_time": "s",
    "overshoot_pct": "%",
    "iae": "rad s",
    "final_error": "rad",
    "peak_tau": "N m",
    "energy_ratio": "-",
}


def metric_names(dof: int) -> list[str]:
    """Every metric column: the aggregates, then the per-joint ones."""
    return list(METRICS) + [f"{m}[{i}]" for m in PER_JOINT for i in range(dof)]


def sample_reductions(e_t: np.ndarray, u: np.ndarray, tau_t: np.ndarray, w, tol: np.ndarray) -> dict[str, np.ndarray]:
    """The reductions over the samples of m finished runs that :func:`chunk_metrics` needs.

    Parameters
    ----------
    e_t, tau_t : (m, n, N+1) arrays
        The joint errors and torques, one contiguous row per run and joint (the transposes of the
        simulator's columns: every reduction then runs over contiguous memory).
    u : (m, N+1, n) array
        τ − τ_eq as the simulator records it.
    w : None, (m, 3n) or (m, N, 3n)
        The disturbance held over each step.
    tol : (m, n) array
        The settling band of each run and joint.
    """
    m, n, cols = e_t.shape
    a = np.abs(e_t)
    outside = a > tol[:, :, None]
    last = (cols - 1) - np.argmax(outside[:, :, ::-1], axis=2)  # the last row outside (or N: none)
    out = {
        "last": last,
        "ever": np.take_along_axis(outside, last[:, :, None], axis=2)[:, :, 0],
        "outside_at_end": outside[:, :, -1],
        "e_max": np.max(e_t, axis=2),
        "e_min": np.min(e_t, axis=2),
        "abs_sum": np.sum(a[:, :, :-1], axis=2),
        "final": a[:, :, -1],
        "tau_max": np.max(tau_t, axis=2),
        "tau_min": np.min(tau_t, axis=2),
        "e_squares": np.sum(np.square(e_t[:, :, :-1]), axis=2),
        "u_squares": np.sum(np.square(u[:, :-1, :]).reshape(m, -1), axis=1),  # over each run's own block
    }
    if w is None:
        out["w_squares"] = np.zeros(m)
    elif w.ndim == 2:
        out["w_squares"] = np.sum(np.square(w), axis=1) * (cols - 1)
    else:
        out["w_squares"] = np.sum(np.square(w).reshape(m, -1), axis=1)
    return out


def settling_tolerance(q_d, q0, band: float, tol: float) -> np.ndarray:
    """tol_i = max(band·|q_d,i − q0,i|, settling_tol) per run (rows of q0) and joint (floor 1e-12)."""
    step = np.asarray(q_d, dtype=float)[None, :] - np.asarray(q0, dtype=float)
    return np.maximum(np.maximum(band * np.abs(step), tol), 1e-12)


def chunk_metrics(dt: float, r: dict, q_d, q0, rho: float) -> dict[str, np.ndarray]:
    """The metrics of m finished runs from their :func:`sample_reductions` ``r``, one (m,) column
    per name of :func:`metric_names`; ``q0``: (m, n), the runs' initial positions (the step of
    joint i is q_d,i − q0,i)."""
    step = np.asarray(q_d, dtype=float)[None, :] - np.asarray(q0, dtype=float)
    m, n = step.shape
    settle = np.where(r["outside_at_end"], math.inf, np.where(r["ever"], (r["last"] + 1).astype(float) * dt, 0.0))
    past = np.where(step > 0, r["e_max"], -r["e_min"])
    past = np.where(past > 0.0, past, 0.0)  # max(0, past): past only when larger
    over = np.where(step == 0, 0.0, past / np.where(step == 0, 1.0, np.abs(step)) * 100.0)
    iae = r["abs_sum"] * dt
    high, low = r["tau_max"], -r["tau_min"]
    peak = np.where(low > high, low, high)
    per_joint = dict(zip(PER_JOINT, (settle, over, iae, r["final"], peak)))
    out: dict[str, np.ndarray] = {}
    for name, values in per_joint.items():
        if AGGREGATE[name] == "sum":
            out[name] = np.array([math.fsum(row) for row in values.tolist()])  # the exactly rounded sum
        else:
            top = values[:, 0]
            for i in range(1, n):  # the first largest, as max() of the joints' values
                top = np.where(values[:, i] > top, values[:, i], top)
            out[name] = top
    for name, values in per_joint.items():
        for i in range(n):
            out[f"{name}[{i}]"] = values[:, i].copy()
    # energy ratio on rows 0..N-1
    e2 = np.zeros(m)
    for i in range(n):  # joint by joint, as the energy adds up
        e2 = e2 + r["e_squares"][:, i]
    zz = r["u_squares"] + rho * rho * e2
    ww = r["w_squares"]
    positive = ww > 0
    out["energy_ratio"] = np.where(positive, np.sqrt(np.divide(zz, ww, out=np.ones(m), where=positive)), math.nan)
    return out


def failed(metrics: dict, diverged: np.ndarray, limits: dict) -> np.ndarray:
    """Which runs fail: those that diverge or have a metric above its limit (NaN never exceeds;
    inf does); ``metrics`` holds the runs' (m,) columns."""
    out = np.array(diverged, dtype=bool)
    for name, limit in limits.items():
        out |= np.asarray(metrics[name]) > limit
    return out
