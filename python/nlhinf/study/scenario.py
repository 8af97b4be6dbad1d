"""Simulation scenarios: the paper's two cases built in, others read from TOML files.

A scenario file has these tables, every key optional (the paper's case 1 fills the gaps); n is
the arm's joint count (2 for the built-in arm):

    [robot]        m11, m12, m22, b, g1, g2          arm coefficients (floats)
                   torque_limit                      a float or n floats [N m] (|τ_i| ≤ limit)
    [friction]     model = "dahl" (default) or "lugre"
                   dahl:  fv, sigma1, fc             lists of n floats
                   lugre: sigma0, sigma1, sigma2, fc, fs, vs
    [controller]   type = any registered controller kind (nlhinf.control.registry; default "hinf"),
                   with that kind's keys:
                   hinf: initial_estimate = "zero" (default, the paper's ξ(0) = 0) or "measurement"
                   (ê(0) = y(0) − q_d); friction_compensation = true/false (default false: add the
                   observer's F(v̂, ŝ) to τ); anti_windup = true/false (default true: conditional
                   integration while clipped); designed from [design]
                   pd_gravity: kp, kd (floats or n floats), tf (float or n floats, default 0.01)
                   pid: kp, ki, kd, tf, tt (0.1 s), anti_windup ("back_calculation",
                   "conditional", "none"), gravity ("measured", "target", "none")
                   friction_observer: kp, kd, tf, ko (0)
                   hinf_paper: rho, eps, v_bar, gamma_ratio; hinf_weighted: u, e, v, i, noise,
                   friction (torque, gamma_factor)
                   all but hinf_paper: torque_limit = a float or n floats [N m] (> 0, inf: none)
                   the controller clips to (default: [robot] torque_limit)
    [design]       rho, gamma, eps, v_bar            the H∞ synthesis (ρ of z = [u; ρ e], γ, ε, v̄)
                   gamma_factor                      instead of gamma: γ = gamma_factor·γ* (≥ 1.001;
                                                     γ-iteration first)
    [design.weights]  u, e, v, i, noise, torque, friction (floats or n floats), delta (float):
                   the weighted design (formulation §10, nlhinf.Weights: W_u, W_e, W_v, W_i on z;
                   W_n, W_d, W_f on w; δ); keys left out take Weights' defaults (the paper's), e
                   left out is ρ. With weights and neither gamma nor gamma_factor, γ = 2γ*; the
                   design is refused when its regulator is too fast for RK4 at the controller
                   period dt·control_every (as nlhinf.weighted_design). Also written inline:
                   weights = {u = 0.005, e = 70.0, ...}
    [target]       q_d                               [rad], n floats
    [initial]      q, v, s (friction state; Fd is accepted for Dahl), xi (the controller state)
    [disturbance]  w0, w1, w2                        constant, n floats each
    [variation]    kind ("none", "+5%", "-5%", "random"), seed (int ≥ 0), fraction (float in [0, 1))
    [simulation]   horizon, dt (s, > 0), control_every (int ≥ 1), state_bound (> 0)
    [move]         a point-to-point move from [initial] q to [target] q_d instead of a step:
                   duration, velocity_fraction, torque_fraction (nlhinf.study.move_table); the
                   controller tracks it (nlhinf.Tracking)
    [true_friction]  URDF arms: the simulated plant's friction when it is not the model's
                   ([friction], which every design uses), same keys as [friction]
    [implementation]  delay (controller samples, 0–64), counts_per_rev (0: none, or 2–2^48),
                   noise_rms [rad] (0–π), jitter (fraction of the period, [0, 0.5)), seed: the
                   implementation effects of the loop (nlhinf.sim.implementation; default none)

A URDF arm replaces the coefficients by ``[robot] urdf = "arm.urdf"`` (with ``joints``,
``locked``, ``gravity``): see :mod:`nlhinf.study.urdf_scenario` for its keys, per-joint friction
tables ``[friction.<joint>]`` and per-joint values by joint name.

The file is checked before anything runs: unknown tables or keys, wrong types, and values the
models refuse raise :class:`ScenarioError` naming ``[table] key``. The value rules are the
models' own (the C++ core's checks); this module only reads types and routes the messages.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from .._files import MAX_FILE_BYTES as FILE_LIMIT
from .._files import read_toml
from ..control.base import Controller
from ..control.registry import get_kind, read_params, to_toml_lines
from ..control.tracking import Move, tracking
from ..design.hinf import checked_gamma
from ..design.problem import Problem
from ..design.problem_data import checked_rho
from ..design.weights import FIELDS as WEIGHT_FIELDS
from ..design.weights import Weights
from ..errors import ParameterError, RegulatorTooFastError, SynthesisError
from ..errors import ScenarioError as ScenarioError  # re-exported: its home before errors.py
from ..errors import short_repr as _short
from ..models.arm import TwoLinkArm
from ..models.friction import FrictionModel, friction_models
from ..models.plant import PAPER_Q_DESIRED, Plant
from ..models.urdf import UrdfArm
from ..sim.disturbance import steps_for
from ..sim.implementation import KEYS as IMPLEMENTATION_KEYS
from ..sim.implementation import Implementation
from . import move_table, urdf_scenario
from .move_table import MoveSpec, resolved
from .tables import number as _number
from .tables import where as _where

#: A scenario file larger than this is refused while it is read.
MAX_FILE_BYTES = FILE_LIMIT


@dataclass(frozen=True)
class Scenario:
    """Everything one closed-loop run needs (formulation §8)."""

    name: str = "paper case 1"
    plant: Plant = field(default_factory=Plant)
    controller: str = "hinf"  # a registered controller kind; "hinf": designed from rho, gamma, eps, v_bar
    controller_params: dict = field(default_factory=dict)  # its [controller] keys (defaults filled)
    rho: float = 1.45
    gamma: float = 350.0
    eps: float = 0.8
    v_bar: float = 0.05
    weights: Weights | None = None  # the weighted design's weights (None: the paper's, W_e = ρ)
    gamma_factor: float | None = None  # γ = gamma_factor·γ* instead of gamma
    q_d: tuple = PAPER_Q_DESIRED
    q0: tuple = (0.0, 0.0)
    v0: tuple = (0.0, 0.0)
    s0: tuple = (0.0, 0.0)
    xi0: tuple | None = None  # controller state at t = 0 (None: its reset)
    disturbance: tuple = (0.0,) * 6  # (w0, w1, w2), constant
    variation: str = "none"  # applied to the true plant only; the controller stays nominal
    seed: int = 0
    fraction: float = 0.05
    horizon: float = 20.0
    dt: float = 1e-3
    control_every: int = 1
    state_bound: float = 1e6
    move: MoveSpec | None = None  # [move]: track a point-to-point move from q0 (None: a step)
    true_friction: FrictionModel | None = None  # [true_friction]: the simulated plant's (None: the model's)
    implementation: Implementation = field(default_factory=Implementation)  # delay, quantization, noise, jitter

    def __post_init__(self):
        # every key of the kind present (defaults filled), so equal scenarios compare equal
        object.__setattr__(self, "controller_params", get_kind(self.controller).full(self.controller_params))

    def param(self, key: str):
        """The controller's value of a [controller] key (None if its kind has no such key)."""
        return self.controller_params.get(key)

    # the options of the built-in kinds, readable as before the registry
    initial_estimate = property(lambda self: self.param("initial_estimate"))
    friction_compensation = property(lambda self: self.param("friction_compensation"))
    anti_windup = property(lambda self: self.param("anti_windup"))
    torque_limit = property(lambda self: self.param("torque_limit"))
    kp = property(lambda self: self.param("kp"))
    kd = property(lambda self: self.param("kd"))
    tf = property(lambda self: self.param("tf"))

    def problem(self) -> Problem:
        """The H∞ problem of the [design] table on the nominal plant (with its weights, if any;
        W_e = ρ unless weights.e is given)."""
        rho = None if self.weights is not None and self.weights.e is not None else self.rho
        return Problem(self.plant, self.q_d, rho=rho, eps=self.eps, v_bar=self.v_bar, weights=self.weights)

    def design(self):
        """The verified H∞ design: at γ = gamma, or at γ = gamma_factor·γ* after γ-iteration. A
        weighted design whose regulator is too fast for RK4 at the controller period is refused
        (RegulatorTooFastError), as :func:`nlhinf.weighted_design` does."""
        from ..design.weighted import RK4_SPEED_LIMIT

        problem = self.problem()
        if self.gamma_factor is None:
            design = problem.synthesize(self.gamma)
        else:
            search = problem.gamma_iteration()
            design = search.design(self.gamma_factor * search.gamma_star)
        if self.weights is not None:
            period = self.dt * self.control_every
            speed = design.regulator_speed
            if speed * period > RK4_SPEED_LIMIT:
                raise RegulatorTooFastError(
                    f"the regulator's fastest mode, |λ| = {speed:.4g} 1/s, is too fast for its RK4 step at the "
                    f"controller period {period:g} s ([simulation] dt·control_every; |λ|·T = {speed * period:.3g} > "
                    f"{RK4_SPEED_LIMIT:g}): raise [design.weights] noise, lower torque/friction, or shorten dt",
                    speed,
                    period,
                    RK4_SPEED_LIMIT,
                )
        return design

    def true_plant(self) -> Plant:
        """The simulated plant: the nominal one (with [true_friction] if given) with the scenario's
        parameter variation."""
        plant = self.plant if self.true_friction is None else replace(self.plant, friction=self.true_friction)
        if self.variation == "none":
            return plant
        return plant.varied(self.variation, seed=self.seed, fraction=self.fraction)

    def resolved_params(self, design=None) -> dict:
        """The controller's params ready to build: for a kind designed from the [design] table
        (``hinf``), with the design (``design`` if given, else synthesized at the scenario's γ);
        for a kind built for its period (``periodic``), with the period it runs at."""
        params = dict(self.controller_params)
        kind = get_kind(self.controller)
        if kind.needs_design:
            params["design"] = design if design is not None else self.design()
        if kind.periodic:
            params["period"] = self.dt * self.control_every  # the scenario's controller period (formulation §11)
        return params

    def make_controller(self, design=None) -> Controller:
        """The scenario's controller on the nominal plant (the H∞ one from ``design`` if given,
        else synthesized at the scenario's γ), tracking the [move] if there is one."""
        controller = get_kind(self.controller).make(self.plant, self.q_d, self.resolved_params(design))
        if self.move is None:
            return controller
        return tracking(controller, self.resolved_move())

    def resolved_move(self) -> Move:
        """The [move] on the nominal plant, from q0 to q_d (ScenarioError naming [move] if the
        model cannot make it)."""
        assert self.move is not None
        return resolved(self.move, self.plant, self.q0, self.q_d, ScenarioError)


