"""Simulation scenarios: the paper's two cases built in, others read from TOML files.

A scenario file has these tables, every key optional (the paper's case 1 fills the gaps):

    [robot]        m11, m12, m22, b, g1, g2          arm coefficients (floats)
    [friction]     fv, sigma1, fc                    per-joint lists of 2 floats
    [design]       rho, gamma, eps, v_bar            the synthesis weights
    [target]       q_d                               [rad], list of 2 floats
    [initial]      q, v, Fd, xi                      lists (2, 2, 2, 6)
    [disturbance]  w0, w1, w2                        constant per-joint lists of 2 floats
    [variation]    kind ("none", "+5%", "-5%", "random"), seed (int), fraction (float in [0, 1))
    [simulation]   horizon, dt (s, > 0), control_every (int ≥ 1), state_bound (> 0)

Any unknown table or key, wrong type or out-of-range value raises :class:`ScenarioError`
naming the key, before anything runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from .errors import ParameterError
from .params import PAPER_Q_DESIRED, ArmParams, FrictionParams, PlantParams
from .simulation import MAX_STEPS

try:  # Python ≥ 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib


class ScenarioError(ValueError):
    """A scenario file is malformed: the message names the key and what was expected."""


@dataclass(frozen=True)
class Scenario:
    """Everything one closed-loop run needs (formulation §8)."""

    name: str = "paper case 1"
    plant: PlantParams = field(default_factory=PlantParams)
    rho: float = 1.45
    gamma: float = 350.0
    eps: float = 0.8
    v_bar: float = 0.05
    q_d: tuple = PAPER_Q_DESIRED
    q0: tuple = (0.0, 0.0)
    v0: tuple = (0.0, 0.0)
    Fd0: tuple = (0.0, 0.0)
    xi0: tuple = (0.0,) * 6
    disturbance: tuple = (0.0,) * 6   # (w0, w1, w2), constant
    variation: str = "none"           # applied to the true plant only; the controller stays nominal
    seed: int = 0
    fraction: float = 0.05
    horizon: float = 20.0
    dt: float = 1e-3
    control_every: int = 1
    state_bound: float = 1e6

    def true_plant(self) -> PlantParams:
        """The simulated plant: the nominal one with the scenario's parameter variation."""
        if self.variation == "none":
            return self.plant
        return self.plant.varied(self.variation, seed=self.seed, fraction=self.fraction)


def paper_case(number: int) -> Scenario:
    """The paper's case 1 (no disturbance, nominal) or case 2 (w = 0.1 and +5 % variation)."""
    if number == 1:
        return Scenario()
    if number == 2:
        return Scenario(name="paper case 2", disturbance=(0.1,) * 6, variation="+5%")
    raise ParameterError("number", number, "the paper has cases 1 and 2")


# ------------------------------------------------------------------------------ TOML reading

_FLOAT, _INT, _STR = "a number", "an integer", "a string"


def _number(table: str, key: str, value, *, positive=False, nonnegative=False, below=None) -> float:
    where = f"[{table}] {key}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: expected {_FLOAT}, got {type(value).__name__} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ScenarioError(f"{where}: must be finite, got {value!r}")
    if positive and value <= 0:
        raise ScenarioError(f"{where}: must be > 0, got {value!r}")
    if nonnegative and value < 0:
        raise ScenarioError(f"{where}: must be >= 0, got {value!r}")
    if below is not None and value >= below:
        raise ScenarioError(f"{where}: must be < {below}, got {value!r}")
    return value


def _integer(table: str, key: str, value, *, minimum=None) -> int:
    where = f"[{table}] {key}"
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f"{where}: expected {_INT}, got {type(value).__name__} {value!r}")
    if minimum is not None and value < minimum:
        raise ScenarioError(f"{where}: must be >= {minimum}, got {value!r}")
    return value


def _numbers(table: str, key: str, value, size: int, **rule) -> tuple:
    where = f"[{table}] {key}"
    if not isinstance(value, list) or len(value) != size:
        raise ScenarioError(f"{where}: expected a list of {size} numbers, got {value!r}")
    return tuple(_number(table, f"{key}[{i}]", v, **rule) for i, v in enumerate(value))


_SCHEMA = {
    "robot": {f.name: "float" for f in fields(ArmParams)},
    "friction": {"fv": "vec2>=0", "sigma1": "vec2>0", "fc": "vec2>0"},
    "design": {"rho": "float>0", "gamma": "float>0", "eps": "float>=0", "v_bar": "float>=0"},
    "target": {"q_d": "vec2"},
    "initial": {"q": "vec2", "v": "vec2", "Fd": "vec2", "xi": "vec6"},
    "disturbance": {"w0": "vec2", "w1": "vec2", "w2": "vec2"},
    "variation": {"kind": "kind", "seed": "int>=0", "fraction": "fraction"},
    "simulation": {"horizon": "float>0", "dt": "float>0", "control_every": "int>=1", "state_bound": "float>0"},
}
_KINDS = ("none", "+5%", "-5%", "random")


