"""The comparison's closed-loop experiments on its contenders (:mod:`nlhinf.study.compare`), one
function each: the cases, the Monte Carlo, the L2 gain from equilibrium, the sensor noise and the
computational cost. Each takes the contenders (``key``, ``controller``) and the spec they were
tuned to, and returns comparison.json's entries per contender key.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..analysis.l2gain import disturbance_set
from ..analysis.metrics import response_metrics
from ..errors import ParameterError
from ..models.plant import Plant
from ..sim.simulate import simulate_batch
from ..tuning.tune import equilibrium_state

RHO = 1.45  # the common z = [u; ρ e]
L2_AMPLITUDE = 0.05  # as the paper study's L2 experiment
MC_CHUNK = 50  # Monte Carlo runs per batch (memory)
IAE_SPLIT = 1.0  # [s] the Monte Carlo also records the IAE up to this time (transient vs tail)
#: Runs of the timed case-1 loop (the best is reported).
COST_REPEATS = 5


def case_runs(spec) -> list:
    """(name, true plant, disturbance w or None) of case 1 and case 2 (+5 % and −5 %): w = 0.1 everywhere."""
    base = spec.plant
    w = np.full(3 * base.dof, 0.1)
    return [("case 1", base, None), ("case 2 (+5 %)", base.varied("+5%"), w), ("case 2 (−5 %)", base.varied("-5%"), w)]


def metrics_row(m, i, rest_speed) -> dict:
    """Run i of :func:`~nlhinf.analysis.metrics.response_metrics` ``m`` as comparison.json's row:
    worst-joint measures, per-joint ones, and bounded / at rest (tail speed ≤ ``rest_speed``)."""
    bounded = not m["diverged"][i]
    at_rest = bounded and bool(np.all(m["tail_speed"][i] <= rest_speed))
    return {
        "settling_time": float(np.max(m["settling_time"][i])),
        "settling_per_joint": m["settling_time"][i].tolist(),
        "overshoot_pct": float(np.max(m["overshoot_pct"][i])),
        "iae": float(np.sum(m["iae"][i])),
        "final_error": float(np.max(m["final_error"][i])),
        "final_error_per_joint": m["final_error"][i].tolist(),
        "final_to_q_d": np.abs(m["final_offset"][i]).tolist(),
        "floor": m["floor"][i].tolist(),
        "peak_tau": float(np.max(m["peak_tau"][i])),
        "bounded": bounded,
        "at_rest": at_rest,
        "stable": at_rest,
        "diverged": bool(m["diverged"][i]),
    }


def monte_carlo_plants(base: Plant, count: int, seed: int, fraction: float = 0.2):
    """``count`` plants ``base.varied("random", s, fraction)`` for s = seed, seed + 1, …, skipping
    draws the models refuse; returns (plants, seeds used, seeds skipped)."""
    plants: list[Plant] = []
    used: list[int] = []
    skipped: list[int] = []
    s = seed
    while len(plants) < count:
        if s - seed > 20 * count + 100:
            raise ParameterError("fraction", fraction, "the models refuse almost every random draw of this size")
        try:
            plants.append(base.varied("random", seed=s, fraction=fraction))
            used.append(s)
        except ParameterError:
            skipped.append(s)
        s += 1
    return plants, used, skipped


def l2_disturbances(dt: float, steps: int, n: int, amplitude: float, seed: int) -> dict:
    """The comparison's L2 set (:func:`nlhinf.analysis.l2gain.disturbance_set`): sinusoids at 0.5,
    2 and 8 rad/s along (1, …, 1)/√(3n) and noise cut off at 5 Hz, both for the first half of the run."""
    return disturbance_set(dt, steps, n, amplitude, seed, frequencies=(0.5, 2.0, 8.0), noise_cutoff_hz=5.0)


def case_responses(people, spec, *, horizon: float, dt: float) -> tuple[dict, dict]:
    """Case 1 and case 2 (±5 %) of every contender: (metrics rows, trajectories; None where
    diverged), each case name -> contender key -> entry."""
    runs = case_runs(spec)
    q0 = np.asarray(spec.q0, dtype=float)
    cases: dict[str, dict] = {name: {} for name, _, _ in runs}
    trajectories: dict[str, dict] = {name: {} for name, _, _ in runs}
    for c in people:
        res = simulate_batch(
            [p for _, p, _ in runs],
            c.controller,
            horizon=horizon,
            dt=dt,
            q0=q0,
            disturbances=[w for _, _, w in runs],
        )
        assert res.diverged is not None  # a batch result
        m = response_metrics(res, q0, band=spec.requirements.band)
        for i, (name, _, _) in enumerate(runs):
            cases[name][c.key] = metrics_row(m, i, spec.requirements.rest_speed)
            trajectories[name][c.key] = res[i] if not res.diverged[i] else None
    return cases, trajectories


def monte_carlo_summary(controller, plants: list, spec, *, horizon: float, dt: float) -> dict:
    """The case-1 step of one controller on every plant (in batches of MC_CHUNK): the runs' rows
    and their fractions and quantiles (the ``higher`` quantile: inf-safe, no interpolation)."""
    q0 = np.asarray(spec.q0, dtype=float)
    n, rest = spec.plant.dof, spec.requirements.rest_speed
    rows = []
    for start in range(0, len(plants), MC_CHUNK):
        res = simulate_batch(plants[start : start + MC_CHUNK], controller, horizon=horizon, dt=dt, q0=q0)
        assert res.diverged is not None  # a batch result
        m = response_metrics(res, q0, band=spec.requirements.band)
        # the IAE up to IAE_SPLIT by the IAE's own rectangle rule (case-1 step: w0 = 0, so q − r = e)
        early = min(int(round(IAE_SPLIT / dt)), res.x.shape[1] - 1)
        head = np.sum(np.abs(res.x[:, :early, :n]), axis=(1, 2)) * dt
        rows += [
            metrics_row(m, i, rest) | {"iae_first_second": math.inf if res.diverged[i] else float(head[i])}
            for i in range(res.runs)
        ]
    arr = {
        k: np.array([r[k] for r in rows], dtype=float)
        for k in ("settling_time", "overshoot_pct", "final_error", "iae", "iae_first_second", "peak_tau")
    }
    bounded = np.array([r["bounded"] for r in rows])
    at_rest = np.array([r["at_rest"] for r in rows])
    q = lambda a, p: float(np.quantile(a, p, method="higher"))  # noqa: E731
    return {
        "runs": {k: v.tolist() for k, v in arr.items()} | {"bounded": bounded.tolist(), "at_rest": at_rest.tolist()},
        "bounded_fraction": float(np.mean(bounded)),
        "at_rest_fraction": float(np.mean(at_rest)),
        "settled_fraction": float(np.mean(np.isfinite(arr["settling_time"]))),
        "diverged": int(sum(r["diverged"] for r in rows)),
        "settling_median": q(arr["settling_time"], 0.5),
        "settling_p95": q(arr["settling_time"], 0.95),
        "overshoot_median": q(arr["overshoot_pct"], 0.5),
        "overshoot_p95": q(arr["overshoot_pct"], 0.95),
        "final_error_median": q(arr["final_error"], 0.5),
        "final_error_p95": q(arr["final_error"], 0.95),
        "peak_tau_max": float(np.max(arr["peak_tau"])),
    }


def l2_gains(people, spec, *, horizon: float, dt: float, seed: int) -> dict:
    """Per contender, the energy ratio with ρ = RHO of every experiment of :func:`l2_disturbances`
    from equilibrium (q = q_d, the controller at its equilibrium state; inf where diverged) and the worst."""
    dist = l2_disturbances(dt, int(round(horizon / dt)), spec.plant.dof, L2_AMPLITUDE, seed)
    out = {}
    for c in people:
        res = simulate_batch(
            [spec.plant] * len(dist),
            c.controller,
            horizon=horizon,
            dt=dt,
            q0=np.asarray(spec.q_d),
            disturbances=list(dist.values()),
            controller_state0=equilibrium_state(c.controller),
        )
        assert res.diverged is not None  # a batch result
        ratios = {name: math.inf if res.diverged[i] else float(res[i].energy_ratio(RHO)) for i, name in enumerate(dist)}
        worst = max(ratios, key=lambda k: ratios[k])
        out[c.key] = {"experiments": ratios, "worst": ratios[worst], "worst_experiment": worst}
    return out


def noise_steps(spec, horizon: float, dt: float) -> int:
    """Steps of the sensor-noise run: the spec's noise_horizon, at most ``horizon``."""
    return int(round(min(spec.requirements.noise_horizon, horizon) / dt))


