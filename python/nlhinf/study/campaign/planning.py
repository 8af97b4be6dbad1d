"""From a checked campaign to its plan: the controller designed once on the nominal plant, the
chunk size, the digest that identifies the campaign in its folder."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .controllers import controller_kind
from .plan import CampaignPlan, digest_of, nlhinf_version
from .rules import check, parsed_controller

if TYPE_CHECKING:
    from .spec import Campaign

#: Samples one chunk may hold in a worker (bytes): the batch keeps every step of every run.
CHUNK_BYTES = 48e6


def plan_campaign(c: Campaign, workers: int | None = None) -> CampaignPlan:
    """Check ``c`` (:func:`~.rules.check`), design its controller and size its chunks (for
    ``workers`` workers when known): the plan the workers run."""
    knobs, description = check(c)
    s = c.scenario
    name, params = parsed_controller(c)
    kind = controller_kind(name)
    design = {"rho": s.rho, "gamma": s.gamma, "eps": s.eps, "v_bar": s.v_bar, "scenario": s}
    recipe = kind.prepare(s.plant, s.q_d, dict(params), design)
    steps = int(round(s.horizon / s.dt))
    if c.chunk_runs:
        chunk = c.chunk_runs
    else:
        states = len(kind.build(recipe).state_labels)
        tables = any(not d.constant() for d in c.disturbances)
        chunk = auto_chunk_runs(c.runs, steps, s.plant.dof, workers, states, tables)
    rho = float(c.rho if c.rho is not None else s.rho)
    return CampaignPlan(
        name=c.name,
        runs=c.runs,
        seed=c.seed,
        chunk_runs=chunk,
        nominal=s.plant,
        q_d=np.array(s.q_d, dtype=float),
        q0=np.array(s.q0, dtype=float),
        v0=np.array(s.v0, dtype=float),
        s0=np.array(s.s0, dtype=float),
        horizon=float(s.horizon),
        dt=float(s.dt),
        steps=steps,
        control_every=int(s.control_every),
        state_bound=float(s.state_bound),
        controller=name,
        controller_params=dict(params),
        recipe=recipe,
        builder=kind.build,
        knobs=tuple(knobs),
        disturbances=tuple(c.disturbances),
        disturbance_labels=tuple(d.label(k) for k, d in enumerate(c.disturbances)),
        rho=rho,
        settling_band=float(c.settling_band),
        settling_tol=float(c.settling_tol),
        failure=dict(c.failure),
        worst=c.worst,
        rank_by=c.rank_by,
        worst_case=c.worst_case,
        description=description,
        digest=digest_of({**description, "nlhinf": nlhinf_version()}),
        implementation=s.implementation,
    )


def auto_chunk_runs(
    runs: int,
    steps: int,
    dof: int,
    workers: int | None = None,
    controller_states: int | None = None,
    tables: bool = True,
) -> int:
    """Runs per chunk: at most CHUNK_BYTES of samples per chunk in a worker (x, controller
    state, u, τ and, for time-varying disturbances, w per step), at most 256, and at least 4
    chunks per worker when there are enough runs (so a slow or lost worker delays little)."""
    nc = 3 * dof if controller_states is None else controller_states
    per_run = (steps + 1) * (3 * dof + nc + 2 * dof + (3 * dof if tables else 0)) * 8
    size = max(1, min(256, int(CHUNK_BYTES // per_run)))
    if workers:
        size = max(1, min(size, -(-runs // (4 * workers))))
    return min(size, runs)
