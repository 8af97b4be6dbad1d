"""``nlhinf compare``: the paper's H∞ design, the tuned H∞ designs and the tuned baselines (PID,
PD + gravity, friction observer + PD) side by side, honestly (issue #10).

Every contender but the paper's design was tuned to the same spec by the same optimizer with the
same budget (:mod:`nlhinf.tuning`); by default their parameters come from the committed file
``nlhinf/tuning/tuned_default.json`` that ``nlhinf tune --out`` wrote for the default spec (so the
comparison is reproducible without re-tuning; ``retune=True`` tunes on the fly instead). Each
contender then runs, on the paper's plant with its 40 N m actuator limit:

- **the cases**: case 1 (nominal, no disturbance) and case 2 (every component of w = 0.1, plant
  +5 % and −5 %), from q(0) = 0 to q_d = (0.1, 0.3) over 20 s;
- **a Monte Carlo** of 200 plants with every coefficient drawn in ±20 %
  (``Plant.varied("random", seed, fraction=0.2)``, seeds counted up from ``seed``; a draw the
  models refuse — M(q) not positive definite — is skipped and recorded), the case-1 step;
- **the L2 gain from equilibrium** (formulation §9): start at q = q_d with the controller at its
  equilibrium state (ξ = 0; a filter state y_f = q_d, no integral), finite-energy disturbances
  (pulses on w0, w1, w2 and all, sinusoids, band-limited noise; amplitude 0.05), the ratio
  √(∫|z|²/∫|w|²) with one z = [u; ρ e], ρ = 1.45 (the paper's), u = τ − G(q_d), for every
  controller;
- **sensor-noise sensitivity**: the rms torque (τ − G(q_d)) caused by white sensor noise of the
  spec's ``noise_rms`` (1e-4 rad, an encoder's scale, formulation §10) from equilibrium over
  ``noise_horizon`` (2 s), as the spec's ``noise_torque`` requirement measures it.

- **sampled-data margins** (formulation §11): each contender's loop at q_d as it runs — the
  nominal plant ZOH-discretized, the controller's one-step map at the comparison's period ``dt``
  (re-built for each period analysed) — gives its largest stable period without and with one
  extra sample of delay, its delay margin in samples, and for the H∞ designs the implemented
  loop's peak gain on the design's weighted channels next to γ
  (:func:`nlhinf.analysis.sampled_data.analyze`).
- **as implemented** (:func:`implementation_rows`, issue #19): case 1 once more at 1 ms with one
  sample of computation delay, a 2^18-count encoder and 1e-4 rad rms sensor noise
  (:data:`REALISTIC`), and on a 20 N m actuator (the true plant's torque limit at
  :data:`LOW_ACTUATOR`, the same designs), ideal and as implemented: settling, overshoot,
  torque chatter.

- **computational cost**: the controller's state size, the time to design it (build it from its
  parameters on the nominal plant: γ-iteration and two Riccati equations for the H∞ designs) and
  the wall time of one 20 s case-1 closed loop in C++ (best of five, one thread; machine- and
  load-dependent, reported, never asserted).

Metrics are :func:`nlhinf.analysis.metrics.response_metrics` against the reachable target
q_d − w0: with the constant sensor bias w0 = 0.1 rad of case 2, no output feedback gets the
joints closer to q_d than w0 (the floor).

:func:`issue_targets` states, from these numbers, whether the tuned weighted H∞ design
(``hinf_weighted``) meets issue #10's targets (:data:`TARGETS`); the report says by how much a
missed one is missed and what the tuning spec asked for instead.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._files import staged_output
from ..analysis.metrics import response_metrics
from ..control.hinf import HinfRegulator
from ..design.problem import Problem
from ..errors import ParameterError
from ..models.plant import Plant
from ..progress import Progress
from ..sim.implementation import Implementation
from ..sim.simulate import simulate_batch
from ..tuning.families import get_family
from ..tuning.record import DEFAULT_TUNED, load_tuned
from ..tuning.spec import SpecError, default_spec
from ..tuning.tune import design_context, evaluate, tune
from .compare_runs import IAE_SPLIT as IAE_SPLIT  # re-exported: their home before compare_runs.py
from .compare_runs import L2_AMPLITUDE as L2_AMPLITUDE
from .compare_runs import MC_CHUNK as MC_CHUNK
from .compare_runs import RHO as RHO
from .compare_runs import (
    case_responses,
    computational_cost,
    l2_gains,
    monte_carlo_summary,
    noise_steps,
    noise_torques,
)
from .compare_runs import l2_disturbances as l2_disturbances
from .compare_runs import monte_carlo_plants as monte_carlo_plants
from .contenders import OURS as OURS  # re-exported: its home before contenders.py
from .contenders import PAPER, SAMPLED_MAX_DELAY, SAMPLED_T_MAX, contender_list, hinf_keys


def __getattr__(name: str):
    # CONTENDERS and HINF_KEYS as before the registry, always current
    if name == "CONTENDERS":
        return contender_list()
    if name == "HINF_KEYS":
        return hinf_keys()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: Issue #10's targets for the tuned weighted H∞ design (see :func:`issue_targets`).
TARGETS = {
    "settling_time": 1.5,
    "overshoot_pct": 10.0,
    "final_error_case_1": 1e-4,
    "final_error_case_2": 5e-3,
    "mc_stable_fraction": 1.0,
    "target_horizon": 20.0,
}
STAGES = 9  # progress steps of compare() with writing the files
#: The files CompareResult.write writes.
FILES = ("comparison.md", "comparison.json", "cases.png", "cases_first_2s.png", "monte_carlo.png")


@dataclass
class Contender:
    key: str
    label: str
    controller: object
    origin: str
    gains: dict
    verdict: dict = field(default_factory=dict)
    design_seconds: float = math.nan  # wall time to build it from its parameters


@dataclass
class ComparisonResult:
    """Everything :func:`compare` computed; :meth:`write` saves it (comparison.md/.json, figures)."""

    contenders: list
    cases: dict  # case name -> {key: metrics dict}
    trajectories: dict  # case name -> {key: single-run SimulationResult}
    monte_carlo: dict  # key -> per-run metric arrays and summary
    l2: dict  # key -> {"experiments": {...}, "worst": ..., "worst_experiment": ...}
    noise: dict  # key -> rms torque
    settings: dict
    provenance: dict
    cost: dict = field(default_factory=dict)  # key -> state size, design and simulation seconds
    sampled: dict = field(default_factory=dict)  # key -> sampled-data margins (sampled_data_margins)
    implemented: dict = field(default_factory=dict)  # implementation_rows(): row -> {key: metrics}

    def targets(self) -> list:
        """Issue #10's targets for the tuned weighted design (:func:`issue_targets`)."""
        return issue_targets(self)

    def summary(self) -> dict:
        """JSON-ready numbers (comparison.json)."""

        def clean(v):
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            if isinstance(v, np.ndarray):
                return clean(v.tolist())
            if isinstance(v, (float, np.floating)):
                return float(v) if math.isfinite(v) else None
            if isinstance(v, (np.integer,)):
                return int(v)
            if isinstance(v, np.bool_):
                return bool(v)
            return v

        mc = {
            k: {kk: vv for kk, vv in v.items() if kk != "runs"} | {"runs": v["runs"]}
            for k, v in self.monte_carlo.items()
        }
        return clean(
            {
                "settings": self.settings,
                "provenance": self.provenance,
                "contenders": {
                    c.key: {"label": c.label, "origin": c.origin, "gains": c.gains, "spec": c.verdict}
                    for c in self.contenders
                },
                "cases": self.cases,
                "monte_carlo": mc,
                "l2_from_equilibrium": self.l2,
                "sensor_noise_rms_torque": self.noise,
                "computational_cost": self.cost,
                "sampled_data_margins": self.sampled,
                "as_implemented": self.implemented,
                "issue_10_targets": self.targets(),
            }
        )

    def write(self, out_dir, replace: bool = False) -> list[Path]:
        """comparison.md, comparison.json, cases.png, cases_first_2s.png and monte_carlo.png into out_dir,
        all or nothing; files of the same name there are refused (OutputError) unless ``replace``."""
        import matplotlib

        from .compare_report import cases_figure, markdown, monte_carlo_figure

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        with staged_output(out_dir, names=FILES, replace=replace) as tmp:
            (tmp / "comparison.json").write_text(json.dumps(self.summary(), indent=2) + "\n")
            (tmp / "comparison.md").write_text(markdown(self))
            for name, make in (
                ("cases.png", cases_figure),
                ("cases_first_2s.png", lambda r: cases_figure(r, t_max=2.0)),
                ("monte_carlo.png", monte_carlo_figure),
            ):
                fig = make(self)
                fig.savefig(tmp / name, dpi=110)
                plt.close(fig)
        return [Path(out_dir) / n for n in FILES]


