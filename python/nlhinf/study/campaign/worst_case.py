"""Worst-case search over the uncertainty box: the nonlinear analogue of MATLAB's ``wcgain``.

:func:`worst_case_search` maximises one metric of the nonlinear closed loop over the box of the
campaign's knobs with :func:`scipy.optimize.differential_evolution` (vectorized: each generation
is one batch of runs through the same chunked engine as the Monte Carlo, on the Dask cluster
when one is given). The first population holds the campaign's worst runs (``seeded_from``) and
a Latin hypercube for the rest. Knobs whose box is a point stay fixed.

The score of a run is its metric value, except: a diverged run scores 2e9 (worse than any
finite value) and stops the search — a divergence is the worst case —, a metric of ∞ (a joint
not settled) scores 1e9, an undefined one (NaN) 0, and a sample the models refuse −1e9. A run
with noise disturbances keeps one noise realization for the whole search: that of the worst
seeding run (its seed), so the search compares parameter sets, not noise draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .engine import evaluate
from .plan import CampaignPlan, WorstCaseOptions
from .uncertainty import run_seed

DIVERGED_SCORE = 2e9
NOT_SETTLED_SCORE = 1e9
INVALID_SCORE = -1e9


class LocalEvaluator:
    """Evaluates points in this process (C++ threads), in chunks of the plan's chunk size."""

    def __init__(self, plan: CampaignPlan, threads: int = 1):
        self.plan = plan
        self.threads = threads

    def __call__(self, runs, seeds, given) -> dict:
        parts = []
        step = self.plan.chunk_runs
        for a in range(0, len(runs), step):
            parts.append(
                evaluate(self.plan, runs[a : a + step], seeds[a : a + step], given[a : a + step], threads=self.threads)[
                    "columns"
                ]
            )
        return concat_columns(parts)


def concat_columns(parts: list[dict]) -> dict:
    out: dict[str, Any] = {}
    for key in parts[0]:
        if key == "reason":
            out[key] = [r for p in parts for r in p[key]]
        else:
            out[key] = np.concatenate([p[key] for p in parts])
    return out


def score(cols: dict, metric: str) -> np.ndarray:
    """The search's score of each evaluated run (see the module docstring)."""
    v = np.asarray(cols[metric], dtype=float).copy()
    v[np.isnan(v)] = 0.0
    v[np.isposinf(v)] = NOT_SETTLED_SCORE
    v[np.asarray(cols["diverged"], dtype=bool)] = DIVERGED_SCORE
    v[np.asarray(cols["invalid"], dtype=bool)] = INVALID_SCORE
    return v


@dataclass
class WorstCaseResult:
    """What the search found.

    Attributes
    ----------
    metric : str
        The maximised metric; ``value`` its largest value found (NaN if the worst run diverged).
    diverged : bool
        The worst point found diverges (the search stopped there).
    parameters : dict
        The knob values of the worst point; ``seed`` the run seed used for its noise.
    evaluations, generations : int
        Runs simulated by the search and generations done.
    campaign_worst : float
        The campaign's largest value of the metric (over the runs that did not diverge).
    trajectory : dict or None
        The worst point simulated again with its samples (t, q, v, s, u, tau, controller_state, w).
    history : list of float
        The best score after each generation.
    """

    metric: str
    value: float
    diverged: bool
    reason: str
    parameters: dict
    seed: int
    evaluations: int
    generations: int
    converged: bool
    message: str
    campaign_worst: float
    seeded_runs: list = field(default_factory=list)
    history: list = field(default_factory=list)
    trajectory: dict | None = None
    metrics: dict = field(default_factory=dict)

    def summary(self) -> dict:
        return {
            "metric": self.metric,
            "value": self.value,
            "diverged": self.diverged,
            "reason": self.reason,
            "parameters": self.parameters,
            "seed": self.seed,
            "evaluations": self.evaluations,
            "generations": self.generations,
            "converged": self.converged,
            "message": self.message,
            "campaign_worst": self.campaign_worst,
            "seeded_runs": self.seeded_runs,
            "history": self.history,
            "metrics": self.metrics,
            "beats_campaign": bool(
                self.diverged or not math.isfinite(self.campaign_worst) or self.value >= self.campaign_worst
            ),
        }


def worst_case_search(
    plan: CampaignPlan, table=None, *, evaluator=None, options: WorstCaseOptions | None = None, progress=None
) -> WorstCaseResult:
    """Maximise ``options.metric`` over the knobs' box (see the module docstring).

    Parameters
    ----------
    plan : CampaignPlan
        The campaign (``Campaign.plan()``).
    table : pyarrow.Table, optional
        The campaign's results: its worst runs seed the first population.
    evaluator : callable, optional
        ``evaluator(runs, seeds, given) -> columns``; default: this process (LocalEvaluator).
        The campaign runner passes one that sends the chunks to its Dask cluster.
    options : WorstCaseOptions, optional
        Default: the plan's (or WorstCaseOptions()).
    """
    from scipy.optimize import differential_evolution

    opts = options or plan.worst_case or WorstCaseOptions()
    metric = opts.metric or plan.rank_by
    evaluator = evaluator or LocalEvaluator(plan)
    free = [i for i, k in enumerate(plan.knobs) if not k.fixed]
    if not free:
        raise ValueError("worst-case search: no knob has a range (nothing to search)")
    lo = np.array([plan.knobs[i].lo for i in free])
    hi = np.array([plan.knobs[i].hi for i in free])
    population = opts.population or max(10, 2 * len(free))
    search_seed = int(opts.seed if opts.seed is not None else plan.seed % 2**32)
    seeding = _Seeding.of(plan, table, metric, min(opts.seeded_from, population))
    init = seeding.first_population(plan, free, lo, hi, population, search_seed)
    search = _Search(plan, evaluator, free, metric, seeding.noise_seed, progress)
    res = differential_evolution(
        search.objective,
        list(zip(lo, hi)),
        init=init,
        maxiter=opts.generations,
        tol=opts.tol,
        seed=search_seed,
        polish=False,
        vectorized=True,
        updating="deferred",
        callback=search.callback,
    )
    return search.result(res, seeding)