def paper_case(number: int) -> Scenario:
    """The paper's case 1 (no disturbance, nominal) or case 2 (w = 0.1 and +5 % variation)."""
    if number == 1:
        return Scenario()
    if number == 2:
        return Scenario(name="paper case 2", disturbance=(0.1,) * 6, variation="+5%")
    raise ParameterError("number", number, "the paper has cases 1 and 2")


# ------------------------------------------------------------------------------ TOML reading


def _integer(table: str, key: str, value, minimum: int, maximum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f"{_where(table, key)}: expected an integer, got {type(value).__name__} {_short(value)}")
    if not minimum <= value <= maximum:
        raise ScenarioError(f"{_where(table, key)}: must be an integer in [{minimum}, {maximum}], got {_short(value)}")
    return value


def _numbers(table: str, key: str, value, size: int) -> tuple:
    if not isinstance(value, list) or len(value) != size:
        raise ScenarioError(f"{_where(table, key)}: expected a list of {size} numbers, got {_short(value)}")
    return tuple(_number(table, f"{key}[{i}]", v) for i, v in enumerate(value))


def _number_or_numbers(table: str, key: str, value, size: int):
    return _numbers(table, key, value, size) if isinstance(value, list) else _number(table, key, value)


def _weights(value, n: int) -> Weights:
    """[design.weights] (a table) as Weights; errors name ``[design] weights.<key>``."""
    where = "[design] weights"
    if not isinstance(value, dict):
        raise ScenarioError(
            f"{where}: expected a table of weights ({', '.join(WEIGHT_FIELDS + ('delta',))}), got "
            f"{type(value).__name__} {_short(value)}"
        )
    kw = {}
    for key, v in value.items():
        if key not in WEIGHT_FIELDS + ("delta",):
            raise ScenarioError(
                f"{where}.{_short(key)}: unknown key; expected one of {', '.join(WEIGHT_FIELDS + ('delta',))}"
            )
        name = f"weights.{key}"
        kw[key] = _number("design", name, v) if key == "delta" else _number_or_numbers("design", name, v, n)
    try:
        return Weights(**kw)
    except ParameterError as exc:
        raise _rerouted("design", exc) from None


