"""Design to a spec: search a controller family's parameters for the spec's requirements on the
nonlinear closed loop over all of the spec's (plant, case) runs (issue #10).

The search, the same for every family:

- **Evaluation.** A candidate is built on the nominal plant and run on every (true plant, case)
  of the spec at once with :func:`nlhinf.simulate_batch` (C++ threads). Per run,
  :func:`nlhinf.analysis.metrics.response_metrics` gives the settling time, the overshoot, the
  peak |τ| and the final error against the reachable target q_d − w0; a run is *stable* when it
  did not diverge and its max |v| over the last 10 % of the horizon is at most ``rest_speed``. A
  requirement's value is its worst over the stable runs and both joints.
- **Margins.** Each limited requirement has the relative margin ``m = 1 − value/limit`` (≥ 0:
  met). A run that has not settled at the horizon T counts, for the margin only, as settling at
  ``T·(1 + final error/band)`` so that the optimizer still sees progress. Stability's margin is 1
  when every run is stable, else minus the fraction of unstable runs. The spec is met when every
  margin is ≥ 0.
- **Sensor noise** (when the spec asks for it, ``noise_torque`` > 0): one more run on the nominal
  plant from equilibrium (q = q_d, the controller at rest: :func:`equilibrium_state`) with white
  sensor noise of ``noise_rms`` on y; the value is the rms of u = τ − G(q_d), worst joint.
- **Period margin** (when the spec asks for it, ``period_margin`` > 0): the largest period up to
  which the design's sampled-data loop at q_d with one extra sample of delay is stable
  (:func:`nlhinf.analysis.sampled_data.stable_period_ratio`: the nominal plant ZOH-discretized,
  the controller's one-step map re-built for each period), as a multiple of the control period,
  searched from half the period up to the limit (a constraint: being stable further is not
  rewarded, so a design that meets it has the value of the limit); a lower limit, its margin
  ``value/limit − 1``.
- **Performance and constraints.** Settling time, overshoot and final error are *performance*
  requirements: a larger margin is a better design. Peak torque, sensor noise, the period margin
  and stability are *constraints*:
  they count only when violated (a controller that clips its torque at the actuator limit sits at
  margin 0 by design, and being further below the limit is not rewarded). The *binding*
  requirement is the most violated one, or, when all are met, the performance requirement with
  the smallest margin.
- **Objective** (minimized): ``100·(unstable fraction) − min(c(m_perf), c(m_con) where < 0)
  − 0.01·mean c(m_perf)`` with ``c(m) = m`` for m ≥ −1 and ``−1 − ln(−m)`` below (a gentle
  compression of large violations). A candidate whose build fails (e.g. no H∞ solution) scores 1000.
  A candidate none of whose runs is stable (every margin −inf, a flat objective of ≈ 799) scores
  ``+ 100·(1 − progress)`` more, progress in [0, 1) by how far its runs got
  (:func:`unstable_progress`: the time before divergence, or how near to rest), so that a search
  whose first generation is all unstable still has a direction.
- **Optimizer.** On the family's unit box (log-scaled parameters): scipy's differential evolution
  (strategy best1bin, population 5 × the number of parameters, mutation (0.5, 1), recombination
  0.7, Latin-hypercube start, no polishing, seeded) for 70 % of the budget, then scipy's
  Nelder–Mead from the best point so far (initial simplex of edge 0.05, restarted with a doubled
  edge when a run brings no improvement) for the rest: exactly ``budget`` distinct closed-loop
  evaluations (a point evaluated before is not evaluated again). The best candidate ever
  evaluated is returned.
- **Parallel candidates** (``workers``, ``executor``): each generation of differential evolution
  is evaluated at once, its new points in parallel (worker processes, or a Dask cluster); the
  bookkeeping (which point is new, the budget, the archive, the history) stays in the calling
  process in the serial order, and an evaluation depends only on its point, so the result is
  the same, bit for bit, whatever the parallelism. Nelder–Mead's steps are sequential.
"""

from __future__ import annotations

