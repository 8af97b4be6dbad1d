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
simulator's message in ``reason``. Every operation works on one run's own contiguous arrays, so
a run's numbers do not depend on which chunk it was computed in.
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


def run_metrics(
    dt: float, e_t: np.ndarray, u: np.ndarray, tau_t: np.ndarray, w, q_d, q0, rho: float, band: float, tol: float
) -> dict:
    """The metrics of one finished run.

    Parameters
    ----------
    e_t, tau_t : (n, N+1) arrays
        The joint errors and torques, one contiguous row per joint (the transposes of the
        simulator's columns: every reduction then runs over contiguous memory).
    u : (N+1, n) array
        τ − τ_eq as the simulator records it.
    w : None, (3n,) or (N, 3n)
        The disturbance held over each step.
    """
    n, cols = e_t.shape
    rows = cols - 1
    step = np.asarray(q_d, dtype=float) - np.asarray(q0, dtype=float)
    settle, over, iae, final, peak = [], [], [], [], []
    e2 = 0.0
    for i in range(n):
        ei = e_t[i]
        ai = np.abs(ei)
        s = float(step[i])
        tol_i = max(band * abs(s), tol, 1e-12)
        outside = ai > tol_i
        if outside[-1]:
            settle.append(math.inf)
        else:
            back = int(np.argmax(outside[::-1]))  # rows from the end to the last one outside
            settle.append(0.0 if not outside[rows - back] else float(rows - back + 1) * dt)
        if s == 0:
            over.append(0.0)
        else:
            past = float(np.max(ei)) if s > 0 else -float(np.min(ei))
            over.append(max(0.0, past) / abs(s) * 100.0)
        iae.append(float(np.sum(ai[:-1])) * dt)
        final.append(float(ai[-1]))
        ti = tau_t[i]
        peak.append(max(float(np.max(ti)), -float(np.min(ti))))
        e2 += float(np.sum(np.square(ei[:-1])))
    out: dict = {}
    for name, values in zip(PER_JOINT, (settle, over, iae, final, peak)):
        out[name] = math.fsum(values) if AGGREGATE[name] == "sum" else max(values)
        for i, v in enumerate(values):
            out[f"{name}[{i}]"] = float(v)
    # energy ratio on rows 0..N-1
    zz = float(np.sum(np.square(u[:-1]))) + rho * rho * e2
    if w is None:
        ww = 0.0
    elif w.ndim == 1:
        ww = float(np.sum(np.square(w))) * rows
    else:
        ww = float(np.sum(np.square(w)))
    out["energy_ratio"] = math.sqrt(zz / ww) if ww > 0 else math.nan
    return out


def nan_metrics(dof: int) -> dict:
    """The metrics of a run that has none (diverged, or a sample the models refuse)."""
    return dict.fromkeys(metric_names(dof), math.nan)


def failed(metrics: dict, diverged: bool, limits: dict) -> bool:
    """A run fails when it diverges or a metric exceeds its limit (NaN never exceeds; inf does)."""
    if diverged:
        return True
    return any(metrics[name] > limit for name, limit in limits.items())