def _choice(table: str, key: str, value, choices: tuple) -> str:
    if value not in choices:
        raise ScenarioError(
            f"{_where(table, key)}: expected one of {', '.join(map(repr, choices))}, got {_short(value)}"
        )
    return value


_FRICTION_KEYS = {name: model.parameters() for name, model in friction_models().items()}
_TABLES = {
    "robot": tuple(f.name for f in fields(TwoLinkArm)) + ("torque_limit",) + urdf_scenario.ROBOT_KEYS[:-1],
    "friction": ("model",) + tuple(dict.fromkeys(k for keys in _FRICTION_KEYS.values() for k in keys)),
    "controller": None,  # type and the kind's own keys (nlhinf.control.registry)
    "design": ("rho", "gamma", "gamma_factor", "eps", "v_bar", "weights"),
    "target": ("q_d",),
    "initial": ("q", "v", "s", "Fd", "xi"),
    "disturbance": ("w0", "w1", "w2"),
    "variation": ("kind", "seed", "fraction"),
    "simulation": ("horizon", "dt", "control_every", "state_bound"),
    "move": move_table.KEYS,
    "true_friction": ("model",) + tuple(dict.fromkeys(k for keys in _FRICTION_KEYS.values() for k in keys)),
    "implementation": tuple(IMPLEMENTATION_KEYS),
}
_KINDS = ("none", "+5%", "-5%", "random")


