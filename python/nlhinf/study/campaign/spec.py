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

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..._files import read_toml
from ...errors import ParameterError
from ...errors import short_repr as _short
from ...models.plant import Plant
from ...sim.implementation import Implementation
from ..scenario import Scenario, ScenarioError, scenario_from_dict
from .controllers import controller_kind
from .disturbances import Disturbance, disturbance_from_toml
from .metrics import metric_names
from .uncertainty import SPEC_KEYS, CampaignError, Knob, Uncertain, finite_number, shown_key, uncertain_from_toml

FORMAT = "nlhinf-campaign/1"
#: At most this many runs: the summary holds every run's row (tens of numbers) in memory at once,
#: about 0.4 GB at this count.
MAX_RUNS = 10**6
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
_INITIAL = (("q", "q0"), ("v", "v0"), ("s", "s0"))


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

    # ------------------------------------------------------------------------------ plan
    def plan(self) -> CampaignPlan:
        """Check everything and design the controller: the resolved, picklable plan the
        workers run. Raises :class:`CampaignError` (or the synthesis' errors) naming the key."""
        return plan_campaign(self)

    def run(self, out, **kwargs):
        """Run the campaign into the folder ``out``; see :func:`nlhinf.study.campaign.run_campaign`."""
        from .runner import run_campaign

        return run_campaign(self, out, **kwargs)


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


# ------------------------------------------------------------------------------------- names


def knob_universe(plant: Plant) -> list[str]:
    """Every name a campaign can make uncertain: the plant's coefficients, then initial.q/v/s[i]."""
    names = list(plant.coefficients())
    names += [f"initial.{k}[{i}]" for k, _ in _INITIAL for i in range(plant.dof)]
    return names


def _matches(key: str, names: list[str]) -> tuple[int, list[str]]:
    """(priority, names) a key selects: exact 3, a vector without index 2, group.* 1, * 0."""
    if key in names:
        return 3, [key]
    if key == "*":
        return 0, [n for n in names if not n.startswith("initial.")]
    if key.endswith(".*"):
        group = key[:-2] + "."
        hit = [n for n in names if n.startswith(group)]
        if hit:
            return 1, hit
    hit = [n for n in names if n.startswith(key + "[")]
    if hit:
        return 2, hit
    return -1, []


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


# ------------------------------------------------------------------------------------- TOML