# ------------------------------------------------------------------------------ the contenders


def _paper_plant_check(spec):
    paper = Plant()
    if spec.plant.arm != paper.arm or spec.plant.friction != paper.friction:
        raise SpecError(
            "compare runs the paper's cases on the paper's plant; the tuned designs are for another "
            "nominal plant (tune them with the paper's [robot]/[friction])"
        )


def contenders(tuned=None, *, retune: bool = False, budget: int | None = None, progress=None):
    """The contenders (:func:`contender_list`) and the spec they were tuned to.

    Parameters
    ----------
    tuned : path, optional
        A tuned-designs file written by ``nlhinf tune --out`` (default: the committed
        ``nlhinf/tuning/tuned_default.json``). Ignored with ``retune``.
    retune : bool
        Tune the families now with the default spec (slow: about as long as ``nlhinf tune``).
    budget : int, optional
        The tuning budget when retuning (default: the spec's).
    """
    if retune:
        spec = default_spec()
        results = {}
        for key, _ in contender_list()[1:]:
            if progress is not None:
                progress(f"tuning {key}")
            results[key] = tune(None, spec, key, budget=budget)
        params = {k: r.best.params for k, r in results.items()}
        verdicts = {k: _verdict(r.best.to_dict()) for k, r in results.items()}
        origin = f"tuned now (default spec, budget {results['pid'].evaluations}, seed {spec.tuner_seed})"
        provenance = {"tuned": "on the fly (--retune)", "budget": results["pid"].evaluations, "seed": spec.tuner_seed}
    else:
        if tuned is not None and not isinstance(tuned, (str, Path)):
            raise TypeError(f"tuned={tuned!r}: must be the path of a tuned-designs file or None (the committed one)")
        path = DEFAULT_TUNED if tuned is None else Path(tuned)
        spec, params, record = load_tuned(path)
        missing = [k for k, _ in contender_list()[1:] if k not in params]
        if missing:
            raise SpecError(f"{path}: no tuned design for {missing} (tune them with nlhinf tune --out)")
        verdicts = {k: _verdict(record["families"][k]) for k in params}
        origin = f"tuned ({path.name}: {record.get('produced_by', '?')}, {record.get('date_utc', '?')})"
        provenance = {
            "tuned": str(path),
            "produced_by": record.get("produced_by"),
            "date_utc": record.get("date_utc"),
            "versions": record.get("versions"),
            "budget": record["spec"]["tuner"]["budget"],
            "seed": record["spec"]["tuner"]["seed"],
            "optimizer": record.get("optimizer"),
        }
    _paper_plant_check(spec)
    ctx = design_context(spec)
    out = []
    start = time.perf_counter()
    paper_design = Problem(spec.plant, spec.q_d).synthesize(350.0)
    paper = HinfRegulator(paper_design)
    seconds = time.perf_counter() - start
    out.append(
        Contender(
            "paper",
            PAPER[1],
            paper,
            "Problem.paper(): ρ = 1.45, ε = 0.8, v̄ = 0.05 rad/s, γ = 350 (not tuned)",
            {"rho": 1.45, "eps": 0.8, "v_bar": 0.05, "gamma": 350.0},
            _verdict(evaluate(paper, spec).to_dict()),
            seconds,
        )
    )
    for key, label in contender_list()[1:]:
        fam = get_family(key)
        start = time.perf_counter()
        ctrl = fam.make(params[key], ctx)
        seconds = time.perf_counter() - start
        out.append(Contender(key, label, ctrl, origin, fam.gains(params[key], ctrl), verdicts[key], seconds))
    return out, spec, provenance