def _rerouted(table: str, exc: ParameterError, key_of=None) -> ScenarioError:
    """A model's ParameterError as a ScenarioError naming the file's key."""
    key = key_of(exc.name) if key_of else exc.name
    got = "" if exc.value is None else f", got {_short(exc.value)}"
    return ScenarioError(f"{_where(table, key)}: {exc.rule}{got}")


def scenario_from_dict(data: dict, name: str = "scenario", base_dir=None, *, own_controller: bool = True) -> Scenario:
    """A Scenario from the tables of a parsed TOML document (see the module docstring); a
    relative ``[robot] urdf`` path is relative to ``base_dir`` (default: the working folder).
    ``own_controller=False``: the caller runs a controller of its own (a campaign's
    ``[controller]``), so the scenario's (default) controller is not designed at load."""
    _check_tables(data)
    get = lambda table: data.get(table, {})  # noqa: E731
    plant, model, joints = _plant(get("robot"), get("friction"), base_dir)
    n = joints.n
    base = Scenario(name=name, plant=plant, q0=(0.0,) * n, v0=(0.0,) * n, s0=(0.0,) * n, disturbance=(0.0,) * 3 * n)
    changes = _design(get("design"), joints)
    target = get("target")
    if "q_d" in target:
        changes["q_d"] = joints.per_joint("target", "q_d", target["q_d"])
    elif joints.names is not None:
        raise ScenarioError(f"[target] q_d: required for a URDF arm ({n} joints: {', '.join(joints.names)})")
    changes["controller"], changes["controller_params"] = _controller(
        get("controller"), n, joints.one_or_per_joint if joints.names is not None else None
    )
    init = get("initial")
    changes |= _initial(init, joints, plant, model)
    dist = get("disturbance")
    changes["disturbance"] = sum(
        (
            joints.per_joint("disturbance", k, dist[k], default=0.0) if k in dist else (0.0,) * n
            for k in ("w0", "w1", "w2")
        ),
        (),
    )
    changes |= _variation_and_simulation(get("variation"), get("simulation"))
    if "move" in data:
        changes["move"] = move_table.read_move(data["move"], ScenarioError)
    if "true_friction" in data:
        if joints.names is None:
            raise ScenarioError("[true_friction]: only for a URDF arm ([robot] urdf = ...)")
        changes["true_friction"] = urdf_scenario.friction_of("true_friction", data["true_friction"], joints.names)
    if "implementation" in data:
        changes["implementation"] = Implementation.from_table(get("implementation"), "[implementation]", ScenarioError)
    scenario = replace(base, **changes)
    state_size = _check_values(scenario, own_controller)
    if "xi" in init:
        scenario = replace(scenario, xi0=_numbers("initial", "xi", init["xi"], state_size))
    return scenario