import inspect
import math
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import _validate as check
from ..analysis.metrics import response_metrics
from ..analysis.sampled_data import PlantModel, plant_model, stable_period_ratio
from ..control.registry import KINDS
from ..control.tracking import tracking
from ..design.problem import Problem
from ..errors import DivergenceError, ParameterError, SynthesisError
from ..models.plant import Plant
from ..sim.simulate import simulate_batch
from .families import DesignContext, Family, get_family
from .spec import STATE_BOUND, Requirements, Spec, SpecError, default_spec, load_spec

#: Objective of a candidate whose controller cannot be built.
FAILED = 1000.0
#: A candidate with no stable run scores UNSTABLE_SPAN·(1 − progress) above the constant it
#: had (≈ 799, below any stable run's worst): :func:`unstable_progress`; it stays below FAILED.
UNSTABLE_SPAN = 100.0
#: Differential evolution's population per searched parameter (scipy's popsize).
POPSIZE = 5
#: The last fraction of the budget goes to a Nelder–Mead refinement from the best point so far.
LOCAL_FRACTION = 0.3
#: Edge of Nelder–Mead's initial simplex in the unit box.
SIMPLEX = 0.05
PERFORMANCE = ("settling_time", "overshoot", "final_error")
CONSTRAINTS = ("peak_torque", "noise_torque", "period_margin", "stable")
#: The period margin is searched up to this multiple of its limit (a constraint: more is not rewarded).
PERIOD_SEARCH = 1.0


def equilibrium_state(controller) -> np.ndarray:
    """The controller's state at rest at q_d (:attr:`nlhinf.Controller.equilibrium_state`: filter
    states y_f = q_d, everything else (ξ, I, ŝ) 0, unless the controller says otherwise)."""
    return np.asarray(controller.equilibrium_state, dtype=float)


@dataclass
class Evaluation:
    """One candidate against the spec.

    Attributes
    ----------
    params : dict
        The family's parameters.
    values : dict
        Worst value of each requirement over the stable runs (inf: never met, e.g. not settled;
        ``stable``: the number of stable runs).
    margins : dict
        Relative margin of each requirement (≥ 0: met), see the module docstring.
    worst_run : dict
        For each limited requirement, the run (``plant / case``) where its worst value occurs.
    objective : float
        What the optimizer minimizes.
    error : str or None
        Why the controller could not be built (then every margin is −inf).
    """

    params: dict
    values: dict = field(default_factory=dict)
    margins: dict = field(default_factory=dict)
    worst_run: dict = field(default_factory=dict)
    objective: float = FAILED
    error: str | None = None
    runs: int = 0
    requirements: tuple = Requirements().active() + ("stable",)

    @property
    def meets_spec(self) -> bool:
        return self.error is None and all(self.margins.get(k, -math.inf) >= 0 for k in self.requirements)

    @property
    def binding(self) -> str:
        """The most violated requirement, or (spec met) the performance requirement with the
        smallest margin: the one that limits the design."""
        if self.error is not None:
            return "build"
        violated = self.violated
        return violated[0] if violated else min(PERFORMANCE, key=lambda k: self.margins[k])

    @property
    def violated(self) -> list:
        """The requirements not met, worst first."""
        return sorted(
            (k for k in self.requirements if self.margins.get(k, -math.inf) < 0),
            key=lambda k: self.margins.get(k, -math.inf),
        )

    def to_dict(self) -> dict:
        return {
            "params": self.params,
            "values": {k: _json(v) for k, v in self.values.items()},
            "margins": {k: _json(v) for k, v in self.margins.items()},
            "worst_run": self.worst_run,
            "binding": self.binding,
            "meets_spec": self.meets_spec,
            "violated": self.violated,
            "objective": _json(self.objective),
            "error": self.error,
        }


