"""A robustness campaign: what varies, how often, what counts as a failure — in Python or TOML.

A campaign file has the nominal tables of a scenario file (``[robot]``, ``[friction]``,
``[design]``, ``[target]``, ``[initial]``, ``[simulation]``, ``[implementation]``: the effects
of every run, each run's noise and jitter drawn with the run's seed; see :mod:`nlhinf.study.scenario`)
and these, every key optional unless said:

    [campaign]      name, runs (int in [1, 1e6], default 1000), seed (int ≥ 0, default 0),
                    chunk_runs (runs per chunk, default: automatic)
    [controller]    type = any controller kind of a scenario file with its keys (default "hinf":
                    designed from [design]; pd_gravity, pid, friction_observer, ...: see
                    nlhinf.control.registry) or "tuned" (family = a tuner family, params = { ... },
                    default: the committed tuned design of that family); more campaign-only
                    types: nlhinf.study.campaign.register_controller
    [uncertain]     name = "±5%" | { pct = 5 } | { range = [lo, hi] } |
                    { dist = "normal", sigma_pct = 2, pct = 5 }  (sigma absolute also)
                    names: arm.m11 ... friction.fc[1] (Plant.coefficients()), initial.q[0],
                    initial.v[0], initial.s[0]; patterns "*" (every coefficient), "arm.*",
                    "friction.*", "friction.fc" (every joint); the most specific wins
    [[disturbances]] kind = "constant" | "step" | "sinusoid" | "noise", channel = "w0"|"w1"|"w2",
                    joints = [0, 1] (default all), amplitude = [lo, hi] (or one number),
                    step: at = [lo, hi] s; sinusoid: frequency = [lo, hi] Hz; noise: band = [lo, hi] Hz;
                    name (column prefix)
    [metrics]       settling_band (0.02 of the step), settling_tol (rad, 0), rho (default [design] rho)
    [failure]       metric = limit: a run fails when it diverges or a metric exceeds its limit
                    (metrics: see nlhinf.study.campaign.metrics; e.g. final_error = 0.01)
    [summary]       worst (runs re-simulated with trajectories, default 3), rank_by (default "iae")
    [worst_case]    metric (to maximise, default rank_by), population, generations (10),
                    seeded_from (campaign worst runs in the first population, 5), seed, tol (0.01)

The file is checked before anything runs or is written: unknown tables or keys, wrong types and
values the models refuse raise :class:`CampaignError` naming ``[table] key``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from ..._files import read_toml
from ...errors import short_repr as _short
from ..scenario import Scenario, ScenarioError, scenario_from_dict
from .controllers import controller_kind
from .disturbances import disturbance_from_toml
from .metrics import metric_names
from .plan import CampaignPlan, WorstCaseOptions
from .planning import plan_campaign
from .rules import check, integer_in, metric_name, run_count
from .uncertainty import SPEC_KEYS, CampaignError, finite_number, shown_key, uncertain_from_toml

if TYPE_CHECKING:
    from .progress import CampaignProgress
    from .runner import CampaignResult

_SCENARIO_TABLES = ("robot", "friction", "design", "target", "initial", "simulation", "implementation")
_TABLES = {
    "campaign": ("name", "runs", "seed", "chunk_runs"),
    "controller": None,  # checked by the controller kind
    "uncertain": None,  # names of knobs
    "disturbances": None,  # an array of tables
    "metrics": ("settling_band", "settling_tol", "rho"),
    "failure": None,  # metric names
    "summary": ("worst", "rank_by"),
    "worst_case": ("metric", "population", "generations", "seeded_from", "seed", "tol"),
}


@dataclass(frozen=True)
class Campaign:
    """A Monte Carlo robustness campaign of one controller over an uncertainty box.

    Parameters
    ----------
    scenario : Scenario
        The nominal plant, target, initial state ([initial]), design weights ([design]) and
        simulation options; its disturbance and variation must be left at none.
    controller : str, optional
        A controller kind of the registry (``"hinf"``: the H∞ design of the scenario's [design]
        values, ``"pd_gravity"``, ``"pid"``, ...) or a campaign type (``"tuned"``,
        :func:`register_controller`). Default: the scenario's controller with its params.
    controller_params : dict
        The [controller] keys of that type (e.g. ``{"kp": 200, "kd": 20}``).
    runs, seed : int
        Number of runs (≥ 1) and the campaign seed (≥ 0): run i's values come from
        :func:`run_seed` (seed, i).
    parameters : dict
        Name or pattern → :class:`Uncertain` (see the module docstring for names).
    disturbances : sequence of Disturbance
        The disturbance classes, summed.
    failure : dict
        Metric name → limit: a run fails when it diverges or a metric exceeds its limit.
    settling_band, settling_tol, rho
        Metric options: the settling band (fraction of the step), an absolute floor of the
        band [rad], and ρ of the energy ratio (default: the scenario's rho).
    chunk_runs : int, optional
        Runs per chunk (and per Parquet file); default: automatic (bounded memory per chunk).
    worst : int
        Worst runs re-simulated with trajectories for the summary; ``rank_by`` orders them.
    worst_case : WorstCaseOptions, optional
        Run the worst-case search after the Monte Carlo when given.
    """

    scenario: Scenario = field(default_factory=Scenario)
    controller: str | None = None
    controller_params: dict = field(default_factory=dict)
    runs: int = 1000
    seed: int = 0
    parameters: dict = field(default_factory=dict)
    disturbances: tuple = ()
    failure: dict = field(default_factory=dict)
    settling_band: float = 0.02
    settling_tol: float = 0.0
    rho: float | None = None
    chunk_runs: int | None = None
    worst: int = 3
    rank_by: str = "iae"
    worst_case: WorstCaseOptions | None = None
    name: str = "campaign"

    def plan(self) -> CampaignPlan:
        """Check everything and design the controller: the resolved, picklable plan the
        workers run. Raises :class:`CampaignError` (or the synthesis' errors) naming the key."""
        return plan_campaign(self)

    def run(self, out, **kwargs) -> CampaignResult:
        """Run the campaign into the folder ``out``; see :func:`run_campaign`."""
        return run_campaign(self, out, **kwargs)


def run_campaign(
    campaign: Campaign,
    out,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    chunk_runs: int | None = None,
    worst_case: bool = True,
    progress: CampaignProgress | bool | None = None,
    source_text: str | None = None,
    client=None,
    on_chunk=None,
    summarize: bool = True,
    connect_timeout: float = 30.0,
) -> CampaignResult:
    """Run (or, with ``resume``, finish) a campaign into the folder ``out``: its plan made
    here, then run by :func:`.runner.run_plan` (the cluster, the chunks, the summary).

    Parameters
    ----------
    campaign : Campaign
        What to run (:func:`load_campaign` reads one from TOML).
    out : path
        Output folder: new or empty, or (``resume=True``) the folder of the same campaign.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:8786``); default: an embedded
        LocalCluster with ``workers`` single-threaded worker processes (default: one per core).
    workers : int, optional
        Workers of the embedded cluster, or the workers to wait for on the existing one.
    resume : bool
        Finish an interrupted campaign: only missing chunks are computed.
    chunk_runs : int, optional
        Runs per chunk (overrides the campaign's; a resumed campaign keeps its own).
    worst_case : bool
        Run the worst-case search when the campaign has ``worst_case`` options.
    progress : CampaignProgress, bool or None
        A progress line (None: on a terminal only; False: none).
    source_text : str, optional
        The campaign file's text, kept as ``out/campaign.toml``.
    client : dask.distributed.Client, optional
        Use this client (and its cluster) instead of making one.
    on_chunk : callable, optional
        ``on_chunk(index, path)`` after each chunk file is written (for tests and dashboards).
    connect_timeout : float
        Seconds to wait for an existing scheduler and its workers.
    summarize : bool
        Write the summary (summary.md/.json, figures) at the end; ``result.summary`` is None
        without it.

    Raises
    ------
    CampaignError
        A bad campaign or folder (nothing is written); ParameterError/TypeError for bad arguments.
    CampaignRunError
        The cluster failed; the chunks already written stay and ``resume`` finishes them.
    """
    from .runner import checked_cluster_arguments, expected_workers, run_plan  # dask's side, loaded when run

    if not isinstance(campaign, Campaign):
        raise TypeError(f"campaign={campaign!r}: must be a Campaign (nlhinf.load_campaign or nlhinf.Campaign)")
    workers, chunk_runs = checked_cluster_arguments(scheduler, workers, chunk_runs)
    if chunk_runs is not None:
        campaign = replace(campaign, chunk_runs=chunk_runs)
    plan = plan_campaign(campaign, workers=expected_workers(scheduler, workers, client))
    return run_plan(
        plan,
        out,
        chunk_runs_given=campaign.chunk_runs is not None,
        scheduler=scheduler,
        workers=workers,
        resume=resume,
        worst_case=worst_case,
        progress=progress,
        source_text=source_text,
        client=client,
        on_chunk=on_chunk,
        summarize=summarize,
        connect_timeout=connect_timeout,
    )


# ------------------------------------------------------------------------------------- TOML


def load_campaign(path) -> Campaign:
    """Read and check a campaign TOML file (nothing is designed or run: see :meth:`Campaign.plan`).

    Raises
    ------
    CampaignError
        The file cannot be read, is not valid TOML, or a key is unknown, of the wrong type or
        out of range (the message names ``[table] key``).
    """
    p = Path(path)
    return campaign_from_dict(read_toml(p, "campaign file", CampaignError), name=p.stem)


def campaign_from_dict(data: dict, name: str = "campaign") -> Campaign:
    """A :class:`Campaign` from the tables of a parsed TOML document (see the module docstring)."""
    if not isinstance(data, dict):
        raise CampaignError(f"campaign: expected tables, got {type(data).__name__}")
    _check_tables(data)
    try:
        # the campaign's own [controller] runs (parsed below): the scenario's default is not designed
        scenario = scenario_from_dict(
            {t: data[t] for t in _SCENARIO_TABLES if t in data}, name=name, own_controller=False
        )
    except ScenarioError as exc:
        raise CampaignError(str(exc)) from None
    n = scenario.plant.dof
    names = metric_names(n)
    kwargs: dict = {"scenario": scenario, "name": name}
    kwargs.update(_campaign_table(data.get("campaign", {})))
    kwargs.update(_controller_table(data.get("controller", {}), n))
    kwargs["parameters"] = _uncertain_table(data.get("uncertain", {}))
    kwargs["disturbances"] = tuple(
        disturbance_from_toml(entry, f"[[disturbances]] entry {k + 1}:")
        for k, entry in enumerate(data.get("disturbances", []))
    )
    met = data.get("metrics", {})
    for key in ("settling_band", "settling_tol", "rho"):
        if key in met:
            kwargs[key] = finite_number(met[key], f"[metrics] {key}")
    kwargs["failure"] = {
        metric_name(f"[failure] {shown_key(k)}", k, names): finite_number(v, f"[failure] {k}")
        for k, v in data.get("failure", {}).items()
    }
    kwargs.update(_summary_table(data.get("summary", {}), names))
    if "worst_case" in data:
        kwargs["worst_case"] = _worst_case_table(data["worst_case"], names)
    campaign = Campaign(**kwargs)
    check(campaign)
    return campaign


def _check_tables(data: dict) -> None:
    """Every table is a campaign's or a scenario's, of the right shape, with known keys (the
    tables whose keys are names — [controller], [uncertain], [failure] — are read later)."""
    for table, content in data.items():
        if table in ("disturbance", "variation"):
            hint = (
                'declare disturbance classes as [[disturbances]] entries (kind = "constant", ...)'
                if table == "disturbance"
                else "declare the varied coefficients in [uncertain]"
            )
            raise CampaignError(f"[{table}]: not a campaign table; {hint}")
        if table not in _TABLES and table not in _SCENARIO_TABLES:
            known = ", ".join(list(_TABLES) + list(_SCENARIO_TABLES))
            raise CampaignError(f"[{shown_key(table)}]: unknown table; expected one of {known}")
        if table == "disturbances":
            if not isinstance(content, list):
                raise CampaignError("[disturbances]: expected an array of tables [[disturbances]]")
            continue
        if not isinstance(content, dict):
            raise CampaignError(f"{table}: expected a table [{table}], got {type(content).__name__}")
        allowed = _TABLES.get(table)
        if allowed is not None:
            for key in content:
                if key not in allowed:
                    raise CampaignError(
                        f"[{table}] {shown_key(key)}: unknown key; expected one of {', '.join(allowed)}"
                    )


def _campaign_table(camp: dict) -> dict:
    """The Campaign arguments of [campaign]: name, runs, seed, chunk_runs."""
    out: dict = {}
    if "name" in camp:
        if not isinstance(camp["name"], str):
            raise CampaignError(f"[campaign] name: expected a string, got {_short(camp['name'])}")
        out["name"] = camp["name"]
    if "runs" in camp:
        out["runs"] = run_count(camp["runs"])
    if "seed" in camp:
        out["seed"] = integer_in("[campaign] seed", camp["seed"], 0, 2**63 - 1)
    if "chunk_runs" in camp:
        out["chunk_runs"] = integer_in("[campaign] chunk_runs", camp["chunk_runs"], 1, 100_000)
    return out


def _controller_table(table: dict, n: int) -> dict:
    """controller and controller_params of [controller]: type (default "hinf") and its keys."""
    ctrl = dict(table)
    kind = controller_kind(ctrl.pop("type", "hinf"))
    for key in ctrl:
        if key not in kind.keys:
            raise CampaignError(
                f"[controller] {shown_key(key)}: unknown key for type = {kind.name!r}; "
                + (f"expected one of type, {', '.join(kind.keys)}" if kind.keys else "expected type only")
            )
    return {"controller": kind.name, "controller_params": kind.parse(ctrl, n)}


def _uncertain_table(table: dict) -> dict:
    """Name or pattern → Uncertain, from [uncertain] (dotted keys flattened)."""
    return {key: uncertain_from_toml(value, f"[uncertain] {key}") for key, value in _flatten(table).items()}


def _flatten(table: dict, prefix: str = "") -> dict:
    """A TOML [uncertain] table with dotted keys (arm.m11 = ...) flattened to names."""
    out: dict = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value and not any(k in SPEC_KEYS for k in value):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def _summary_table(summ: dict, names: list[str]) -> dict:
    """worst and rank_by of [summary]."""
    out: dict = {}
    if "worst" in summ:
        out["worst"] = integer_in("[summary] worst", summ["worst"], 0, 100)
    if "rank_by" in summ:
        out["rank_by"] = metric_name("[summary] rank_by", summ["rank_by"], names)
    return out


def _worst_case_table(wc: dict, names: list[str]) -> WorstCaseOptions:
    """The WorstCaseOptions of [worst_case]."""
    opts: dict = {}
    if "metric" in wc:
        opts["metric"] = metric_name("[worst_case] metric", wc["metric"], names)
    for key, low, high in (("population", 5, 100_000), ("generations", 0, 10_000), ("seeded_from", 0, 100_000)):
        if key in wc:
            opts[key] = integer_in(f"[worst_case] {key}", wc[key], low, high)
    if "seed" in wc:
        opts["seed"] = integer_in("[worst_case] seed", wc["seed"], 0, 2**32 - 1)
    if "tol" in wc:
        opts["tol"] = finite_number(wc["tol"], "[worst_case] tol")
    return WorstCaseOptions(**opts)