def _check_tables(data) -> None:
    """Only known tables, each a table, with known keys ([friction.<joint>] of a URDF arm: checked with the arm)."""
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario: expected tables, got {type(data).__name__}")
    for table, content in data.items():
        if table not in _TABLES:
            raise ScenarioError(f"[{_short(table)}]: unknown table; expected one of {', '.join(_TABLES)}")
        if not isinstance(content, dict):
            raise ScenarioError(f"{table}: expected a table [{table}], got {type(content).__name__}")
        for key in content:
            if (
                table in ("friction", "true_friction")
                and isinstance(content[key], dict)
                and "urdf" in data.get("robot", {})
            ):
                continue  # [friction.<joint>] of a URDF arm, checked with the arm
            allowed = _TABLES[table]
            if allowed is not None and key not in allowed:
                raise ScenarioError(f"{_where(table, _short(key))}: unknown key; expected one of {', '.join(allowed)}")


@dataclass(frozen=True)
class _Joints:
    """How a scenario's per-joint values are read: n numbers, or for a URDF arm (``names`` given)
    also a table by joint name."""

    n: int
    names: tuple | None = None

    def per_joint(self, table: str, key: str, value, default=None) -> tuple:
        if self.names is not None:
            return urdf_scenario.joint_values(_where(table, key), value, self.names, default=default)
        return _numbers(table, key, value, self.n)

    def one_or_per_joint(self, table: str, key: str, value):
        if self.names is not None:
            return urdf_scenario.joint_values_or_number(_where(table, key), value, self.names)
        return _number_or_numbers(table, key, value, self.n)


def _plant(robot: dict, fr: dict, base_dir) -> tuple[Plant, str, _Joints]:
    """The plant of [robot] and [friction] (the models check their own values), its friction
    model's name and how its per-joint values are read."""
    if "urdf" in robot:  # an arm from a URDF file: per-joint values may be tables by joint name
        plant = urdf_scenario.urdf_plant(robot, fr, base_dir)
        return plant, fr.get("model", "dahl"), _Joints(plant.dof, plant.joint_names)
    plant, model = _builtin_plant(robot, fr)
    return plant, model, _Joints(plant.dof)


def _design(design: dict, joints: _Joints) -> dict:
    """The Scenario fields of [design]."""
    changes: dict = {}
    for key in ("rho", "gamma", "gamma_factor", "eps"):
        if key in design:
            changes[key] = _number("design", key, design[key])
    if "v_bar" in design:
        changes["v_bar"] = (
            joints.one_or_per_joint("design", "v_bar", design["v_bar"])
            if joints.names is not None
            else _number("design", "v_bar", design["v_bar"])
        )
    if "gamma" in design and "gamma_factor" in design:
        raise ScenarioError(
            "[design] gamma_factor: give gamma (γ itself) or gamma_factor (γ = gamma_factor·γ*), not both"
        )
    if "gamma_factor" in design and not 1.001 <= changes["gamma_factor"] <= 1e6:
        raise ScenarioError(
            f"[design] gamma_factor: must be in [1.001, 1e6] (γ above γ*), got {_short(changes['gamma_factor'])}"
        )
    if "weights" in design:
        changes["weights"] = _weights(design["weights"], joints.n)
        if "rho" in design and changes["weights"].e is not None:
            raise ScenarioError(
                "[design] weights.e: the error weight is given twice: give [design] rho or weights.e, not both"
            )
        if "gamma" not in design and "gamma_factor" not in design:
            changes["gamma_factor"] = 2.0
    return changes