@dataclass
class TuneResult:
    """The best design a family reached for a spec (see :func:`tune`).

    Attributes
    ----------
    family : Family
    spec : Spec
    best : Evaluation
        The best candidate's evaluation (its margins, binding requirement, worst runs).
    controller : Controller
        The best candidate, built on the nominal plant (with the actuator limit).
    gains : dict
        Its gains, JSON-ready.
    evaluations : int
        Closed-loop evaluations made (the budget).
    failed : int
        Candidates whose controller could not be built.
    history : list of float
        Best objective after each evaluation.
    seconds : float
        Wall time of the search.
    cpu_seconds : float
        CPU time of the process that ran the search (its threads included; not the worker
        processes a ``workers`` > 1 search hands its generations to).
    """

    family: Family
    spec: Spec
    best: Evaluation
    controller: object
    gains: dict
    evaluations: int
    failed: int
    history: list
    seconds: float
    cpu_seconds: float = math.nan

    @property
    def meets_spec(self) -> bool:
        return self.best.meets_spec

    @property
    def binding(self) -> str:
        return self.best.binding

    @property
    def margins(self) -> dict:
        return self.best.margins

    def to_dict(self) -> dict:
        """JSON-ready: the family, the best parameters and gains, values, margins, the binding
        requirement, and how the search ran."""
        return {
            "family": self.family.name,
            "label": self.family.label,
            **self.best.to_dict(),
            "gains": self.gains,
            "evaluations": self.evaluations,
            "failed_candidates": self.failed,
            "budget": self.spec.budget,
            "seed": self.spec.tuner_seed,
            "seconds": round(self.seconds, 2),
        }

    def summary(self) -> str:
        """A few plain lines: met or not, the binding requirement, every margin."""
        b = self.best
        head = (
            f"{self.family.label}: {'meets the spec' if b.meets_spec else 'does NOT meet the spec'}; "
            f"binding requirement: {b.binding}"
        )
        if b.error:
            return head + f" ({b.error})"
        lines = [head]
        r = self.spec.requirements
        for k in r.active():
            bound = "at least" if k in r.LOWER else "limit"
            lines.append(
                f"  {k:<14} {_fmt(b.values[k]):>10} ({bound} {getattr(r, k):g})  margin {b.margins[k]:+.3f}"
                f"  worst: {b.worst_run.get(k, '-')}"
            )
        lines.append(f"  {'stable':<14} {int(b.values['stable'])}/{b.runs} runs  margin {b.margins['stable']:+.3f}")
        return "\n".join(lines)


def _fmt(v) -> str:
    return "never" if not math.isfinite(v) else f"{v:.4g}"


def _json(v):
    v = float(v)
    return v if math.isfinite(v) else None