def _read(table: str, key: str, value, rule: str):
    if rule == "float":
        return _number(table, key, value)
    if rule.startswith("float"):
        return _number(table, key, value, positive=rule == "float>0", nonnegative=rule == "float>=0")
    if rule.startswith("vec"):
        size = int(rule[3])
        return _numbers(table, key, value, size, positive=rule.endswith(">0"), nonnegative=rule.endswith(">=0"))
    if rule.startswith("int"):
        return _integer(table, key, value, minimum=int(rule.split(">=")[1]))
    if rule == "fraction":
        return _number(table, key, value, nonnegative=True, below=1.0)
    if rule == "kind":
        if value not in _KINDS:
            raise ScenarioError(f"[{table}] {key}: expected one of {', '.join(map(repr, _KINDS))}, got {value!r}")
        return value
    raise AssertionError(rule)


def scenario_from_dict(data: dict, name: str = "scenario") -> Scenario:
    """A Scenario from the tables of a parsed TOML document (see the module docstring)."""
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario: expected tables, got {type(data).__name__}")
    values: dict[str, dict] = {}
    for table, content in data.items():
        if table not in _SCHEMA:
            raise ScenarioError(f"[{table}]: unknown table; expected one of {', '.join(_SCHEMA)}")
        if not isinstance(content, dict):
            raise ScenarioError(f"{table}: expected a table [{table}], got {type(content).__name__}")
        values[table] = {}
        for key, value in content.items():
            if key not in _SCHEMA[table]:
                raise ScenarioError(f"[{table}] {key}: unknown key; expected one of {', '.join(_SCHEMA[table])}")
            values[table][key] = _read(table, key, value, _SCHEMA[table][key])

    base = Scenario(name=name)
    try:
        arm = replace(ArmParams(), **values.get("robot", {}))
        fr = values.get("friction", {})
        friction = FrictionParams(**{k: fr.get(k, getattr(FrictionParams(), k)) for k in ("fv", "sigma1", "fc")})
        plant = PlantParams(arm, friction)
    except ParameterError as exc:
        raise ScenarioError(f"[robot]/[friction]: {exc}") from None
    design, target, init = values.get("design", {}), values.get("target", {}), values.get("initial", {})
    dist, var, sim = values.get("disturbance", {}), values.get("variation", {}), values.get("simulation", {})
    scenario = replace(
        base, plant=plant, **design,
        q_d=target.get("q_d", base.q_d),
        q0=init.get("q", base.q0), v0=init.get("v", base.v0), Fd0=init.get("Fd", base.Fd0),
        xi0=init.get("xi", base.xi0),
        disturbance=tuple(dist.get("w0", (0.0, 0.0))) + tuple(dist.get("w1", (0.0, 0.0))) + tuple(dist.get("w2", (0.0, 0.0))),
        variation=var.get("kind", base.variation), seed=var.get("seed", base.seed),
        fraction=var.get("fraction", base.fraction), **sim)
    steps = scenario.horizon / scenario.dt
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
        raise ScenarioError(f"[simulation] horizon: must be a whole multiple of dt={scenario.dt:g}, got {scenario.horizon!r}")
    if round(steps) > MAX_STEPS:
        raise ScenarioError(f"[simulation] horizon: horizon/dt = {round(steps)} steps is more than {MAX_STEPS:.0e}")
    return scenario


def load_scenario(path) -> Scenario:
    """Read and validate a scenario TOML file.

    Raises
    ------
    ScenarioError
        The file is not valid TOML, or a key is unknown, of the wrong type or out of range.
    """
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot be read ({exc.strerror})") from None
    return scenario_from_dict(data, name=str(path))


def scenario_to_toml(s: Scenario) -> str:
    """The scenario as a TOML document that :func:`load_scenario` reads back."""
    def vec(v):
        return "[" + ", ".join(repr(float(x)) for x in v) + "]"
    arm = s.plant.arm
    lines = ["[robot]"] + [f"{f.name} = {getattr(arm, f.name)!r}" for f in fields(arm)]
    lines += ["", "[friction]", f"fv = {vec(s.plant.friction.fv)}", f"sigma1 = {vec(s.plant.friction.sigma1)}",
              f"fc = {vec(s.plant.friction.fc)}"]
    lines += ["", "[design]", f"rho = {s.rho!r}", f"gamma = {s.gamma!r}", f"eps = {s.eps!r}", f"v_bar = {s.v_bar!r}"]
    lines += ["", "[target]", f"q_d = {vec(s.q_d)}"]
    lines += ["", "[initial]", f"q = {vec(s.q0)}", f"v = {vec(s.v0)}", f"Fd = {vec(s.Fd0)}", f"xi = {vec(s.xi0)}"]
    w = s.disturbance
    lines += ["", "[disturbance]", f"w0 = {vec(w[0:2])}", f"w1 = {vec(w[2:4])}", f"w2 = {vec(w[4:6])}"]
    lines += ["", "[variation]", f'kind = "{s.variation}"', f"seed = {s.seed}", f"fraction = {s.fraction!r}"]
    lines += ["", "[simulation]", f"horizon = {s.horizon!r}", f"dt = {s.dt!r}", f"control_every = {s.control_every}",
              f"state_bound = {s.state_bound!r}"]
    return "\n".join(lines) + "\n"
