"""The rules of a campaign that need no design: checked for a :class:`Campaign` from Python or
from its file (:mod:`.spec` reads the file with the same rules), before anything is designed,
run or written. :func:`check` returns the campaign's knobs and its description (what its
digest is made of).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ...errors import ParameterError
from ...errors import short_repr as _short
from ...models.plant import Plant
from ..scenario import Scenario
from .controllers import controller_kind
from .disturbances import Disturbance
from .engine import plant_with
from .metrics import metric_names
from .plan import FORMAT, WorstCaseOptions
from .uncertainty import CampaignError, Knob, Uncertain, finite_number, shown_key

if TYPE_CHECKING:
    from .spec import Campaign

#: At most this many runs: the summary holds every run's row (tens of numbers) in memory at once,
#: about 0.4 GB at this count.
MAX_RUNS = 10**6
#: The initial conditions a campaign can vary: knob name initial.<key>[i] and the scenario's field.
INITIAL = (("q", "q0"), ("v", "v0"), ("s", "s0"))


# ------------------------------------------------------------------------------ values


def integer_in(where: str, value, minimum: int, maximum: int) -> int:
    """An integer in [minimum, maximum], or a CampaignError naming ``where``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise CampaignError(f"{where}: expected an integer, got {type(value).__name__} {_short(value)}")
    if not minimum <= value <= maximum:
        raise CampaignError(f"{where}: must be an integer in [{minimum}, {maximum}], got {_short(value)}")
    return value


def run_count(value) -> int:
    """``[campaign] runs``: an integer in [1, MAX_RUNS]."""
    try:
        return integer_in("[campaign] runs", value, 1, MAX_RUNS)
    except CampaignError as exc:
        raise CampaignError(f"{exc} (the summary holds every run in memory)") from None


def metric_name(where: str, value, names: list[str]) -> str:
    """One of the metric names ``names``, or a CampaignError naming ``where``."""
    if value not in names:
        raise CampaignError(f"{where}: unknown metric {_short(value)}; expected one of {', '.join(names)}")
    return value


# ------------------------------------------------------------------------------ knob names


def knob_universe(plant: Plant) -> list[str]:
    """Every name a campaign can make uncertain: the plant's coefficients, then initial.q/v/s[i]."""
    names = list(plant.coefficients())
    names += [f"initial.{k}[{i}]" for k, _ in INITIAL for i in range(plant.dof)]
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


# ------------------------------------------------------------------------------ the checks


def check(c: Campaign) -> tuple[list[Knob], dict]:
    """Every rule of a campaign that needs no design: returns its knobs and a description."""
    name = _check_scenario_and_controller(c)
    names = _check_options(c)
    chosen = _chosen_declarations(c)
    knobs = _plant_and_initial_knobs(c, chosen)
    _check_box_ends(c, knobs, chosen)
    knobs += _disturbance_knobs(c)
    if c.worst_case is not None:
        _check_worst_case(c, knobs, names)
    return knobs, describe(c, name, knobs)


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


def parsed_controller(c: Campaign) -> tuple[str, dict]:
    """(type, parameters) of the campaign's controller (:func:`controller_of`) as the file path
    reads them: checked and with the type's defaults filled (``kind.parse``), from the Python
    API's values too (numbers, sequences)."""
    name, params = controller_of(c)
    kind = controller_kind(name, "controller")
    table = {k: list(v) if isinstance(v, (tuple, np.ndarray)) else v for k, v in params.items()}
    return name, kind.parse(table, c.scenario.plant.dof)


def _check_scenario_and_controller(c: Campaign) -> str:
    """The scenario leaves variation and disturbance to the campaign; the controller's keys are
    its type's. Returns the controller's type."""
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
    return name


def _check_options(c: Campaign) -> list[str]:
    """[campaign], [metrics], [failure] and [summary]; returns the metric names of the arm."""
    if not isinstance(c.name, str):
        raise CampaignError(f"[campaign] name: expected a string, got {_short(c.name)}")
    run_count(c.runs)
    integer_in("[campaign] seed", c.seed, 0, 2**63 - 1)
    if c.chunk_runs is not None:
        integer_in("[campaign] chunk_runs", c.chunk_runs, 1, 100_000)
    band = finite_number(c.settling_band, "[metrics] settling_band")
    if not 0 < band < 1:
        raise CampaignError(f"[metrics] settling_band: must be in (0, 1), got {band!r}")
    if finite_number(c.settling_tol, "[metrics] settling_tol") < 0:
        raise CampaignError(f"[metrics] settling_tol: must be >= 0, got {c.settling_tol!r}")
    if c.rho is not None and finite_number(c.rho, "[metrics] rho") <= 0:
        raise CampaignError(f"[metrics] rho: must be > 0, got {c.rho!r}")
    names = metric_names(c.scenario.plant.dof)
    if not isinstance(c.failure, dict):
        raise TypeError(f"failure={c.failure!r}: must be a dict of metric name -> limit")
    for key, limit in c.failure.items():
        metric_name(f"[failure] {shown_key(key)}", key, names)
        if finite_number(limit, f"[failure] {key}") < 0:
            raise CampaignError(f"[failure] {key}: a limit must be >= 0, got {limit!r}")
    integer_in("[summary] worst", c.worst, 0, 100)
    metric_name("[summary] rank_by", c.rank_by, names)
    return names