class _RunSet:
    """The spec's runs, ready for simulate_batch."""

    def __init__(self, spec: Spec):
        runs = spec.runs()
        self.labels = [label for label, _, _ in runs]
        self.plants = [p for _, p, _ in runs]
        shared = {c.name: c.disturbance for c in spec.cases}
        self.disturbances = [shared[c.name] for _, _, c in runs]
        self.spec = spec
        self._noise: np.ndarray | None = None
        self._linear: PlantModel | None = None

    def __len__(self):
        return len(self.plants)

    def evaluate(self, controller, params: dict) -> Evaluation:
        s = self.spec
        if s.move is not None:  # every family tracks the move, with its model's feed-forward
            controller = tracking(controller, s.move)
        r = s.requirements
        active = r.active()
        result = simulate_batch(
            self.plants,
            controller,
            horizon=s.horizon,
            dt=s.dt,
            control_every=s.control_every,
            q0=np.asarray(s.q0),
            disturbances=self.disturbances,
            state_bound=STATE_BOUND,
            implementation=s.implementation,
        )
        m = response_metrics(result, s.q0, band=r.band)
        stable = ~m["diverged"] & np.all(m["tail_speed"] <= r.rest_speed, axis=1)
        n_runs = len(self.plants)
        ev = Evaluation(params, runs=n_runs, requirements=active + ("stable",))
        per_run = {
            "settling_time": m["settling_time"],
            "overshoot": m["overshoot_pct"],
            "peak_torque": m["peak_tau"],
            "final_error": m["final_error"],
        }
        band = r.band * m["step"]
        graded = np.where(
            np.isfinite(m["settling_time"]), m["settling_time"], s.horizon * (1.0 + m["final_error"] / band)
        )
        for key, arr in per_run.items():
            limit = getattr(r, key)
            if not stable.any():
                ev.values[key], ev.margins[key] = math.inf, -math.inf
                continue
            worst = np.max(arr, axis=1)
            worst[~stable] = -math.inf
            i = int(np.argmax(worst))
            ev.values[key] = float(worst[i])
            ev.worst_run[key] = self.labels[i]
            value = (
                float(np.max(np.where(stable[:, None], graded, -math.inf)))
                if key == "settling_time"
                else ev.values[key]
            )
            ev.margins[key] = 1.0 - value / limit
        if "period_margin" in active:
            if self._linear is None:  # the nominal plant at q_d, once per run set
                self._linear = plant_model(s.plant, s.q_d)
            ev.values["period_margin"] = stable_period_ratio(
                controller, self._linear, period=s.period, delay=1, up_to=PERIOD_SEARCH * r.period_margin
            )
            ev.margins["period_margin"] = ev.values["period_margin"] / r.period_margin - 1.0
            ev.worst_run["period_margin"] = "nominal / sampled-data loop at q_d, one extra sample of delay"
        if "noise_torque" in active:
            ev.values["noise_torque"] = self.noise_torque(controller)
            ev.margins["noise_torque"] = 1.0 - ev.values["noise_torque"] / r.noise_torque
            ev.worst_run["noise_torque"] = f"nominal / sensor noise {r.noise_rms:g} rad rms"
        unstable = float(np.mean(~stable))
        ev.values["stable"] = float(np.sum(stable))
        ev.margins["stable"] = 1.0 if unstable == 0 else -unstable
        perf = np.array([_compress(ev.margins[k]) for k in PERFORMANCE])
        worst = min(
            perf.min(),
            *(_compress(ev.margins[k]) for k in CONSTRAINTS if k in ev.margins and ev.margins[k] < 0),
            math.inf,
        )
        ev.objective = float(100.0 * unstable - worst - 0.01 * np.mean(perf))
        if not stable.any():  # every margin is -inf: grade by how far the runs got, not one constant
            ev.objective += UNSTABLE_SPAN * (1.0 - unstable_progress(result, m["tail_speed"], r.rest_speed))
        return ev

    def noise_torque(self, controller) -> float:
        """rms of u (worst joint) from white sensor noise on the nominal plant, from equilibrium."""
        s, r = self.spec, self.spec.requirements
        if self._noise is None:
            steps = int(round(r.noise_horizon / s.dt))
            n = s.plant.dof
            w = np.zeros((steps, 3 * n))
            w[:, :n] = r.noise_rms * np.random.default_rng(s.tuner_seed).standard_normal((steps, n))
            self._noise = w
        res = simulate_batch(
            [self.plants[0]],
            controller,
            horizon=r.noise_horizon,
            dt=s.dt,
            control_every=s.control_every,
            q0=np.asarray(s.q_d),
            disturbances=[self._noise],
            controller_state0=equilibrium_state(controller),
            state_bound=STATE_BOUND,
            implementation=s.implementation,
        )
        assert res.diverged is not None  # a batch result
        if res.diverged[0]:
            return math.inf
        return float(np.max(np.sqrt(np.mean(res.u[0, :-1] ** 2, axis=0))))


def unstable_progress(result, tail_speed, rest_speed: float) -> float:
    """How far a candidate none of whose runs is stable got, in [0, 1): per run, a diverged run
    the fraction of the horizon it stayed within the state bound, halved (in [0, ½)); a run that
    stayed bounded but is not at rest ½ + ½·rest_speed / (its worst tail speed) (in [½, 1)); the
    mean over the runs. The optimizer then climbs from diverging to slow to nearly at rest.

    Parameters
    ----------
    result : SimulationResult
        The candidate's batch (its ``rows``, ``diverged`` and ``t``).
    tail_speed : ndarray (runs, n)
        Max |v| per joint over the end of each run (:func:`~nlhinf.analysis.metrics.response_metrics`).
    rest_speed : float
        The spec's speed at rest [rad/s], > 0.

    Returns
    -------
    float
    """
    rows = np.asarray(result.rows, dtype=float)
    diverged = np.asarray(result.diverged, dtype=bool)
    reached = 0.5 * np.minimum(rows / result.t.shape[-1], 1.0 - 1e-12)
    bounded = 0.5 + 0.5 * rest_speed / np.maximum(np.max(tail_speed, axis=1), rest_speed * (1 + 1e-12))
    return float(np.mean(np.where(diverged, reached, bounded)))