def noise_torques(people, spec, *, horizon: float, dt: float, seed: int) -> dict:
    """Per contender, the rms torque (worst joint) from white sensor noise of the spec's noise_rms
    (drawn with seed + 1) from equilibrium over :func:`noise_steps`; inf where diverged."""
    n, steps = spec.plant.dof, noise_steps(spec, horizon, dt)
    w = np.zeros((steps, 3 * n))
    w[:, :n] = spec.requirements.noise_rms * np.random.default_rng(seed + 1).standard_normal((steps, n))
    out = {}
    for c in people:
        res = simulate_batch(
            [spec.plant],
            c.controller,
            horizon=steps * dt,
            dt=dt,
            q0=np.asarray(spec.q_d),
            disturbances=[w],
            controller_state0=equilibrium_state(c.controller),
        )
        assert res.diverged is not None  # a batch result
        out[c.key] = math.inf if res.diverged[0] else float(np.sqrt(np.mean(res.u[0, :-1] ** 2, axis=0)).max())
    return out


def computational_cost(people, plant: Plant, q0, *, horizon: float, dt: float) -> dict:
    """Per contender: its state size, design time and the wall time of one case-1 run on ``plant``
    (best of COST_REPEATS, one thread; machine- and load-dependent, reported, never asserted)."""
    q0 = np.asarray(q0, dtype=float)
    out = {}
    for c in people:
        best = math.inf
        for _ in range(COST_REPEATS):
            t_start = time.perf_counter()
            simulate_batch([plant], c.controller, horizon=horizon, dt=dt, q0=q0, threads=1)
            best = min(best, time.perf_counter() - t_start)
        out[c.key] = {
            "states": len(c.controller.state_labels),
            "design_seconds": c.design_seconds,
            "case_1_run_seconds": best,
            "microseconds_per_step": 1e6 * best / int(round(horizon / dt)),
        }
    return out