def _initial(init: dict, joints: _Joints, plant: Plant, model: str) -> dict:
    """The Scenario fields of [initial] but ξ (read once the controller's state size is known)."""
    if "s" in init and "Fd" in init:
        raise ScenarioError("[initial] Fd: give the friction state once, as s (Fd is its Dahl name)")
    changes = {}
    for key, attr in (("q", "q0"), ("v", "v0"), ("s", "s0"), ("Fd", "s0")):
        if key in init:
            changes[attr] = joints.per_joint("initial", key, init[key], default=0.0)
    if "Fd" in init and model != "dahl":
        raise ScenarioError(
            f"[initial] Fd: the Dahl state; this plant's friction ({type(plant.friction).__name__}) has state "
            f"{plant.friction.state_name!r}: use s"
        )
    return changes


def _variation_and_simulation(var: dict, sim: dict) -> dict:
    """The Scenario fields of [variation] and [simulation]."""
    changes: dict = {}
    if "kind" in var:
        changes["variation"] = _choice("variation", "kind", var["kind"], _KINDS)
    if "seed" in var:
        changes["seed"] = _integer("variation", "seed", var["seed"], 0, 2**63 - 1)
    if "fraction" in var:
        changes["fraction"] = _number("variation", "fraction", var["fraction"])
    for key in ("horizon", "dt", "state_bound"):
        if key in sim:
            changes[key] = _number("simulation", key, sim[key])
    if "control_every" in sim:
        changes["control_every"] = _integer("simulation", "control_every", sim["control_every"], 1, 2**31 - 1)
    return changes


def _controller(table: dict, n: int, per_joint) -> tuple[str, dict]:
    """The [controller] table: its kind (``type``) and the kind's params (nlhinf.control.registry)."""
    table = dict(table)
    name = table.pop("type", "hinf")
    try:
        kind = get_kind(name)
    except ParameterError as exc:
        raise ScenarioError(f"[controller] type: {exc.rule}, got {_short(name)}") from None
    reader = None if per_joint is None else (lambda key, value: per_joint("controller", key, value))
    try:
        return kind.name, read_params(kind, table, n, reader)
    except ParameterError as exc:
        raise _rerouted("controller", exc) from None


def _builtin_plant(robot: dict, fr: dict):
    """The plant of the built-in 2-DOF arm's [robot] and [friction] tables, and the friction model name."""
    for key in robot:
        if key in urdf_scenario.ROBOT_KEYS and key != "torque_limit":
            raise ScenarioError(f'{_where("robot", key)}: only for a URDF arm (give [robot] urdf = "<file>")')
    try:
        arm = TwoLinkArm(**{k: _number("robot", k, v) for k, v in robot.items() if k != "torque_limit"})
    except ParameterError as exc:
        raise _rerouted("robot", exc) from None
    n = arm.dof
    model = _choice("friction", "model", fr.get("model", "dahl"), tuple(_FRICTION_KEYS))
    for key in fr:
        if key != "model" and key not in _FRICTION_KEYS[model]:
            raise ScenarioError(
                f"{_where('friction', key)}: not a parameter of the {model} model; expected one of "
                f"{', '.join(_FRICTION_KEYS[model])}"
            )
    values = {k: _numbers("friction", k, v, n) for k, v in fr.items() if k != "model"}
    try:
        friction = friction_models()[model](**values)
    except ParameterError as exc:
        raise _rerouted("friction", exc) from None
    limit = robot.get("torque_limit")
    limit = None if limit is None else _number_or_numbers("robot", "torque_limit", limit, n)
    try:
        return Plant(arm, friction, limit), model
    except ParameterError as exc:
        raise _rerouted("robot", exc) from None