def _verdict(entry: dict) -> dict:
    return {
        "meets_spec": entry["meets_spec"],
        "binding": entry["binding"],
        "violated": entry["violated"],
        "margins": entry["margins"],
        "values": entry["values"],
    }


def compare(
    out_dir=None,
    *,
    tuned=None,
    retune: bool = False,
    budget: int | None = None,
    mc: int = 200,
    mc_fraction: float = 0.2,
    seed: int = 0,
    horizon: float = 20.0,
    mc_horizon: float = 10.0,
    l2_horizon: float = 30.0,
    dt: float = 1e-3,
    progress: Progress | None = None,
) -> ComparisonResult:
    """Run the comparison (see the module docstring); write the files if ``out_dir`` is given.

    Parameters
    ----------
    out_dir : path, optional
        Where to write comparison.md, comparison.json, cases.png and monte_carlo.png.
    tuned, retune, budget
        Where the tuned parameters come from (see :func:`contenders`).
    mc : int
        Monte Carlo plants (≥ 1). mc_fraction: their coefficient spread, in (0, 1).
    seed : int
        First seed of the Monte Carlo plants and the seed of the L2 and sensor noise (≥ 0).
    horizon, mc_horizon, l2_horizon, dt : float
        Lengths of the case, Monte Carlo and L2 runs and the plant step [s].
    progress : Progress, optional
        Receives one step per stage.
    """
    mc, seed, mc_fraction = _checked_arguments(mc, seed, mc_fraction, (horizon, mc_horizon, l2_horizon), dt)
    note = (progress or Progress(STAGES, enabled=False)).step
    note("designs (tuned parameters)" if not retune else "tuning (this takes a while)")
    people, spec, provenance = contenders(tuned, retune=retune, budget=budget)
    note("cases 1 and 2 (±5 %)")
    cases, trajectories = case_responses(people, spec, horizon=horizon, dt=dt)
    note(f"Monte Carlo: {mc} plants, every coefficient ±{100 * mc_fraction:g} %")
    plants, used, skipped = monte_carlo_plants(spec.plant, mc, seed, mc_fraction)
    monte = {c.key: monte_carlo_summary(c.controller, plants, spec, horizon=mc_horizon, dt=dt) for c in people}
    note("L2 gain from equilibrium")
    l2 = l2_gains(people, spec, horizon=l2_horizon, dt=dt, seed=seed)
    note(f"sensor noise {spec.requirements.noise_rms:g} rad rms")
    noise = noise_torques(people, spec, horizon=l2_horizon, dt=dt, seed=seed)
    note("sampled-data margins")
    sampled = sampled_data_margins(people, spec.plant, dt)
    note("as implemented: 1 ms, one sample of delay, 2^18 counts/rev, 1e-4 rad noise; a 20 N m actuator")
    implemented = implementation_rows(people, spec, horizon=horizon, seed=seed)
    note("computational cost")
    cost = computational_cost(people, spec.plant, spec.q0, horizon=horizon, dt=dt)
    settings = {
        "horizon": horizon,
        "mc_horizon": mc_horizon,
        "l2_horizon": l2_horizon,
        "dt": dt,
        "mc": mc,
        "mc_fraction": mc_fraction,
        "seed": seed,
        "mc_seeds_used": [used[0], used[-1]],
        "mc_seeds_skipped": skipped,
        "torque_limit": spec.plant.limits.tolist(),
        "rho": RHO,
        "l2_amplitude": L2_AMPLITUDE,
        "noise_rms": spec.requirements.noise_rms,
        "noise_horizon": noise_steps(spec, l2_horizon, dt) * dt,
        "q_d": list(spec.q_d),
        "q0": list(spec.q0),
        "band": spec.requirements.band,
        "rest_speed": spec.requirements.rest_speed,
        "spec": spec.to_dict(),
        "implemented": implementation_settings(seed),
    }
    result = ComparisonResult(
        people, cases, trajectories, monte, l2, noise, settings, provenance, cost, sampled, implemented
    )
    if out_dir is not None:
        note("writing files")
        result.write(out_dir)
    return result