def design_context(spec: Spec) -> DesignContext:
    """What the spec's designs are built on: its nominal plant, q_d and controller period."""
    return DesignContext(spec.plant, tuple(spec.q_d), spec.period)


def evaluate_point(family: Family, params: dict, spec: Spec, runs: _RunSet | None = None) -> Evaluation:
    """One candidate, built and scored; a candidate that cannot be built scores FAILED (a
    module-level function, so that worker processes can run it)."""
    runs = _RunSet(spec) if runs is None else runs
    try:
        controller = family.make(params, design_context(spec))
        return runs.evaluate(controller, params)
    except (SynthesisError, ParameterError, DivergenceError, np.linalg.LinAlgError) as exc:
        active = spec.requirements.active()
        return Evaluation(
            params,
            error=f"{type(exc).__name__}: {exc}",
            runs=len(runs),
            requirements=active + ("stable",),
            margins={k: -math.inf for k in active + ("stable",)},
            values={**{k: math.inf for k in active}, "stable": 0.0},
        )


#: A worker process's search: (family, spec, its runs), sent once by the pool's initializer.
_WORKER: tuple = ()


def _start_worker(family: Family, spec: Spec) -> None:
    global _WORKER
    _WORKER = (family, spec, _RunSet(spec))


def _evaluate_in_worker(params: dict) -> Evaluation:
    family, spec, runs = _WORKER
    return evaluate_point(family, params, spec, runs)


def _evaluate_on_dask(search, params: dict) -> Evaluation:
    family, spec = search
    return evaluate_point(family, params, spec)


def _mapper(family: Family, spec: Spec, workers: int, executor):
    """map(list of params) -> list of Evaluations: on the given executor (a Dask Client, the
    search scattered to its workers once) or on ``workers`` > 1 processes (the search sent once
    to each); plus what to shut down afterwards. None for ``workers`` = 1: the search evaluates
    in this process, one point at a time."""
    if executor is not None:
        if not (hasattr(executor, "scatter") and hasattr(executor, "gather")):
            raise TypeError(f"executor={executor!r}: must be a dask.distributed Client")
        search = executor.scatter((family, spec), broadcast=True)
        return (lambda tasks: executor.gather(executor.map(_evaluate_on_dask, [search] * len(tasks), tasks))), None
    if workers == 1:
        return None, None
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # forkserver: no fork of a process that holds C++ threads and OpenBLAS's thread pool
    pool = ProcessPoolExecutor(
        workers,
        mp_context=multiprocessing.get_context("forkserver"),
        initializer=_start_worker,
        initargs=(family, spec),
    )
    return (lambda tasks: list(pool.map(_evaluate_in_worker, tasks))), pool


def _compress(m: float) -> float:
    if m >= -1.0:
        return m
    return -1.0 - math.log(min(-m, 1e300))


def _resolve(problem_or_plant, spec) -> Spec:
    if spec is None:
        spec = default_spec()
    elif isinstance(spec, (str, Path)):
        spec = load_spec(spec)
    elif not isinstance(spec, Spec):
        raise TypeError(f"spec={spec!r}: must be a Spec, a spec file path or None (the default spec)")
    if problem_or_plant is None:
        return spec.checked()
    if isinstance(problem_or_plant, Problem):
        plant, q_d = problem_or_plant.plant, tuple(problem_or_plant.q_d)
    elif isinstance(problem_or_plant, Plant):
        plant, q_d = problem_or_plant, spec.q_d
    else:
        raise TypeError(f"problem_or_plant={problem_or_plant!r}: must be a Problem, a Plant or None (the spec's plant)")
    if plant.torque_limit is None:  # keep the spec's actuator limit
        plant = replace(plant, torque_limit=tuple(spec.plant.limits.tolist()))
    return replace(spec, plant=plant, q_d=q_d).checked()