def _integer(where: str, value, minimum: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise CampaignError(f"{where}: expected an integer, got {type(value).__name__} {_short(value)}")
    if not minimum <= value <= maximum:
        raise CampaignError(f"{where}: must be an integer in [{minimum}, {maximum}], got {_short(value)}")
    return value


def _runs(value) -> int:
    try:
        return _integer("[campaign] runs", value, 1, MAX_RUNS)
    except CampaignError as exc:
        raise CampaignError(f"{exc} (the summary holds every run in memory)") from None


def _metric_name(where: str, value, names: list[str]) -> str:
    if value not in names:
        raise CampaignError(f"{where}: unknown metric {_short(value)}; expected one of {', '.join(names)}")
    return value


def campaign_from_dict(data: dict, name: str = "campaign") -> Campaign:
    """A :class:`Campaign` from the tables of a parsed TOML document (see the module docstring)."""
    if not isinstance(data, dict):
        raise CampaignError(f"campaign: expected tables, got {type(data).__name__}")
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
    try:
        # the campaign's own [controller] runs (parsed below): the scenario's default is not designed
        scenario = scenario_from_dict(
            {t: data[t] for t in _SCENARIO_TABLES if t in data}, name=name, own_controller=False
        )
    except ScenarioError as exc:
        raise CampaignError(str(exc)) from None
    n = scenario.plant.dof
    kwargs: dict = {"scenario": scenario, "name": name}
    camp = data.get("campaign", {})
    if "name" in camp:
        if not isinstance(camp["name"], str):
            raise CampaignError(f"[campaign] name: expected a string, got {_short(camp['name'])}")
        kwargs["name"] = camp["name"]
    if "runs" in camp:
        kwargs["runs"] = _runs(camp["runs"])
    if "seed" in camp:
        kwargs["seed"] = _integer("[campaign] seed", camp["seed"], 0, 2**63 - 1)
    if "chunk_runs" in camp:
        kwargs["chunk_runs"] = _integer("[campaign] chunk_runs", camp["chunk_runs"], 1, 100_000)

    ctrl = dict(data.get("controller", {}))
    kind = controller_kind(ctrl.pop("type", "hinf"))
    for key in ctrl:
        if key not in kind.keys:
            raise CampaignError(
                f"[controller] {shown_key(key)}: unknown key for type = {kind.name!r}; "
                + (f"expected one of type, {', '.join(kind.keys)}" if kind.keys else "expected type only")
            )
    kwargs["controller"] = kind.name
    kwargs["controller_params"] = kind.parse(ctrl, n)

    unc = _flatten(data.get("uncertain", {}))
    kwargs["parameters"] = {key: uncertain_from_toml(value, f"[uncertain] {key}") for key, value in unc.items()}
    kwargs["disturbances"] = tuple(
        disturbance_from_toml(entry, f"[[disturbances]] entry {k + 1}:")
        for k, entry in enumerate(data.get("disturbances", []))
    )
    met = data.get("metrics", {})
    for key in ("settling_band", "settling_tol", "rho"):
        if key in met:
            kwargs[key] = finite_number(met[key], f"[metrics] {key}")
    names = metric_names(n)
    fail = data.get("failure", {})
    kwargs["failure"] = {
        _metric_name(f"[failure] {shown_key(k)}", k, names): finite_number(v, f"[failure] {k}") for k, v in fail.items()
    }
    summ = data.get("summary", {})
    if "worst" in summ:
        kwargs["worst"] = _integer("[summary] worst", summ["worst"], 0, 100)
    if "rank_by" in summ:
        kwargs["rank_by"] = _metric_name("[summary] rank_by", summ["rank_by"], names)
    if "worst_case" in data:
        wc = data["worst_case"]
        opts: dict = {}
        if "metric" in wc:
            opts["metric"] = _metric_name("[worst_case] metric", wc["metric"], names)
        if "population" in wc:
            opts["population"] = _integer("[worst_case] population", wc["population"], 5, 100_000)
        if "generations" in wc:
            opts["generations"] = _integer("[worst_case] generations", wc["generations"], 0, 10_000)
        if "seeded_from" in wc:
            opts["seeded_from"] = _integer("[worst_case] seeded_from", wc["seeded_from"], 0, 100_000)
        if "seed" in wc:
            opts["seed"] = _integer("[worst_case] seed", wc["seed"], 0, 2**32 - 1)
        if "tol" in wc:
            opts["tol"] = finite_number(wc["tol"], "[worst_case] tol")
        kwargs["worst_case"] = WorstCaseOptions(**opts)
    campaign = Campaign(**kwargs)
    check(campaign)
    return campaign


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


# ------------------------------------------------------------------------------------- checks


def controller_of(c: Campaign) -> tuple[str, dict]:
    """(type, params) of a campaign's controller: its own, else its scenario's."""
    s = c.scenario
    if not isinstance(c.controller_params, dict):
        raise TypeError(f"controller_params={c.controller_params!r}: must be a dict of [controller] keys")
    if c.controller is None or (c.controller == s.controller and not c.controller_params):
        return s.controller, dict(s.controller_params)
    if s.controller != "hinf" and s.controller != c.controller:
        raise CampaignError(
            f"scenario controller={s.controller!r}: the campaign names another controller ({c.controller!r}): "
            f"leave Campaign(controller=...) out to use the scenario's, or give the same type"
        )
    return c.controller, dict(c.controller_params)


def check(c: Campaign) -> tuple[list[Knob], dict]:
    """Every rule of a campaign that needs no design: returns its knobs and a description."""
    if not isinstance(c.scenario, Scenario):
        raise TypeError(f"scenario={c.scenario!r}: must be a Scenario (nlhinf.Scenario or a scenario file)")
    s = c.scenario
    name, params = controller_of(c)
    if s.variation != "none":
        raise CampaignError(
            f"scenario variation={s.variation!r}: a campaign varies the plant through [uncertain]; "
            'leave the scenario\'s variation at "none"'
        )
    if any(s.disturbance):
        raise CampaignError(
            "scenario disturbance: a campaign's disturbances are [[disturbances]] classes; "
            "leave the scenario's constant disturbance at 0"
        )
    if s.xi0 is not None:
        raise CampaignError("[initial] xi: a campaign starts each controller at its reset (not supported here)")
    kind = controller_kind(name, "controller")
    for key in params:
        if key not in kind.keys:
            raise CampaignError(f"[controller] {shown_key(key)}: unknown key for type = {kind.name!r}")
    if not isinstance(c.name, str):
        raise CampaignError(f"[campaign] name: expected a string, got {_short(c.name)}")
    _runs(c.runs)
    _integer("[campaign] seed", c.seed, 0, 2**63 - 1)
    if c.chunk_runs is not None:
        _integer("[campaign] chunk_runs", c.chunk_runs, 1, 100_000)
    band = finite_number(c.settling_band, "[metrics] settling_band")
    if not 0 < band < 1:
        raise CampaignError(f"[metrics] settling_band: must be in (0, 1), got {band!r}")
    if finite_number(c.settling_tol, "[metrics] settling_tol") < 0:
        raise CampaignError(f"[metrics] settling_tol: must be >= 0, got {c.settling_tol!r}")
    if c.rho is not None and finite_number(c.rho, "[metrics] rho") <= 0:
        raise CampaignError(f"[metrics] rho: must be > 0, got {c.rho!r}")
    n = s.plant.dof
    names = metric_names(n)
    if not isinstance(c.failure, dict):
        raise TypeError(f"failure={c.failure!r}: must be a dict of metric name -> limit")
    for key, limit in c.failure.items():
        _metric_name(f"[failure] {shown_key(key)}", key, names)
        if finite_number(limit, f"[failure] {key}") < 0:
            raise CampaignError(f"[failure] {key}: a limit must be >= 0, got {limit!r}")
    _integer("[summary] worst", c.worst, 0, 100)
    _metric_name("[summary] rank_by", c.rank_by, names)

    # knobs: plant coefficients and initial conditions
    if not isinstance(c.parameters, dict):
        raise TypeError(f"parameters={c.parameters!r}: must be a dict of name -> Uncertain")
    universe = knob_universe(s.plant)
    chosen: dict[str, tuple[int, str]] = {}
    for key, decl in c.parameters.items():
        where = f"[uncertain] {shown_key(key)}"
        if not isinstance(decl, Uncertain):
            raise TypeError(f"{where}: must be an Uncertain (nlhinf.Uncertain.percent(5), ...), got {_short(decl)}")
        decl.check(where)
        prio, hit = _matches(key, universe) if isinstance(key, str) else (-1, [])
        if prio < 0:
            raise CampaignError(
                f"{where}: unknown name; expected one of {', '.join(universe)} or a pattern "
                "(*, arm.*, friction.*, initial.*, or a vector name without [i])"
            )
        for name in hit:
            if name not in chosen or chosen[name][0] < prio:
                chosen[name] = (prio, key)
    nominal_values = {
        **s.plant.coefficients(),
        **{f"initial.{k}[{i}]": getattr(s, attr)[i] for k, attr in _INITIAL for i in range(n)},
    }
    knobs = []
    for name in universe:
        if name in chosen:
            key = chosen[name][1]
            knob = c.parameters[key].resolve(
                name, nominal_values[name], f"[uncertain] {key} ({name})" if key != name else f"[uncertain] {name}"
            )
            knobs.append(knob)
    for knob in knobs:  # each end of each box, the others nominal, must be a plant the models accept
        key = chosen[knob.name][1]
        where = f"[uncertain] {key}" + (f" ({knob.name})" if key != knob.name else "")
        if knob.name.startswith("initial."):
            q_d = np.asarray(s.q_d)
            for end in (knob.lo, knob.hi):
                j = int(knob.name.split("[")[1][:-1])
                dev = end - q_d[j] if knob.name.startswith("initial.q") else end
                if abs(dev) > s.state_bound:
                    raise CampaignError(f"{where}: {end!r} lies beyond the state bound {s.state_bound:g}")
            continue
        for end in (knob.lo, knob.hi):
            try:
                plant_with(s.plant, {knob.name: end})
            except ParameterError as exc:
                raise CampaignError(
                    f"{where}: the value {end!r} is refused by the model ({exc.name}: {exc.rule})"
                ) from None
    # disturbances
    if not isinstance(c.disturbances, (tuple, list)):
        raise TypeError(f"disturbances={c.disturbances!r}: must be a sequence of disturbance classes")
    labels = []
    for k, d in enumerate(c.disturbances):
        where = f"[[disturbances]] entry {k + 1}:"
        if not isinstance(d, Disturbance):
            raise TypeError(f"{where} must be a disturbance class (ConstantDisturbance, ...), got {_short(d)}")
        d.check(where, n, s.horizon, s.dt)
        label = d.label(k)
        if label in labels:
            raise CampaignError(f"{where} name: {label!r} is used by an earlier entry")
        labels.append(label)
        knobs += d.knobs(k, n)
    # the metrics the options name must exist
    if c.worst_case is not None:
        wc = c.worst_case
        if not isinstance(wc, WorstCaseOptions):
            raise TypeError(f"worst_case={wc!r}: must be a WorstCaseOptions or None")
        metric = wc.metric or c.rank_by
        _metric_name("[worst_case] metric", metric, names)
        if wc.population is not None:
            _integer("[worst_case] population", wc.population, 5, 100_000)
        _integer("[worst_case] generations", wc.generations, 0, 10_000)
        _integer("[worst_case] seeded_from", wc.seeded_from, 0, 100_000)
        if wc.seed is not None:
            _integer("[worst_case] seed", wc.seed, 0, 2**32 - 1)
        if not finite_number(wc.tol, "[worst_case] tol") >= 0:
            raise CampaignError(f"[worst_case] tol: must be >= 0, got {wc.tol!r}")
        if not any(not k.fixed for k in knobs):
            raise CampaignError(
                "[worst_case]: nothing to search; declare [uncertain] parameters or disturbances with a range"
            )
        if metric == "energy_ratio" and not c.disturbances:
            raise CampaignError("[worst_case] metric: energy_ratio is undefined without disturbances (w = 0)")
    describe = {
        "format": FORMAT,
        "plant": {
            "arm": type(s.plant.arm).__name__,
            "friction": type(s.plant.friction).__name__,
            "coefficients": s.plant.coefficients(),
            "torque_limit": None if s.plant.torque_limit is None else list(s.plant.torque_limit),
        },
        "q_d": list(map(float, s.q_d)),
        "q0": list(map(float, s.q0)),
        "v0": list(map(float, s.v0)),
        "s0": list(map(float, s.s0)),
        "simulation": {
            "horizon": s.horizon,
            "dt": s.dt,
            "control_every": s.control_every,
            "state_bound": s.state_bound,
        },
        "design": {"rho": s.rho, "gamma": s.gamma, "eps": s.eps, "v_bar": s.v_bar},
        "controller": {"type": name, **{k: _jsonable(v) for k, v in parsed_controller(c)[1].items()}},
        "runs": c.runs,
        "seed": c.seed,
        "knobs": {k.name: k.describe() for k in knobs},
        "disturbances": [d.to_dict() for d in c.disturbances],
        "metrics": {
            "settling_band": c.settling_band,
            "settling_tol": c.settling_tol,
            "rho": c.rho if c.rho is not None else s.rho,
        },
        "failure": dict(c.failure),
    }
    if not s.implementation.ideal:  # (only then: the digests of campaigns without effects stay)
        describe["implementation"] = s.implementation.to_dict()
    return knobs, describe


def parsed_controller(c: Campaign) -> tuple[str, dict]:
    """(type, parameters) of the campaign's controller (:func:`controller_of`) as the file path
    reads them: checked and with the type's defaults filled (``kind.parse``), from the Python
    API's values too (numbers, sequences)."""
    name, params = controller_of(c)
    kind = controller_kind(name, "controller")
    table = {k: list(v) if isinstance(v, (tuple, np.ndarray)) else v for k, v in params.items()}
    return name, kind.parse(table, c.scenario.plant.dof)


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, tuple):
        return list(v)
    return v


def digest_of(description: dict) -> str:
    text = json.dumps(description, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def plant_with(nominal: Plant, values: dict) -> Plant:
    """The nominal plant with some coefficients (names of :meth:`Plant.coefficients`) set to values."""
    return nominal.with_coefficients(values) if values else nominal


#: Samples one chunk may hold in a worker (bytes): the batch keeps every step of every run.
CHUNK_BYTES = 48e6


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


def plan_campaign(c: Campaign, workers: int | None = None) -> CampaignPlan:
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
        digest=digest_of({**description, "nlhinf": _version()}),
        implementation=s.implementation,
    )


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("nlhinf")
    except PackageNotFoundError:  # a source tree used in place
        return "0+unknown"