def _checked_arguments(mc, seed, mc_fraction, horizons: tuple, dt) -> tuple:
    """(mc, seed, mc_fraction) checked, and each run length a whole number of steps dt."""
    from .. import _validate as check
    from ..sim.disturbance import steps_for

    mc = check.integer(mc, "mc", minimum=1, maximum=100_000)
    seed = check.integer(seed, "seed", minimum=0, maximum=2**32 - 1)
    mc_fraction = check.positive(mc_fraction, "mc_fraction")
    if mc_fraction >= 1:
        raise ParameterError("mc_fraction", mc_fraction, "must be < 1")
    for name, value in zip(("horizon", "mc_horizon", "l2_horizon"), horizons):
        check.positive(value, name)
        steps_for(value, dt)
    return mc, seed, mc_fraction


def sampled_data_margins(people, plant: Plant, period: float) -> dict:
    """Per contender, :func:`nlhinf.analysis.sampled_data.analyze` of its loop on ``plant`` at
    ``period``: spectral radii, the largest stable periods without and with one extra sample of
    delay (searched up to :data:`SAMPLED_T_MAX`; inf beyond), the delay margin in samples (up to
    :data:`SAMPLED_MAX_DELAY`), and for the H∞ designs the peak gain and γ (None otherwise)."""
    from ..analysis.sampled_data import analyze

    out = {}
    for c in people:
        r = analyze(c.controller, plant, period=period, t_max=SAMPLED_T_MAX, max_delay=SAMPLED_MAX_DELAY)
        out[c.key] = {
            "period": r.period,
            "spectral_radius": r.spectral_radius,
            "spectral_radius_delayed": r.spectral_radius_delayed,
            "largest_stable_period": r.largest_stable_period,
            "largest_stable_period_delayed": r.largest_stable_period_delayed,
            "delay_margin": r.delay_margin,
            "peak_gain": r.peak_gain,
            "gamma": r.gamma,
        }
    return out