def _chosen_declarations(c: Campaign) -> dict[str, tuple[int, str]]:
    """Knob name → (priority, key) of the most specific [uncertain] key that names it."""
    if not isinstance(c.parameters, dict):
        raise TypeError(f"parameters={c.parameters!r}: must be a dict of name -> Uncertain")
    universe = knob_universe(c.scenario.plant)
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
    return chosen


def _plant_and_initial_knobs(c: Campaign, chosen: dict[str, tuple[int, str]]) -> list[Knob]:
    """The knobs of the plant's coefficients and the initial conditions, in the run's draw order."""
    s = c.scenario
    n = s.plant.dof
    nominal_values = {
        **s.plant.coefficients(),
        **{f"initial.{k}[{i}]": getattr(s, attr)[i] for k, attr in INITIAL for i in range(n)},
    }
    knobs = []
    for name in knob_universe(s.plant):
        if name in chosen:
            key = chosen[name][1]
            knob = c.parameters[key].resolve(
                name, nominal_values[name], f"[uncertain] {key} ({name})" if key != name else f"[uncertain] {name}"
            )
            knobs.append(knob)
    return knobs


def _check_box_ends(c: Campaign, knobs: list[Knob], chosen: dict[str, tuple[int, str]]) -> None:
    """Each end of each box, the others nominal, must be a plant the models accept (an initial
    position or velocity: within the state bound)."""
    s = c.scenario
    for knob in knobs:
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


def _disturbance_knobs(c: Campaign) -> list[Knob]:
    """The knobs of the disturbance classes (entry by entry), each class checked; labels unique."""
    s = c.scenario
    n = s.plant.dof
    if not isinstance(c.disturbances, (tuple, list)):
        raise TypeError(f"disturbances={c.disturbances!r}: must be a sequence of disturbance classes")
    labels = []
    knobs = []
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
    return knobs


def _check_worst_case(c: Campaign, knobs: list[Knob], names: list[str]) -> None:
    """The [worst_case] options, and a box to search."""
    wc = c.worst_case
    if not isinstance(wc, WorstCaseOptions):
        raise TypeError(f"worst_case={wc!r}: must be a WorstCaseOptions or None")
    metric = wc.metric or c.rank_by
    metric_name("[worst_case] metric", metric, names)
    if wc.population is not None:
        integer_in("[worst_case] population", wc.population, 5, 100_000)
    integer_in("[worst_case] generations", wc.generations, 0, 10_000)
    integer_in("[worst_case] seeded_from", wc.seeded_from, 0, 100_000)
    if wc.seed is not None:
        integer_in("[worst_case] seed", wc.seed, 0, 2**32 - 1)
    if not finite_number(wc.tol, "[worst_case] tol") >= 0:
        raise CampaignError(f"[worst_case] tol: must be >= 0, got {wc.tol!r}")
    if not any(not k.fixed for k in knobs):
        raise CampaignError(
            "[worst_case]: nothing to search; declare [uncertain] parameters or disturbances with a range"
        )
    if metric == "energy_ratio" and not c.disturbances:
        raise CampaignError("[worst_case] metric: energy_ratio is undefined without disturbances (w = 0)")


# ------------------------------------------------------------------------------ description


def describe(c: Campaign, controller: str, knobs: list[Knob]) -> dict:
    """What determines the chunks' content (its digest identifies the campaign in its folder):
    the plant, the start, the simulation, the design, the controller, the runs and their knobs,
    the disturbances, the metrics' options and the failure limits."""
    s = c.scenario
    description = {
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
        "controller": {"type": controller, **{k: _jsonable(v) for k, v in parsed_controller(c)[1].items()}},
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
        description["implementation"] = s.implementation.to_dict()
    return description


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, tuple):
        return list(v)
    return v