def _check_values(s: Scenario, own_controller: bool = True) -> int:
    """The value rules of the other tables, by building what they describe (nothing is designed
    or run, but an H∞ design on a stiff friction model: _check_stiff_regulator). Returns the size
    of the controller state."""
    try:
        steps_for(s.horizon, s.dt)
    except ParameterError as exc:
        raise _rerouted("simulation", exc) from None
    if not s.state_bound > 0:
        raise ScenarioError(f"[simulation] state_bound: must be > 0, got {s.state_bound!r}")
    if not 0.0 <= s.fraction < 1.0:
        raise ScenarioError(f"[variation] fraction: must be in [0, 1), got {s.fraction!r}")
    try:
        true_plant = s.true_plant()
    except ParameterError as exc:
        raise _rerouted("variation", exc) from None
    clock = 0
    if s.move is not None:
        s.resolved_move()
        clock = 1  # the tracking wrapper's t_ref
    _check_plant_step(s, true_plant)
    kind = get_kind(s.controller)
    if not kind.needs_design:
        _checked_design(s, used=False)
        if own_controller and kind.hinf and s.plant.friction.stiff:
            _check_stiff_regulator(s)
        try:
            return kind.check(s.plant, s.q_d, s.controller_params) + clock
        except ParameterError as exc:
            raise _rerouted("target" if exc.name == "q_d" else "controller", exc) from None
    problem = _checked_design(s, used=True)
    assert problem is not None
    if own_controller and s.plant.friction.stiff:
        _check_stiff_regulator(s)
    return (4 if problem.joint_weights.integral else 3) * s.plant.dof + clock


def _checked_design(s: Scenario, used: bool) -> Problem | None:
    """[design] by the design's own rules, errors named as the file's keys: its H∞ problem. Also
    when the controller is not designed from it (``used`` False: ρ weights the run summary's
    z = [u; ρ e] for every controller, and a wrong value in a file is an error either way); on a
    stateless friction model, which has no H∞ problem, ρ and γ alone (None)."""
    try:
        problem = s.problem() if used or s.plant.friction.has_state else None
        if problem is None:
            checked_rho(s.rho)
        checked_gamma(s.gamma)
    except ParameterError as exc:
        raise _rerouted("target" if exc.name == "q_d" else "design", exc) from None
    return problem


def _check_stiff_regulator(s: Scenario) -> None:
    """An H∞ regulator designed on a stiff friction model (LuGre) carries its bristle spring in its
    observer (formulation §11). Designed and built here, at load, so that what cannot run is
    refused naming the user's key: an RK4 regulator whose model's bristles are beyond its RK4
    limit at the controller period, and a synthesis that fails on the model (the stiff bristle
    states undetectable or uncontrollable at working precision). Other refusals are left to the
    checks that name their own keys."""
    where = f"[friction] model = {s.plant.friction.scenario_name!r}"
    try:
        s.make_controller()
    except ParameterError as exc:
        if exc.name != "period":
            return
        raise ScenarioError(
            f"[friction] sigma0: {_short(list(getattr(s.plant.friction, 'sigma0', ())))}: the regulator's own LuGre "
            "model is out of "
            f"reach at the controller period {s.dt * s.control_every:g} s ([simulation] dt·control_every): {exc.rule}"
        ) from None
    except SynthesisError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ScenarioError(f"[controller] type = {s.controller!r} on {where}: its H∞ design fails: {first}") from None


def _check_plant_step(s: Scenario, plant: Plant) -> None:
    """The plant's step at the scenario's dt, tried at rest at the start and target poses: the
    core refuses (naming dt) a stiff friction model whose stuck bristles need more stable sub-steps
    than it takes (cpp/include/nlhinf/plant.hpp). Refused here, at load, naming [friction] sigma0
    and [simulation] dt, not after a run has started."""
    n = plant.dof
    q_d = np.asarray(s.q_d, dtype=float)
    for q in (s.q0, s.q_d):
        x = np.concatenate([np.asarray(q, dtype=float) - q_d, np.zeros(2 * n)])
        try:
            plant.step(q_d, x, np.zeros(n), np.zeros(3 * n), s.dt)
        except ParameterError as exc:
            if exc.name != "dt" or "bristles" not in exc.rule:
                continue  # another failure of this probe is the run's to report, with its own context
            sigma0 = getattr(plant.friction, "sigma0", None)
            raise ScenarioError(
                f"[friction] sigma0: {_short(list(sigma0) if sigma0 is not None else None)} at [simulation] dt = "
                f"{s.dt:g} s is out of the plant step's reach: {exc.rule}"
            ) from None