# ------------------------------------------------------------------------------ as implemented (issue #19)

#: The realistic implementation of the "as implemented" rows: a 1 ms controller period, one sample
#: of computation delay, a 2^18-count encoder, 1e-4 rad rms sensor noise (nlhinf.sim.implementation).
REALISTIC = Implementation(delay=1, counts_per_rev=2**18, noise_rms=1e-4)
#: [s] the plant step and controller period of the as-implemented rows.
REALISTIC_DT = 1e-3
#: [N m] the weak actuator of the 20 N m rows (the same designs, the true plant clips at this).
LOW_ACTUATOR = 20.0
#: The rows of implementation_rows(): (name, actuator limit or None for the spec's, realistic?).
IMPLEMENTED_ROWS = (
    ("realistic", None, True),
    ("20 N m actuator", LOW_ACTUATOR, False),
    ("20 N m actuator, realistic", LOW_ACTUATOR, True),
)


def implementation_settings(seed: int) -> dict:
    """What the as-implemented rows ran with (comparison.json's settings)."""
    return {
        "dt": REALISTIC_DT,
        **REALISTIC.to_dict(),
        "seed": seed,
        "low_actuator": LOW_ACTUATOR,
        "rows": [name for name, _, _ in IMPLEMENTED_ROWS],
        "torque_rms": "rms of τ − mean(τ) over the second half of the run, worst joint",
        "settling_time": "band settling: the tail stays within the 2 % band (residual: the motion left)",
    }