@dataclass
class _Seeding:
    """The campaign's worst runs that seed the first population, the noise seed of the search
    (the worst seeding run's; run 0's without one) and the campaign's largest metric value."""

    rows: list
    cols: dict
    noise_seed: int
    campaign_worst: float

    @classmethod
    def of(cls, plan: CampaignPlan, table, metric: str, count: int) -> _Seeding:
        from .summary import worst_order

        seeding = cls([], {}, run_seed(plan.seed, 0), -math.inf)
        if table is None or not table.num_rows:
            return seeding
        names = ["run", "seed", "diverged", "invalid", "diverged_at", metric] + plan.knob_names
        cols = {n: table.column(n).to_numpy(zero_copy_only=False) for n in dict.fromkeys(names)}
        seeding.cols = cols
        seeding.rows = list(worst_order(cols, metric)[:count])
        if seeding.rows:
            seeding.noise_seed = int(cols["seed"][seeding.rows[0]])
        ok = ~cols["diverged"].astype(bool) & ~cols["invalid"].astype(bool)
        finite_ok = np.asarray(cols[metric], dtype=float)[ok]
        finite_ok = finite_ok[~np.isnan(finite_ok)]
        if finite_ok.size:
            seeding.campaign_worst = float(np.max(finite_ok))
        return seeding

    def first_population(self, plan: CampaignPlan, free: list, lo, hi, population: int, seed: int) -> np.ndarray:
        """The seeding runs' free knob values, then a Latin hypercube over the box for the rest."""
        from scipy.stats import qmc

        init = np.empty((population, len(free)))
        for r, row in enumerate(self.rows):
            init[r] = [self.cols[plan.knob_names[i]][row] for i in free]
        rest = population - len(self.rows)
        if rest:
            init[len(self.rows) :] = qmc.scale(qmc.LatinHypercube(d=len(free), seed=seed).random(rest), lo, hi)
        return init

    def seeded_runs(self) -> list[int]:
        return [int(self.cols["run"][r]) for r in self.rows]


class _Search:
    """differential_evolution's objective (a generation's points as one batch of runs) and
    callback (the progress line; a stop at the first divergence), and the best point found."""

    def __init__(self, plan: CampaignPlan, evaluator, free: list, metric: str, noise_seed: int, progress):
        self.plan = plan
        self.evaluator = evaluator
        self.free = free
        self.metric = metric
        self.noise_seed = noise_seed
        self.progress = progress
        self.base = np.array([k.lo for k in plan.knobs], dtype=float)  # the fixed knobs' values
        self.evals = 0
        self.gen = 0
        self.best_score = -math.inf
        self.best: np.ndarray | None = None
        self.best_cols: dict | None = None
        self.diverged = False
        self.history: list = []

    def points(self, x_cols: np.ndarray) -> np.ndarray:  # (dims, S) -> (S, K)
        full = np.tile(self.base, (x_cols.shape[1], 1))
        full[:, self.free] = x_cols.T
        return full

    def objective(self, x_cols):
        x_cols = np.atleast_2d(np.asarray(x_cols, dtype=float))
        if x_cols.shape[0] != len(self.free):
            x_cols = x_cols.T
        given = self.points(x_cols)
        s = given.shape[0]
        runs = -(np.arange(s, dtype=np.int64) + 1 + self.evals)  # search runs get negative indices
        cols = self.evaluator(runs, np.full(s, self.noise_seed, dtype=np.int64), given)
        self.evals += s
        sc = score(cols, self.metric)
        j = int(np.argmax(sc))
        if sc[j] > self.best_score:
            self.best_score = float(sc[j])
            self.best = given[j].copy()
            self.best_cols = {k: v[j] for k, v in cols.items()}
        if np.any(np.asarray(cols["diverged"], dtype=bool)):
            self.diverged = True
        return -sc

    def callback(self, intermediate_result):
        self.gen += 1
        self.history.append(self.best_score)
        if self.progress is not None:
            best = "diverged" if self.diverged else f"{self.best_score:.4g}"
            self.progress.note(
                f"worst-case search: generation {self.gen}, {self.evals} runs, best {self.metric} {best}"
            )
        if self.diverged:
            raise StopIteration

    def result(self, res, seeding: _Seeding) -> WorstCaseResult:
        """The best point found, simulated again with its trajectory."""
        from .summary import resimulate, run_arrays

        plan = self.plan
        best, bc = self.best, self.best_cols
        assert best is not None and bc is not None  # the first generation is always evaluated
        message = (
            "stopped at the first diverged run (a divergence is the worst case)" if self.diverged else str(res.message)
        )
        again, result, rows = resimulate(plan, np.array([-1]), np.array([self.noise_seed]), best[None, :])
        return WorstCaseResult(
            metric=self.metric,
            value=float(bc[self.metric]),
            diverged=bool(bc["diverged"]),
            reason=str(bc["reason"]),
            parameters={plan.knob_names[i]: float(best[i]) for i in range(len(plan.knobs))},
            seed=self.noise_seed,
            evaluations=self.evals,
            generations=self.gen,
            converged=bool(res.success) and not self.diverged,
            message=message,
            campaign_worst=seeding.campaign_worst,
            seeded_runs=seeding.seeded_runs(),
            history=self.history,
            trajectory=run_arrays(result, 0) if result is not None and rows else None,
            metrics={m: float(again[m][0]) for m in plan.metric_names},
        )
