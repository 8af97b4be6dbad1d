"""The plan of a campaign: what every stage after the checks shares (the engine on the workers,
the output folder, the summary, the worst-case search and the runner).

:class:`CampaignPlan` is a campaign resolved for the workers (picklable: Dask sends it to each
worker once); :class:`WorstCaseOptions` the options of its worst-case search; :data:`FORMAT`
the version of the folder's manifest; :func:`digest_of` the digest that identifies a campaign in
its folder; :func:`nlhinf_version` the version every worker must run.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...models.plant import Plant
from ...sim.implementation import Implementation
from .metrics import metric_names

FORMAT = "nlhinf-campaign/1"


@dataclass(frozen=True)
class WorstCaseOptions:
    """The worst-case search (differential evolution over the uncertainty box).

    Attributes
    ----------
    metric : str or None
        The metric to maximise (default: the campaign's ``rank_by``).
    population : int or None
        Points per generation (≥ 5; default max(10, 2 × the number of uncertain knobs)).
    generations : int
        Most generations after the first (differential_evolution's maxiter).
    seeded_from : int
        The campaign's worst runs placed in the first population (the rest: a Latin hypercube).
    seed : int or None
        Seed of the search (default: the campaign seed).
    tol : float
        differential_evolution's relative convergence tolerance.
    """

    metric: str | None = None
    population: int | None = None
    generations: int = 10
    seeded_from: int = 5
    seed: int | None = None
    tol: float = 0.01


@dataclass(frozen=True)
class CampaignPlan:
    """A campaign resolved for the workers: nominal values, knobs, the controller's recipe.

    ``knobs`` are in the order of the run's uniform draws: the uncertain plant coefficients (in
    :meth:`Plant.coefficients` order), the initial conditions (q, v, s per joint), then the
    disturbance knobs (entry by entry). ``digest`` identifies what determines the chunks'
    content (not the chunk size, the summary or the worst-case options).
    """

    name: str
    runs: int
    seed: int
    chunk_runs: int
    nominal: Plant
    q_d: np.ndarray
    q0: np.ndarray
    v0: np.ndarray
    s0: np.ndarray
    horizon: float
    dt: float
    steps: int
    control_every: int
    state_bound: float
    controller: str
    controller_params: dict
    recipe: dict
    builder: Callable[[dict], Any]  # the kind's build(recipe): travels with the plan to the workers
    knobs: tuple
    disturbances: tuple
    disturbance_labels: tuple
    rho: float
    settling_band: float
    settling_tol: float
    failure: dict
    worst: int
    rank_by: str
    worst_case: WorstCaseOptions | None
    description: dict
    digest: str
    implementation: Implementation = field(default_factory=Implementation)  # of every run

    @property
    def dof(self) -> int:
        return self.nominal.dof

    @property
    def knob_names(self) -> list[str]:
        return [k.name for k in self.knobs]

    @property
    def metric_names(self) -> list[str]:
        return metric_names(self.dof)

    @property
    def chunks(self) -> int:
        return -(-self.runs // self.chunk_runs)

    def chunk_range(self, index: int) -> tuple[int, int]:
        start = index * self.chunk_runs
        return start, min(self.runs, start + self.chunk_runs)


def digest_of(description: dict) -> str:
    """32 hex digits of the SHA-256 of the description as canonical JSON."""
    text = json.dumps(description, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def nlhinf_version() -> str:
    """The installed nlhinf's version ("0+unknown" for a source tree used in place): part of a
    plan's digest, and what every worker must have."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("nlhinf")
    except PackageNotFoundError:  # a source tree used in place
        return "0+unknown"