def implementation_rows(people, spec, *, horizon: float, seed: int) -> dict:
    """Case 1 (nominal plant, no disturbance, q0 → q_d) of every contender as implemented.

    Rows (:data:`IMPLEMENTED_ROWS`): ``realistic`` — the spec's actuator, :data:`REALISTIC`
    effects; ``20 N m actuator`` — the true plant's limit at :data:`LOW_ACTUATOR`, the same
    designs (their own clip limits unchanged), the ideal sampled-data loop; and both at once. Each
    at dt = :data:`REALISTIC_DT`, ``horizon`` long; the noise is drawn with ``seed``.

    Returns
    -------
    dict
        row name -> {contender key: {settling_time, overshoot_pct, torque_rms, residual, converged,
        peak_tau, final_error, diverged}}. ``settling_time`` [s] is the band settling time (the tail
        stays within the 2 % band; under noise and quantization q never converges, so the
        convergence test of :func:`~nlhinf.analysis.metrics.response_metrics` would call every run
        "not settled"); ``residual`` [rad] the amplitude of the motion left at the end (half its
        peak-to-peak over the last 12.5 %; 0 where q converges) and ``converged`` whether q
        converges (the strict settling time is finite). ``torque_rms`` [N m] is the rms of
        τ − mean(τ) over the second half of the run (the torque chatter once settled), worst joint.
    """
    from dataclasses import replace

    from ..sim.disturbance import steps_for

    dt = REALISTIC_DT
    steps_for(horizon, dt)
    q0 = np.asarray(spec.q0, dtype=float)
    band = spec.requirements.band
    fx = replace(REALISTIC, seed=seed)
    plants = {}
    for name, limit, _ in IMPLEMENTED_ROWS:
        plants[name] = spec.plant if limit is None else replace(spec.plant, torque_limit=(limit,) * spec.plant.dof)
    out: dict = {name: {} for name, _, _ in IMPLEMENTED_ROWS}
    for c in people:
        for realistic in (True, False):
            names = [name for name, _, r in IMPLEMENTED_ROWS if r == realistic]
            res = simulate_batch(
                [plants[name] for name in names],
                c.controller,
                horizon=horizon,
                dt=dt,
                q0=q0,
                implementation=fx if realistic else None,
            )
            m = response_metrics(res, q0, band=band)
            half = res.tau.shape[1] // 2
            for i, name in enumerate(names):
                diverged = bool(m["diverged"][i])
                tail = res.tau[i, half:-1]
                chatter = math.inf if diverged else float(np.max(np.sqrt(np.mean((tail - tail.mean(axis=0)) ** 2, 0))))
                out[name][c.key] = {
                    "settling_time": float(np.max(m["band_settling_time"][i])),
                    "overshoot_pct": float(np.max(m["overshoot_pct"][i])),
                    "torque_rms": chatter,
                    "residual": float(np.max(m["oscillation_amplitude"][i])),
                    "converged": bool(np.all(np.isfinite(m["settling_time"][i]))),
                    "peak_tau": float(np.max(m["peak_tau"][i])),
                    "final_error": float(np.max(m["final_error"][i])),
                    "diverged": diverged,
                }
    return out


# ------------------------------------------------------------------------------ issue #10's targets


