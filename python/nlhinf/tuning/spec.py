"""What a design must achieve: the tuning spec (issue #10), read from TOML or built in Python.

A spec names the nominal plant and its actuator limit, the step (q0 → q_d), the set of true
plants (the nominal one and parameter corners, optionally seeded random variations) crossed
with a set of cases (constant disturbances w = (w0, w1, w2)), the simulation settings, the
requirements every run must meet, and the tuner's budget. Every controller family is tuned
against the same spec by the same optimizer with the same budget (:func:`nlhinf.tune`).

A spec file has these tables, every key optional (the built-in default, :func:`default_spec`,
fills the gaps; ``nlhinf tune --print-spec`` prints it):

    name = "..."
    [requirements]  settling_time [s], overshoot [%], peak_torque [N m], final_error [rad]: upper
                    limits, each > 0; band (settling band, fraction of the step, in (0, 1));
                    rest_speed [rad/s] (a run is stable when it stays bounded and its max |v| over
                    the last 10 % of the horizon is at most this); noise_torque [N m] (rms torque
                    from white sensor noise of noise_rms [rad] over noise_horizon [s] from
                    equilibrium on the nominal plant; 0 = not required); period_margin (0, not
                    required, or ≥ 1: the sampled-data loop at q_d with one extra sample of delay,
                    formulation §11, stable for every controller period up to this multiple of
                    dt·control_every — a lower limit)
    [plant]         scenario = "file.toml" ([robot]/[friction] of a scenario file, relative to
                    the spec file; the designs use its [friction], the true plants its
                    [true_friction] when it has one), or robot = "panda" | "ur5" (a built-in
                    arm: nlhinf.robot_example, the designs on its fitted Dahl model, the true
                    plants with its identified friction; default torque limit: the URDF's
                    efforts); torque_limit = float or n floats (the actuator limit the
                    controllers are built with and clip to; default: [requirements] peak_torque
                    when given, else the default spec's 40 N m)
    [target]        q_d, q0: n floats [rad]
    [plants]        corners (fraction ≥ 0: nominal, every coefficient ±corners, and arm ±/friction ∓;
                    0: nominal only), random (count ≥ 0 of seeded random plants), fraction (their
                    size, in [0, 1)), seed (int ≥ 0)
    [move]          a point-to-point move from q0 to q_d instead of the step (keys:
                    nlhinf.study.move_table); every controller tracks it (nlhinf.Tracking)
    [[case]]        name, w = 3n floats (constant disturbance); at least one case
    [simulation]    horizon, dt [s] (> 0, horizon a multiple of dt), control_every (int ≥ 1)
    [implementation] delay, counts_per_rev, noise_rms, jitter, seed: the implementation effects
                    of every run (nlhinf.sim.implementation; default none)
    [tuner]         budget (closed-loop evaluations per family, int ≥ 1), seed (int ≥ 0),
                    families (names of tuner families; default: every controller kind with a
                    search space in nlhinf.control.registry, in its order)

All requirements are measured on the nonlinear closed loop of every (plant, case) run, against
the reachable target q_d − w0 (w0 the case's sensor bias: no output feedback gets closer to q_d,
see :func:`nlhinf.analysis.metrics.reachable_target`). During tuning the true plants carry no
torque limit of their own, so ``peak_torque`` sees the torque each controller asks for: the
baselines clip their torque to the actuator limit (with anti-windup), a design without a limit
must keep its own torque within it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._files import read_toml, shown_path
from ..control.registry import tunable
from ..control.tracking import Move
from ..errors import ParameterError
from ..errors import SpecError as SpecError  # re-exported: its home before errors.py
from ..errors import short_repr as _short
from ..models.friction import FrictionModel
from ..models.plant import PAPER_Q_DESIRED, Plant
from ..sim.disturbance import steps_for
from ..sim.implementation import KEYS as IMPLEMENTATION_KEYS
from ..sim.implementation import Implementation
from ..study.move_table import read_move, resolved
from ..study.scenario import ScenarioError, load_scenario

#: A spec file larger than this is refused before it is parsed.
MAX_FILE_BYTES = 1_000_000
#: The state bound of the tuner's runs: a run beyond it is unstable (and stops early). A case's
#: disturbance is within it too (its sensor bias w0 is in the controllers' initial state).
STATE_BOUND = 1e4
#: At most this many random plants (each costs one closed-loop run per case and evaluation).
MAX_RANDOM_PLANTS = 10_000


@dataclass(frozen=True)
class Requirements:
    """Upper limits every run of the spec must meet.

    Attributes
    ----------
    settling_time : float
        [s] the 2 % (``band``) settling time around q_d − w0, worst joint.
    overshoot : float
        [%] of the commanded step, past q_d − w0.
    peak_torque : float
        [N m] peak |τ| the controller asks for.
    final_error : float
        [rad] |q(T) − (q_d − w0)| at the end of the horizon.
    band : float
        The settling band as a fraction of the step |q_d − q0|.
    rest_speed : float
        [rad/s] a run is stable when bounded and max |v| over the last 10 % is at most this.
    noise_torque : float
        [N m] rms of u = τ − G(q_d) (worst joint) caused by white sensor noise of ``noise_rms``
        on y, from equilibrium on the nominal plant over ``noise_horizon``; 0: not required.
    noise_rms : float
        [rad] rms of that sensor noise (an encoder's scale is 1e-4…1e-2 rad, formulation §10).
    noise_horizon : float
        [s] length of the noise run.
    period_margin : float
        A lower limit: the design's sampled-data loop at q_d (plant ZOH-discretized, the
        controller's one-step map, one extra sample of delay; formulation §11) is stable for every
        period up to ``period_margin`` × the control period dt·control_every; 0: not required.
    """

    settling_time: float = 1.2
    overshoot: float = 5.0
    peak_torque: float = 40.0
    final_error: float = 3e-3
    band: float = 0.02
    rest_speed: float = 0.01
    noise_torque: float = 0.0
    noise_rms: float = 1e-4
    noise_horizon: float = 2.0
    period_margin: float = 0.0

    #: The requirements with a limit, in report order ("stable" follows them).
    LIMITED = ("settling_time", "overshoot", "peak_torque", "final_error", "noise_torque", "period_margin")
    #: Those whose limit is a lower one (the rest are upper limits).
    LOWER = ("period_margin",)
    #: Those that may be 0 (not required).
    OPTIONAL = ("noise_torque", "period_margin")

    def active(self) -> tuple:
        """The limited requirements in use (the optional ones only when > 0)."""
        return tuple(k for k in self.LIMITED if k not in self.OPTIONAL or getattr(self, k) > 0)


@dataclass(frozen=True)
class Case:
    """One disturbance set-up: a name and a constant w = (w0, w1, w2) (3n floats)."""

    name: str
    w: tuple

    @property
    def disturbance(self):
        """The disturbance argument of the simulator (None when w ≡ 0)."""
        return None if not any(self.w) else np.array(self.w, dtype=float)


@dataclass(frozen=True)
class Spec:
    """A tuning spec (see the module docstring). Build it with :func:`load_spec`,
    :func:`default_spec`, or directly (then call :meth:`checked`)."""

    name: str = "default"
    plant: Plant = field(default_factory=lambda: Plant(torque_limit=(40.0, 40.0)))  # 40 N m on both joints
    q_d: tuple = PAPER_Q_DESIRED
    q0: tuple = (0.0, 0.0)
    requirements: Requirements = field(default_factory=Requirements)
    corners: float = 0.05
    random: int = 0
    fraction: float = 0.05
    seed: int = 0
    cases: tuple = (Case("case 1", (0.0,) * 6), Case("case 2", (0.1,) * 6))
    horizon: float = 6.0
    dt: float = 1e-3
    control_every: int = 1
    budget: int = 600
    tuner_seed: int = 0
    families: tuple = field(default_factory=tunable)  # every registered kind with a search space
    move: Move | None = None  # [move]: every controller tracks this move (None: the step q0 → q_d)
    true_friction: FrictionModel | None = None  # the true plants' friction (None: the nominal plant's)
    robot: str | None = None  # [plant] robot: the built-in arm the plant and true_friction come from
    implementation: Implementation = field(default_factory=Implementation)  # of every run (default: none)

    # --- derived --------------------------------------------------------------------------
    @property
    def period(self) -> float:
        """The controller period [s]: dt·control_every (the designs are built for it)."""
        return self.dt * self.control_every

    @property
    def torque_limit(self) -> np.ndarray:
        """The actuator limit [N m] per joint (the nominal plant's)."""
        return self.plant.limits

    def true_plants(self) -> list[tuple[str, Plant]]:
        """(name, plant) of every true plant, without a torque limit of their own (see the module docstring)."""
        base = replace(self.plant, torque_limit=None)
        if self.true_friction is not None:
            base = replace(base, friction=self.true_friction)
        out = [("nominal", base)]
        c = self.corners
        if c > 0:
            names = list(base.coefficients())
            pct = f"{100 * c:g}%"

            def split(arm, friction):
                return {k: (arm if k.startswith("arm.") else friction) for k in names}

            out += [
                (f"+{pct}", base.scaled(1 + c)),
                (f"-{pct}", base.scaled(1 - c)),
                (f"arm +{pct}, friction -{pct}", base.scaled(split(1 + c, 1 - c))),
                (f"arm -{pct}, friction +{pct}", base.scaled(split(1 - c, 1 + c))),
            ]
        for k in range(self.random):
            out.append(
                (
                    f"random {self.seed + k} (±{100 * self.fraction:g}%)",
                    base.varied("random", seed=self.seed + k, fraction=self.fraction),
                )
            )
        return out

    def runs(self) -> list[tuple[str, Plant, Case]]:
        """(label, true plant, case) of every closed-loop run an evaluation makes."""
        return [(f"{pname} / {case.name}", p, case) for pname, p in self.true_plants() for case in self.cases]

    def checked(self) -> Spec:
        """This spec with every value checked (SpecError naming ``[table] key`` otherwise)."""
        n = self.plant.dof if isinstance(self.plant, Plant) else None
        if n is None:
            raise SpecError(f"[plant]: expected a Plant, got {type(self.plant).__name__}")
        self._check_requirements()
        self._check_target(n)
        self._check_plants()
        self._check_cases(n)
        try:
            steps_for(self.horizon, self.dt)
        except ParameterError as exc:
            raise SpecError(
                f"[simulation] horizon = {_short(self.horizon)} with [simulation] dt = {_short(self.dt)}: {exc.rule}"
            ) from None
        _integer("simulation", "control_every", self.control_every, 1, 10**6)
        self._check_tuner()
        self._check_nominal_and_variations()
        return self

    def _check_requirements(self) -> None:
        """[requirements], and [simulation] horizon and dt (the noise horizon's steps derive from dt)."""
        r = self.requirements
        for key in (
            "settling_time",
            "overshoot",
            "peak_torque",
            "final_error",
            "rest_speed",
            "noise_rms",
            "noise_horizon",
        ):
            _positive("requirements", key, getattr(r, key))
        if not (_number("requirements", "noise_torque", r.noise_torque) >= 0 and math.isfinite(r.noise_torque)):
            raise SpecError(
                f"[requirements] noise_torque: expected a finite number >= 0 (0: not required), "
                f"got {_short(r.noise_torque)}"
            )
        if not (
            _number("requirements", "period_margin", r.period_margin) == 0
            or (r.period_margin >= 1 and math.isfinite(r.period_margin))
        ):
            raise SpecError(
                f"[requirements] period_margin: expected 0 (not required) or a finite number >= 1 (a multiple of "
                f"the control period dt·control_every), got {_short(r.period_margin)}"
            )
        _positive("simulation", "horizon", self.horizon)
        _positive("simulation", "dt", self.dt)  # before the rules that derive from it
        try:
            steps_for(r.noise_horizon, self.dt)
        except ParameterError as exc:  # a rule of both keys: name both, either may be the one written
            raise SpecError(
                f"[requirements] noise_horizon = {_short(r.noise_horizon)} with [simulation] dt = {_short(self.dt)}: "
                f"{exc.rule}"
            ) from None
        if not 0 < r.band < 1:
            raise SpecError(f"[requirements] band: expected a fraction in (0, 1), got {_short(r.band)}")

    def _check_target(self, n: int) -> None:
        """[target] q_d and q0, and a [move] between them."""
        _vector("target", "q_d", self.q_d, n)
        _vector("target", "q0", self.q0, n)
        if self.move is not None and (
            not isinstance(self.move, Move)
            or not np.array_equal(self.move.q0, np.asarray(self.q0, dtype=float))
            or not np.array_equal(self.move.q_d, np.asarray(self.q_d, dtype=float))
        ):
            raise SpecError(f"[move]: must be a nlhinf.Move from [target] q0 to q_d, got {_short(self.move)}")

    def _check_plants(self) -> None:
        """[plants]: the corner and random variations' sizes and seed."""
        if not (_number("plants", "corners", self.corners) >= 0 and self.corners < 1):
            raise SpecError(f"[plants] corners: expected a fraction in [0, 1), got {_short(self.corners)}")
        _integer("plants", "random", self.random, 0, MAX_RANDOM_PLANTS)
        if not (_number("plants", "fraction", self.fraction) >= 0 and self.fraction < 1):
            raise SpecError(f"[plants] fraction: expected a fraction in [0, 1), got {_short(self.fraction)}")
        _integer("plants", "seed", self.seed, 0, 2**63 - 1)

    def _check_cases(self, n: int) -> None:
        """[[case]]: at least one, each a Case whose disturbance w has 3n entries within the state bound."""
        if not self.cases:
            raise SpecError("[[case]]: expected at least one case")
        for i, case in enumerate(self.cases):
            if not isinstance(case, Case):
                raise SpecError(f"[[case]] #{i + 1}: expected a Case, got {type(case).__name__}")
            w = _vector("case", f"w (case {case.name!r})", case.w, 3 * n)
            if max(abs(x) for x in w) >= STATE_BOUND:
                raise SpecError(
                    f"[[case]] w (case {case.name!r}) = {_short(w)}: every entry must be below {STATE_BOUND:g} in "
                    "magnitude (the tuner's state bound: the sensor bias w0 starts the controllers' state)"
                )

    def _check_tuner(self) -> None:
        """[tuner]: budget, seed and registered families."""
        _integer("tuner", "budget", self.budget, 1, 10**7)
        _integer("tuner", "seed", self.tuner_seed, 0, 2**32 - 1)
        from .families import FAMILIES

        if not self.families:
            raise SpecError("[tuner] families: expected at least one family")
        for name in self.families:
            if name not in FAMILIES:
                raise SpecError(f"[tuner] families: unknown family {_short(name)}; known: {sorted(FAMILIES)}")

    def _check_nominal_and_variations(self) -> None:
        """The nominal plant's finite torque limit, and every plant variation the models accept."""
        try:
            limits = self.plant.limits
            if not np.all(np.isfinite(limits)):
                raise SpecError(
                    "[plant] torque_limit: the nominal plant needs a finite actuator limit (the baselines clip to it)"
                )
            self.true_plants()  # the variations the models refuse raise here
        except ParameterError as exc:
            raise SpecError(f"[plants]: a plant variation is refused by the models: {exc}") from None

    def to_dict(self) -> dict:
        """A JSON/TOML-ready description (the nominal plant as its coefficients; the
        implementation effects only when there are any)."""
        fx = {} if self.implementation.ideal else {"implementation": self.implementation.to_dict()}
        return fx | {
            "name": self.name,
            "requirements": asdict(self.requirements),
            "plant": {
                "coefficients": self.plant.coefficients(),
                "friction_model": type(self.plant.friction).__name__,
                "torque_limit": self.plant.limits.tolist(),
                "robot": self.robot,
            },
            "target": {"q_d": list(self.q_d), "q0": list(self.q0)},
            "plants": {
                "corners": self.corners,
                "random": self.random,
                "fraction": self.fraction,
                "seed": self.seed,
                "names": [name for name, _ in self.true_plants()],
            },
            "cases": [{"name": c.name, "w": list(c.w)} for c in self.cases],
            "simulation": {"horizon": self.horizon, "dt": self.dt, "control_every": self.control_every},
            "tuner": {"budget": self.budget, "seed": self.tuner_seed, "families": list(self.families)},
            "move": None if self.move is None else {"duration": self.move.duration},
        }


def default_spec() -> Spec:
    """The built-in spec (``nlhinf/tuning/default_spec.toml``): issue #10's numbers.

    Settle the paper's step (q0 = 0 → q_d = (0.1, 0.3)) in 1.2 s with at most 5 % overshoot (what a
    hand-tuned PID did for case 1), end within 3 mrad of the sensor-bias floor q_d − w0 (what
    another hand-tuned set held in case 2), ask at most 40 N m, and stay stable — on the nominal
    plant and the ±5 % corners, each without disturbance (case 1) and with every component of w
    equal to 0.1 (case 2).
    """
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = load_spec(Path(__file__).with_name("default_spec.toml"), defaults=Spec())
    return _DEFAULT


_DEFAULT: Spec | None = None


# ------------------------------------------------------------------------------ TOML

_KEYS = {
    "requirements": {f.name for f in fields(Requirements)},
    "plant": {"scenario", "robot", "torque_limit"},
    "target": {"q_d", "q0"},
    "plants": {"corners", "random", "fraction", "seed"},
    "simulation": {"horizon", "dt", "control_every"},
    "tuner": {"budget", "seed", "families"},
    "implementation": set(IMPLEMENTATION_KEYS),
}


def load_spec(path, defaults: Spec | None = None) -> Spec:
    """Read and check a spec file (see the module docstring); missing keys take the values of
    ``defaults`` (default: :func:`default_spec`).

    Raises
    ------
    SpecError
        The file is missing, unreadable, too large, not TOML, or has an unknown table or key, a
        value of the wrong type, or a value the rules or the models refuse; the message names
        ``[table] key``.
    """
    path = Path(path)
    data = read_toml(path, "spec file", SpecError, MAX_FILE_BYTES)
    return spec_from_dict(data, base=path.parent, where=shown_path(path), defaults=defaults)


def spec_from_dict(data: dict, base=None, where: str = "spec", defaults: Spec | None = None) -> Spec:
    """A checked spec from the parsed TOML tables (paths relative to ``base``; missing keys from
    ``defaults``, by default :func:`default_spec`)."""
    _check_keys(data, where)
    spec = default_spec() if defaults is None else defaults
    kw: dict[str, Any] = {}
    if "name" in data:
        if not isinstance(data["name"], str):
            raise SpecError(f"name: expected a string, got {type(data['name']).__name__}")
        kw["name"] = data["name"]
    req = data.get("requirements", {})
    kw["requirements"] = replace(spec.requirements, **{k: _number("requirements", k, v) for k, v in req.items()})

    kw["plant"], robot = _plant(data.get("plant", {}), req, kw["requirements"], spec.plant, base)
    kw.update(robot)
    n = kw["plant"].dof

    for key, value in data.get("target", {}).items():
        kw[key] = tuple(_vector("target", key, value, n))
    plants_t = data.get("plants", {})
    if "corners" in plants_t:
        kw["corners"] = _number("plants", "corners", plants_t["corners"])
    if "fraction" in plants_t:
        kw["fraction"] = _number("plants", "fraction", plants_t["fraction"])
    for key in ("random", "seed"):
        if key in plants_t:
            kw[key] = _integer("plants", key, plants_t[key], 0, MAX_RANDOM_PLANTS if key == "random" else 2**63 - 1)
    if "case" in data:
        kw["cases"] = _cases(data["case"], n)
    sim = data.get("simulation", {})
    for key in ("horizon", "dt"):
        if key in sim:
            kw[key] = _number("simulation", key, sim[key])
    if "control_every" in sim:
        kw["control_every"] = _integer("simulation", "control_every", sim["control_every"], 1, 10**6)
    tuner = data.get("tuner", {})
    if "budget" in tuner:
        kw["budget"] = _integer("tuner", "budget", tuner["budget"], 1, 10**7)
    if "seed" in tuner:
        kw["tuner_seed"] = _integer("tuner", "seed", tuner["seed"], 0, 2**32 - 1)
    if "families" in tuner:
        fams = tuner["families"]
        if not isinstance(fams, list) or not all(isinstance(f, str) for f in fams):
            raise SpecError("[tuner] families: expected a list of family names (strings)")
        kw["families"] = tuple(fams)
    if "move" in data:
        move = read_move(data["move"], SpecError)
        q0 = kw.get("q0", spec.q0)
        q_d = kw.get("q_d", spec.q_d)
        if len(q0) != n or len(q_d) != n:
            raise SpecError(f"[move]: needs [target] q0 and q_d of {n} joints")
        kw["move"] = resolved(move, kw["plant"], q0, q_d, SpecError)
    if "implementation" in data:
        kw["implementation"] = Implementation.from_table(data["implementation"], "[implementation]", SpecError)
    return replace(spec, **kw).checked()


def _check_keys(data: dict, where: str) -> None:
    """Every table and key of the file is known."""
    known = set(_KEYS) | {"name", "case", "move"}
    for key in data:
        if key not in known:
            raise SpecError(f"{where}: unknown table or key {_short(key)}; known: {sorted(known)}")
    for table, keys in _KEYS.items():
        if table in data:
            if not isinstance(data[table], dict):
                raise SpecError(f"[{table}]: expected a table, got {type(data[table]).__name__}")
            for key in data[table]:
                if key not in keys:
                    raise SpecError(f"[{table}] {_short(key)}: unknown key; known: {sorted(keys)}")


def _plant(plant_t: dict, req: dict, requirements, default: Plant, base) -> tuple[Plant, dict]:
    """[plant]: the scenario file's plant, a built-in robot's or the default's, with the actuator
    limit (torque_limit, else a robot's URDF efforts, else [requirements] peak_torque, else the
    default's); and the spec fields it sets (robot, true_friction)."""
    plant = replace(default, torque_limit=None)
    fields_set: dict[str, Any] = {}
    robot_limit: list = []  # [plant] robot's effort limits
    if "robot" in plant_t and "scenario" in plant_t:
        raise SpecError("[plant] robot: give [plant] scenario or robot, not both")
    if "scenario" in plant_t:
        ref = plant_t["scenario"]
        if not isinstance(ref, str):
            raise SpecError(f"[plant] scenario: expected a file name (string), got {type(ref).__name__}")
        path = Path(ref) if base is None or Path(ref).is_absolute() else Path(base) / ref
        try:
            scenario = load_scenario(path)
        except ScenarioError as exc:
            raise SpecError(f"[plant] scenario: {exc}") from None
        plant = scenario.plant
        fields_set.update(true_friction=scenario.true_friction, robot=None)
    if "robot" in plant_t:
        from ..models.robot_examples import ROBOTS, robot_example

        name = plant_t["robot"]
        if name not in ROBOTS:
            raise SpecError(f"[plant] robot: expected one of {', '.join(map(repr, ROBOTS))}, got {_short(name)}")
        example = robot_example(name)
        plant = replace(example.model, torque_limit=None)
        robot_limit = example.model.limits.tolist()
        fields_set.update(robot=name, true_friction=example.plant.friction)
    limit: float | tuple
    if "torque_limit" in plant_t:
        limit = plant_t["torque_limit"]
        limit = (
            _number("plant", "torque_limit", limit)
            if not isinstance(limit, list)
            else tuple(_number("plant", "torque_limit", v) for v in limit)
        )
    elif "robot" in plant_t:  # a built-in arm: its URDF's effort limits
        limit = tuple(robot_limit)
    elif "peak_torque" in req:  # no actuator given: the torque the spec allows
        limit = requirements.peak_torque
    else:
        limit = tuple(default.limits.tolist())
    try:
        # Plant takes one float for every joint (its __post_init__ makes the tuple); the field is
        # annotated with the stored type, tuple | None, so mypy refuses the float.
        return replace(plant, torque_limit=limit), fields_set  # type: ignore[arg-type]
    except (ParameterError, TypeError) as exc:  # name the key the limit came from
        if "torque_limit" not in plant_t and "peak_torque" in req:
            raise SpecError(
                f"[requirements] peak_torque = {_short(req['peak_torque'])}: must be > 0 and finite (it is the "
                "actuator limit when [plant] torque_limit is not given)"
            ) from None
        rule = exc.rule if isinstance(exc, ParameterError) else str(exc)
        raise SpecError(f"[plant] torque_limit = {_short(plant_t.get('torque_limit'))}: {rule}") from None


def _cases(cases, n: int) -> tuple:
    """[[case]] blocks (name, w of 3n entries) as Cases."""
    if not isinstance(cases, list) or not all(isinstance(c, dict) for c in cases):
        raise SpecError("[[case]]: expected an array of tables ([[case]] blocks with name and w)")
    out = []
    for i, c in enumerate(cases):
        for key in c:
            if key not in ("name", "w"):
                raise SpecError(f"[[case]] #{i + 1} {_short(key)}: unknown key; known: ['name', 'w']")
        name = c.get("name", f"case {i + 1}")
        if not isinstance(name, str):
            raise SpecError(f"[[case]] #{i + 1} name: expected a string, got {type(name).__name__}")
        w = c.get("w", [0.0] * 3 * n)
        out.append(Case(name, tuple(_vector("case", f"w (case {name!r})", w, 3 * n))))
    return tuple(out)


def spec_to_toml(spec: Spec) -> str:
    """The TOML text of a spec (a nominal plant other than the paper's is written as a comment:
    give it through ``[plant] scenario``)."""
    r = spec.requirements
    lines = [f"name = {_toml(spec.name)}", "", "[requirements]"]
    lines += [f"{f.name} = {_toml(getattr(r, f.name))}" for f in fields(Requirements)]
    lines += ["", "[plant]"]
    if spec.robot is not None:
        lines.append(f"robot = {_toml(spec.robot)}")
    elif spec.plant.arm != Plant().arm or spec.plant.friction != Plant().friction:
        lines.append('# the nominal plant is not the paper\'s: give it as scenario = "file.toml"')
    lines += [
        f"torque_limit = {_toml(list(spec.plant.limits))}",
        "",
        "[target]",
        f"q_d = {_toml(list(spec.q_d))}",
        f"q0 = {_toml(list(spec.q0))}",
        "",
        "[plants]",
        f"corners = {_toml(spec.corners)}",
        f"random = {spec.random}",
        f"fraction = {_toml(spec.fraction)}",
        f"seed = {spec.seed}",
        "",
    ]
    if spec.move is not None:
        lines += ["[move]", f"duration = {_toml(spec.move.duration)}", ""]
    for c in spec.cases:
        lines += ["[[case]]", f"name = {_toml(c.name)}", f"w = {_toml(list(c.w))}", ""]
    lines += [
        "[simulation]",
        f"horizon = {_toml(spec.horizon)}",
        f"dt = {_toml(spec.dt)}",
        f"control_every = {spec.control_every}",
        "",
        "[tuner]",
        f"budget = {spec.budget}",
        f"seed = {spec.tuner_seed}",
        f"families = {_toml(list(spec.families))}",
        "",
    ]
    if not spec.implementation.ideal:
        lines += spec.implementation.toml_lines() + [""]
    return "\n".join(lines)


def _toml(value) -> str:
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    value = float(value)
    return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf")


def _number(table: str, key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise SpecError(f"[{table}] {key}: expected a number, got {type(value).__name__} {_short(value)}")
    try:
        value = float(value)
    except OverflowError:  # an integer beyond the float range (TOML integers are unbounded here)
        raise SpecError(f"[{table}] {key}: expected a finite number, got {_short(value)}") from None
    if math.isnan(value):
        raise SpecError(f"[{table}] {key}: expected a number, got nan")
    return value


def _positive(table: str, key: str, value) -> float:
    value = _number(table, key, value)
    if not (value > 0 and math.isfinite(value)):
        raise SpecError(f"[{table}] {key}: expected a finite number > 0, got {_short(value)}")
    return value


def _integer(table: str, key: str, value, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise SpecError(f"[{table}] {key}: expected an integer, got {type(value).__name__} {_short(value)}")
    if not lo <= int(value) <= hi:
        raise SpecError(f"[{table}] {key}: expected an integer in [{lo}, {hi}], got {value}")
    return int(value)


def _vector(table: str, key: str, value, n: int) -> list:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise SpecError(f"[{table}] {key}: expected a list of {n} numbers, got {type(value).__name__} {_short(value)}")
    if len(value) != n:
        raise SpecError(f"[{table}] {key}: expected {n} numbers, got {len(value)}")
    out = [_number(table, key, v) for v in value]
    if not all(math.isfinite(v) for v in out):
        raise SpecError(f"[{table}] {key}: expected finite numbers, got {_short(out)}")
    return out