def load_scenario(path) -> Scenario:
    """Read and validate a scenario TOML file.

    Raises
    ------
    ScenarioError
        The file cannot be read, is too large, is not valid UTF-8 TOML, or a key is unknown, of
        the wrong type or out of range.
    """
    p = Path(path)
    data = read_toml(p, "scenario file", ScenarioError)
    return scenario_from_dict(data, name=str(path), base_dir=p.parent)


def scenario_to_toml(s: Scenario) -> str:
    """The scenario as a TOML document that :func:`load_scenario` reads back."""

    def vec(v):
        return "[" + ", ".join(repr(float(x)) for x in np.atleast_1d(v)) + "]"

    arm, friction = s.plant.arm, s.plant.friction
    n = s.plant.dof
    if isinstance(arm, UrdfArm):
        lines = urdf_scenario.robot_toml(s.plant)
    else:
        lines = ["[robot]"] + [f"{f.name} = {getattr(arm, f.name)!r}" for f in fields(arm)]
    if s.plant.torque_limit is not None and not isinstance(arm, UrdfArm):
        lines.append(f"torque_limit = {vec(s.plant.torque_limit)}")
    model = friction.scenario_name
    lines += ["", "[friction]", f'model = "{model}"'] + [
        f"{k} = {vec(getattr(friction, k))}" for k in _FRICTION_KEYS[model]
    ]

    # a value given as one float stays one float (a 1-list would not read back for n joints)
    def gain(v):
        return repr(float(v)) if np.ndim(v) == 0 else vec(v)

    lines += ["", "[controller]"] + to_toml_lines(get_kind(s.controller), s.controller_params)
    lines += ["", "[design]"]
    if s.weights is None or s.weights.e is None:
        lines.append(f"rho = {s.rho!r}")
    lines.append(f"gamma = {s.gamma!r}" if s.gamma_factor is None else f"gamma_factor = {s.gamma_factor!r}")
    v_bar = vec(s.v_bar) if np.ndim(s.v_bar) else repr(s.v_bar)
    lines += [f"eps = {s.eps!r}", f"v_bar = {v_bar}"]
    if s.weights is not None:
        lines += ["", "[design.weights]"]
        for key in WEIGHT_FIELDS + ("delta",):
            value = getattr(s.weights, key)
            if value is not None:
                lines.append(f"{key} = {gain(value)}")
    lines += ["", "[target]", f"q_d = {vec(s.q_d)}"]
    lines += ["", "[initial]", f"q = {vec(s.q0)}", f"v = {vec(s.v0)}", f"s = {vec(s.s0)}"]
    if s.xi0 is not None:
        lines.append(f"xi = {vec(s.xi0)}")
    w = s.disturbance
    lines += ["", "[disturbance]", f"w0 = {vec(w[0:n])}", f"w1 = {vec(w[n : 2 * n])}", f"w2 = {vec(w[2 * n : 3 * n])}"]
    lines += ["", "[variation]", f'kind = "{s.variation}"', f"seed = {s.seed}", f"fraction = {s.fraction!r}"]
    lines += [
        "",
        "[simulation]",
        f"horizon = {s.horizon!r}",
        f"dt = {s.dt!r}",
        f"control_every = {s.control_every}",
        f"state_bound = {s.state_bound!r}",
    ]
    if s.move is not None:
        lines += [""] + s.move.to_toml_lines()
    if s.true_friction is not None:
        tf = s.true_friction
        lines += ["", "[true_friction]", f'model = "{tf.scenario_name}"'] + [
            f"{k} = {vec(getattr(tf, k))}" for k in _FRICTION_KEYS[tf.scenario_name]
        ]
    if not s.implementation.ideal:
        lines += [""] + s.implementation.toml_lines()
    return "\n".join(lines) + "\n"