def issue_targets(result: ComparisonResult, key: str = OURS) -> list[dict]:
    """Issue #10's targets for contender ``key`` (default: the tuned weighted H∞ design), from
    the comparison's numbers.

    The targets: case 1 settling (2 % band) ≤ 1.5 s, overshoot ≤ 10 %, final error ≤ 1e-4 rad;
    case 2 (+5 % and −5 %) final |q − q_d + w0| ≤ 5e-3 rad; all at the end of a 20 s run (the
    comparison's ``horizon``; another horizon is stated in ``note``). Monte Carlo (±20 %): every
    run stable (bounded and at rest: the spec's definition), and the worst IAE no worse than the
    tuned PID's on the same plants.

    Returns
    -------
    list of dict
        One per target: ``target`` (text), ``limit``, ``value``, ``met`` (bool), ``by`` (how far
        past the limit, as value/limit for upper limits; None when met), ``unit`` and ``note``.
    """
    if key not in {c.key for c in result.contenders}:
        raise ParameterError("key", key, f"not a contender; known: {[c.key for c in result.contenders]}")
    t = TARGETS
    horizon = result.settings["horizon"]
    at = (
        ""
        if horizon == t["target_horizon"]
        else (f"measured at {horizon:g} s, not at the target's {t['target_horizon']:g} s")
    )
    c1 = result.cases["case 1"][key]
    out = [
        _upper_target("case 1: 2 % settling time", c1["settling_time"], t["settling_time"], "s", at),
        _upper_target("case 1: overshoot", c1["overshoot_pct"], t["overshoot_pct"], "%", at),
        _upper_target("case 1: final error abs(q − q_d)", c1["final_error"], t["final_error_case_1"], "rad", at),
    ]
    for name in ("case 2 (+5 %)", "case 2 (−5 %)"):
        value = result.cases[name][key]["final_error"]
        out.append(_upper_target(f"{name}: final abs(q − q_d + w0)", value, t["final_error_case_2"], "rad", at))
    out.append(_stable_runs_target(result, key))
    if "pid" in result.monte_carlo:
        out.append(_iae_against_pid_target(result, key))
    return out


def _upper_target(target: str, value, limit: float, unit: str, note: str) -> dict:
    """An issue target with an upper limit: met when value ≤ limit (None: not reached, inf)."""
    value = math.inf if value is None else float(value)
    met = bool(value <= limit)
    return {
        "target": target,
        "limit": limit,
        "value": value,
        "met": met,
        "by": None if met else (value / limit if limit > 0 else math.inf),
        "unit": unit,
        "note": note,
    }


def _stable_runs_target(result: ComparisonResult, key: str) -> dict:
    """Every Monte Carlo run stable (bounded and at rest); ``by``: the runs that are not."""
    mc = result.monte_carlo[key]
    n = len(mc["runs"]["at_rest"])
    value = mc["at_rest_fraction"]
    met = bool(value >= TARGETS["mc_stable_fraction"])
    return {
        "target": f"Monte Carlo ±{100 * result.settings['mc_fraction']:g} %: stable runs",
        "limit": 1.0,
        "value": value,
        "met": met,
        "by": None if met else n - int(round(value * n)),
        "unit": "fraction",
        "note": (
            f"{n} plants, {result.settings['mc_horizon']:g} s; stable = bounded and max abs(v) over the "
            f"last 10 % at most {result.settings['rest_speed']:g} rad/s"
            + ("" if met else f"; {n - int(round(value * n))} runs not stable")
        ),
    }


def _iae_against_pid_target(result: ComparisonResult, key: str) -> dict:
    """The Monte Carlo's worst IAE no worse than the tuned PID's on the same plants; the note
    splits it at IAE_SPLIT (transient against tail) where both recorded it."""
    mc, pid_mc = result.monte_carlo[key]["runs"], result.monte_carlo["pid"]["runs"]
    ours = np.array(mc["iae"], dtype=float)
    pid = np.array(pid_mc["iae"], dtype=float)
    worst, worst_pid = float(np.max(ours)), float(np.max(pid))
    note = (
        f"IAE = Σ_joints ∫abs(q − q_d) dt over {result.settings['mc_horizon']:g} s; the limit is the "
        f"tuned PID's worst ({worst_pid:.4g} rad s); ours is worse than the PID's on "
        f"{int(np.sum(ours > pid))} of {len(ours)} plants"
    )
    if "iae_first_second" in mc and "iae_first_second" in pid_mc:
        a = np.array(mc["iae_first_second"], dtype=float)
        b = np.array(pid_mc["iae_first_second"], dtype=float)
        note += (
            f"; over the first {IAE_SPLIT:g} s ours is lower on {int(np.sum(a < b))} of {len(a)} (worst "
            f"{np.max(a):.4g} against {np.max(b):.4g} rad s), after it ours adds up to {np.max(ours - a):.4g} "
            f"rad s and the PID {np.max(pid - b):.4g}"
        )
    return _upper_target("Monte Carlo: worst IAE no worse than the tuned PID's", worst, worst_pid, "rad s", note)