def tune(
    problem_or_plant=None,
    spec=None,
    family="pid",
    *,
    budget: int | None = None,
    seed: int | None = None,
    progress=None,
    workers: int = 1,
    executor=None,
) -> TuneResult:
    """Design a controller of ``family`` to ``spec`` (see the module docstring for the method).

    Parameters
    ----------
    problem_or_plant : Problem, Plant or None
        The nominal plant to design for (a Problem also gives q_d; a Plant without a torque limit
        gets the spec's actuator limit). None: the spec's plant.
    spec : Spec, path or None
        The requirements, plants, cases and budget; None: :func:`~nlhinf.tuning.default_spec`.
    family : str or Family
        ``"pd_gravity"``, ``"pid"``, ``"friction_observer"``, ``"hinf_paper"``,
        ``"hinf_weighted"`` or any registered family (:func:`nlhinf.tuning.register_family`).
    budget, seed : int, optional
        Override the spec's number of closed-loop evaluations (≥ 1) and the optimizer's seed.
    progress : callable, optional
        Called as ``progress(done, budget, best_objective)`` after each evaluation.
    workers : int
        Worker processes evaluating a generation's candidates in parallel (1: this process).
        The result does not depend on it.
    executor : dask.distributed.Client, optional
        Evaluate them on this Dask cluster instead (e.g. the campaign's); ``workers`` is then
        ignored. The result does not depend on it either.

    Returns
    -------
    TuneResult
        The best design, its gains and margins, and the binding requirement (``meets_spec``
        False when the spec cannot be met within the budget: ``best.violated`` lists what fails).

    Raises
    ------
    SpecError, ParameterError, TypeError
        A bad spec, family or argument (the message names it).

    Examples
    --------
    >>> import nlhinf
    >>> result = nlhinf.tune(nlhinf.Plant(), family="pid", budget=40)   # doctest: +SKIP
    >>> result.meets_spec, result.binding, result.gains["kp"]           # doctest: +SKIP
    """
    spec = _resolve(problem_or_plant, spec)
    fam = get_family(family)
    if budget is not None:
        spec = replace(spec, budget=check.integer(budget, "budget", minimum=1, maximum=10**7))
    if seed is not None:
        spec = replace(spec, tuner_seed=check.integer(seed, "seed", minimum=0, maximum=2**32 - 1))
    if progress is not None and not callable(progress):
        raise TypeError(f"progress={progress!r}: must be callable or None")
    workers = check.integer(workers, "workers", minimum=1, maximum=1024)
    start, cpu_start = time.perf_counter(), time.process_time()
    search = _Search(fam, spec, progress)
    search.global_stage(workers, executor)
    search.local_stage()
    best = min(search.archive, key=lambda e: e.objective)
    if best.error is not None:
        raise SpecError(f"family {fam.name!r}: no candidate of {spec.budget} could be built; last error: {best.error}")
    controller = fam.make(best.params, design_context(spec))
    return TuneResult(
        fam,
        spec,
        best,
        controller,
        fam.gains(best.params, controller),
        len(search.archive),
        search.failed,
        search.history,
        time.perf_counter() - start,
        time.process_time() - cpu_start,
    )


def _point_key(u) -> tuple:
    """A point of the unit box as a dictionary key (12 decimals: Nelder–Mead revisits points)."""
    return tuple(np.round(np.asarray(u, dtype=float), 12))


class _Search:
    """The state of one tuning run: every evaluation in order (the archive), the best objective
    so far after each, and the evaluations made ahead in parallel. Its two stages, a global
    differential evolution on (1 − LOCAL_FRACTION) of the budget and Nelder–Mead from the best
    point on the rest, share :meth:`objective`, which counts each new point once."""

    def __init__(self, fam: Family, spec: Spec, progress):
        self.fam, self.spec, self.progress = fam, spec, progress
        self.runs = _RunSet(spec)
        self.archive: list[Evaluation] = []
        self.history: list[float] = []
        self.failed = 0
        self.seen: dict = {}
        self.ready: dict = {}  # evaluations done ahead, in parallel, of the serial bookkeeping

    def objective(self, u) -> float:
        key = _point_key(u)
        if key in self.seen:  # the same point again (Nelder–Mead at the box's edge): not a new evaluation
            return self.seen[key]
        if len(self.archive) >= self.spec.budget:
            return FAILED * 10  # past the budget: not simulated, never selected
        params = self.fam.params_at(u)
        ev = self.ready.pop(key) if key in self.ready else evaluate_point(self.fam, params, self.spec, self.runs)
        self.failed += ev.error is not None
        self.archive.append(ev)
        self.seen[key] = ev.objective
        self.history.append(min(self.history[-1], ev.objective) if self.history else ev.objective)
        if self.progress is not None:
            self.progress(len(self.archive), self.spec.budget, self.history[-1])
        return ev.objective

    def global_stage(self, workers: int, executor) -> None:
        """Differential evolution over the unit box, its generations evaluated in parallel
        (``workers`` processes or the Dask ``executor``) with the same result as serially."""
        from scipy.optimize import differential_evolution

        fam, spec = self.fam, self.spec
        pop = POPSIZE * fam.dim
        global_budget = max(1, int(round((1.0 - LOCAL_FRACTION) * spec.budget)))
        maxiter = max(0, math.ceil(global_budget / pop) - 1)
        seed_kw = "rng" if "rng" in inspect.signature(differential_evolution).parameters else "seed"
        stop_at = min(global_budget, spec.budget)

        def global_objective(u):
            return self.objective(u) if len(self.archive) < stop_at else FAILED * 10

        run_map, pool = _mapper(fam, spec, workers, executor)

        def generation(func, points):
            """DE's map over a generation: the points the serial loop would evaluate (new, within
            the budget), evaluated in parallel first; then func in order, as without parallelism."""
            points = list(points)
            todo: dict = {}
            count = len(self.archive)
            for u in points:
                key = _point_key(u)
                if count >= stop_at:
                    break
                if key in self.seen or key in todo:
                    continue
                todo[key] = fam.params_at(u)
                count += 1
            if len(todo) > 1 and run_map is not None:
                done = run_map(list(todo.values()))
                self.ready.update(zip(todo, done))
            return [func(u) for u in points]

        try:
            differential_evolution(
                global_objective,
                [(0.0, 1.0)] * fam.dim,
                strategy="best1bin",
                popsize=POPSIZE,
                maxiter=maxiter,
                tol=0.0,
                atol=0.0,
                mutation=(0.5, 1.0),
                recombination=0.7,
                init="latinhypercube",
                polish=False,
                updating="deferred",
                workers=generation if run_map is not None else 1,
                **{seed_kw: spec.tuner_seed},
            )
        finally:
            if pool is not None:
                pool.shutdown()
            self.ready.clear()

    def local_stage(self) -> None:
        """Nelder–Mead from the best point on the rest of the budget, restarted with a wider
        simplex when it converges; random points only if it cannot move at all."""
        from scipy.optimize import minimize

        fam, spec, archive = self.fam, self.spec, self.archive

        def local_objective(u):
            return self.objective(np.clip(u, 0.0, 1.0))

        edge = SIMPLEX
        while len(archive) < spec.budget:
            best_i = min(range(len(archive)), key=lambda i: archive[i].objective)
            x0 = np.array([p.unit_of(archive[best_i].params[p.name]) for p in fam.parameters])
            simplex = np.vstack(
                [x0]
                + [np.clip(x0 + edge * np.eye(fam.dim)[i] * (1 if x0[i] < 0.5 else -1), 0, 1) for i in range(fam.dim)]
            )
            before, best_before = len(archive), self.history[-1]
            edge = min(0.5, 2 * edge)
            minimize(
                local_objective,
                x0,
                method="Nelder-Mead",
                options={
                    "maxfev": spec.budget - len(archive),
                    "initial_simplex": simplex,
                    "xatol": 1e-4,
                    "fatol": 1e-6,
                },
            )
            if len(archive) == before:
                break
            if self.history[-1] < best_before:
                edge = SIMPLEX
        while len(archive) < spec.budget:  # (only if Nelder–Mead could not move at all)
            self.objective(np.random.default_rng(spec.tuner_seed + len(archive)).uniform(size=fam.dim))


def _tune_alone(task) -> TuneResult:
    """tune() of one family in a worker (the controller is rebuilt by the caller: a C++ object
    does not travel between processes)."""
    spec, name, budget, seed = task
    result = tune(None, spec, name, budget=budget, seed=seed)
    return replace(result, controller=None)


def tune_families(
    spec=None, families=None, *, budget=None, seed=None, workers: int = 1, executor=None, progress=None
) -> list:
    """:func:`tune` for several families of one spec (default: the spec's ``families``).

    With ``workers`` > 1 or a Dask ``executor`` the families run side by side, one search per
    worker process or task (each as :func:`tune` runs it alone: the same results, whatever the
    parallelism; the H∞ families, about twice as costly, are started first, and the results
    come back in the order asked for); with fewer families than workers, each family's generations
    are evaluated in parallel instead. ``progress(done, total, text)`` is called per evaluation
    when the families run one after the other, per family otherwise.
    """
    spec = _resolve(None, spec)
    names = [get_family(f).name for f in (families or spec.families)]
    workers = check.integer(workers, "workers", minimum=1, maximum=1024)
    total = (spec.budget if budget is None else budget) * len(names)
    side_by_side = executor is not None or (workers > 1 and len(names) >= workers)
    if not side_by_side:
        results: list[TuneResult] = []
        for name in names:
            done = sum(r.evaluations for r in results)

            def report(k, _total, best, name=name, done=done):
                if progress is not None:
                    progress(done + k, total, f"tuning {name}: {k}/{_total} evaluations, best objective {best:.4g}")

            results.append(tune(None, spec, name, budget=budget, seed=seed, progress=report, workers=workers))
        return results
    # the costliest searches first, so that no worker is left with one of them at the end
    order = sorted(range(len(names)), key=lambda i: -_expected_cost(names[i]))
    tasks = [(spec, names[i], budget, seed) for i in order]
    finished: list = [None] * len(names)
    if executor is not None:
        if not (hasattr(executor, "submit") and hasattr(executor, "gather")):
            raise TypeError(f"executor={executor!r}: must be a dask.distributed Client")
        futures = [executor.submit(_tune_alone, t, pure=False) for t in tasks]
        for i, result in zip(order, executor.gather(futures)):
            finished[i] = result
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(
            min(workers, len(tasks)), mp_context=multiprocessing.get_context("forkserver")
        ) as pool:
            index = {pool.submit(_tune_alone, t): i for i, t in zip(order, tasks)}
            for future in as_completed(index):
                finished[index[future]] = result = future.result()
                if progress is not None:
                    done = sum(r.evaluations for r in finished if r is not None)
                    progress(done, total, f"tuned {result.family.name}")
    ctx = design_context(spec)
    return [replace(r, controller=r.family.make(r.best.params, ctx)) for r in finished]


#: CPU of an evaluation of an H∞ family (a γ-iteration and its Riccati solves at each candidate)
#: relative to a baseline's: about 2 on the default spec (bench/RESULTS.md, "Design to a spec").
HINF_COST = 2.0


def _expected_cost(name: str) -> float:
    """A family's expected search cost relative to a baseline's (only the order of the side-by-side
    searches depends on it, never a result)."""
    kind = KINDS.get(name)
    return HINF_COST if kind is not None and kind.hinf else 1.0


def evaluate(controller, spec=None, params: dict | None = None) -> Evaluation:
    """The spec's requirements for one given controller (no search): its values, margins and
    binding requirement, exactly as :func:`tune` scores a candidate."""
    spec = _resolve(None, spec)
    return _RunSet(spec).evaluate(controller, params or {})


def build(family, params: dict, spec=None):
    """The controller of ``family`` at ``params`` on the spec's nominal plant (e.g. from a file
    written by ``nlhinf tune``)."""
    spec = _resolve(None, spec)
    return get_family(family).make(params, design_context(spec))
