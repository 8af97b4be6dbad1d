"""The controller kinds: one registry that scenario files, ``nlhinf simulate``, the tuner,
``nlhinf compare`` and campaigns all read (Drake's one controller interface, Pinocchio's one
joint collection).

A kind (:class:`ControllerKind`) has

- a ``name``, the ``[controller] type`` of a scenario or campaign file and the tuner's family name;
- its ``[controller]`` table keys (:class:`Key`: how each value is read, its default);
- ``build(plant, q_d, params)``: the :class:`~nlhinf.Controller` on the nominal plant;
- ``describe(controller)``: its JSON-ready gains;
- optionally a tuning search space (:class:`SearchSpace`): parameters on a unit box and the map
  from a point of the box to the kind's params (what ``nlhinf tune`` searches).

Reading a table (:func:`read_params`) checks the types and shapes only and raises
:class:`~nlhinf.ParameterError` naming the key (callers prefix their table: ``[controller] kp``);
the value rules are the controllers' own (the C++ core's), reached by building the controller
(:meth:`ControllerKind.check`).

Adding a controller is its Python face plus one :func:`register_kind` call next to it (see
``pid.py``) and its import in ``nlhinf/control/__init__.py``, so the registry is complete once
``nlhinf.control`` is imported.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..models.plant import Plant

#: A key without a default must be given.
REQUIRED: Any = object()


# ------------------------------------------------------------------------------ table keys


def _number(key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(key, value, "expected a number")
    try:
        value = float(value)
    except OverflowError:
        raise ParameterError(key, value, "must be finite") from None
    if not math.isfinite(value):
        raise ParameterError(key, value, "must be finite")
    return value


def _limit(key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(key, value, "expected a number")
    try:
        value = float(value)
    except OverflowError:
        value = math.inf
    if not value > 0:  # also nan
        raise ParameterError(key, value, "must be > 0 (inf: no limit)")
    return value


def _per_joint(key: str, value, n: int, one):
    """One value for every joint (kept as one float) or a list of n, each read by ``one``."""
    if isinstance(value, (list, tuple, np.ndarray)):
        if len(value) != n:
            raise ParameterError(key, value, f"expected a number or a list of {n} numbers")
        return tuple(one(f"{key}[{i}]", v) for i, v in enumerate(value))
    return one(key, value)


@dataclass(frozen=True)
class Key:
    """One ``[controller]`` key of a kind.

    ``form`` says how its value is read: ``"gain"`` (a number or one per joint), ``"limit"``
    (a number > 0 or one per joint, inf: none), ``"number"`` (one number), ``"choice"`` (one of
    ``choices``), ``"flag"`` (true or false). ``default`` is used when the key is left out
    (:data:`REQUIRED`: it must be given; None: the controller's own default).
    """

    name: str
    form: str = "gain"
    default: Any = REQUIRED
    choices: tuple = ()
    doc: str = ""

    def read(self, value, n: int, per_joint: Callable | None = None):
        """The value of this key from a table, checked for type and shape (ParameterError naming it)."""
        if self.form in ("gain", "limit"):
            one = _number if self.form == "gain" else _limit
            if per_joint is not None and not isinstance(value, (int, float)):
                return per_joint(self.name, value)
            return _per_joint(self.name, value, n, one)
        if self.form == "number":
            return _number(self.name, value)
        if self.form == "flag":
            if not isinstance(value, (bool, np.bool_)):
                raise ParameterError(self.name, value, "expected true or false")
            return bool(value)
        if self.form == "choice":
            if not isinstance(value, str) or value not in self.choices:
                raise ParameterError(self.name, value, f"expected one of {', '.join(map(repr, self.choices))}")
            return value
        raise ValueError(f"key {self.name!r}: unknown form {self.form!r}")  # a kind's definition error


def gain(name: str, default: Any = REQUIRED, doc: str = "") -> Key:
    return Key(name, "gain", default, doc=doc)


def limit(name: str = "torque_limit", doc: str = "") -> Key:
    return Key(name, "limit", None, doc=doc or "[N m] the controller clips to it (default: the plant's)")


def number(name: str, default: Any = REQUIRED, doc: str = "") -> Key:
    return Key(name, "number", default, doc=doc)


def choice(name: str, choices: tuple, default: Any = REQUIRED, doc: str = "") -> Key:
    return Key(name, "choice", default, choices, doc)


def flag(name: str, default: bool, doc: str = "") -> Key:
    return Key(name, "flag", default, doc=doc)


# ------------------------------------------------------------------------------ search space


@dataclass(frozen=True)
class Parameter:
    """One searched parameter: its box [low, high], searched on a log scale unless ``log=False``."""

    name: str
    low: float
    high: float
    log: bool = True
    unit: str = ""
    doc: str = ""

    def __post_init__(self):
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ParameterError(f"{self.name}.low/high", (self.low, self.high), "must be finite with low < high")
        if self.log and self.low <= 0:
            raise ParameterError(f"{self.name}.low", self.low, "must be > 0 on a log scale")

    def value(self, u: float) -> float:
        """The parameter at the unit-box coordinate u ∈ [0, 1]."""
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            value = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        else:
            value = self.low + u * (self.high - self.low)
        # exp(log) rounds: at u = 1 it gave 10.000000000000002 for a box up to 10, which a tuned
        # file then may not hold (load_tuned checks the box)
        return float(min(max(value, self.low), self.high))

    def unit_of(self, value: float) -> float:
        """The unit-box coordinate of a value (clipped to the box)."""
        if self.log:
            u = (math.log(value) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        else:
            u = (value - self.low) / (self.high - self.low)
        return min(max(u, 0.0), 1.0)


@dataclass(frozen=True)
class SearchSpace:
    """What the tuner searches for a kind: ``parameters`` on a unit box, ``params(point, plant,
    q_d)`` the kind's [controller] params at a point (built on the nominal plant, whose actuator
    limit the controllers clip to; a ``periodic`` kind's also takes ``period=``, the controller
    period, default 1 ms), ``describe(point, controller)`` the JSON-ready gains of the
    report (default: the point), ``label`` the family's name in reports, ``fixed`` what is not
    searched, ``contender`` and ``short`` its names in ``nlhinf compare``'s report and figures."""

    label: str
    parameters: tuple
    params: Callable[..., dict]  # (point, plant, q_d[, period=])
    describe: Callable[[dict, Any], dict] | None = None
    doc: str = ""
    fixed: dict = field(default_factory=dict)
    contender: str = ""  # its name as a contender of nlhinf compare (default: "<label> tuned")
    short: str = ""  # its name on a figure axis (default: the kind's name)


def joint_inertia(plant: Plant, q_d) -> np.ndarray:
    """diag M(q_d) of the nominal arm [kg m²]: what the baselines' search spaces scale their gains by."""
    return np.diag(np.asarray(plant.arm.mass(np.asarray(q_d, dtype=float))))


def free_joint_inertia(plant: Plant, q_d) -> np.ndarray:
    """1/(M(q_d)⁻¹)_ii [kg m²]: the inertia joint i's torque meets when the other joints are free
    (not locked, as M_ii assumes). Where joints are coupled it is well below M_ii (the Panda at
    its spec's q_d: 0.079 against M_11 = 1.08, joints 1 and 3 nearly coaxial); the weighted H∞
    family scales its weights by it (:func:`nlhinf.control.hinf_kinds.arm_scaled_weights`)."""
    return 1.0 / np.diag(np.linalg.inv(np.asarray(plant.arm.mass(np.asarray(q_d, dtype=float)))))


def modal_gains(inertia, omega, zeta: float, alpha=0.0) -> dict:
    """Per-joint gains placing (s + α)(s² + 2ζωs + ω²) on the joint inertias M_ii(q_d):
    Kp = M (ω² + 2ζωα), Kd = M (α + 2ζω), Ki = M α ω² (nlhinf.tuning.families); ω and α are a
    number or one per joint."""
    m = np.asarray(inertia, dtype=float)
    return {
        "kp": m * (omega**2 + 2 * zeta * omega * alpha),
        "kd": m * (alpha + 2 * zeta * omega),
        "ki": m * alpha * omega**2,
    }


#: The baselines' shared parametrization (nlhinf.tuning.families): ω, ζ and T_f on log scales,
#: α/ω on [0, 1] linearly so that α = 0 (no integral action) is in the PID-like families.
OMEGA = Parameter("omega", 2.0, 80.0, unit="rad/s", doc="closed-loop natural frequency per joint")
ZETA = Parameter("zeta", 0.3, 3.0, doc="damping ratio")
ALPHA_RATIO = Parameter(
    "alpha_ratio",
    0.0,
    1.0,
    log=False,
    doc="integral pole α as a fraction of ω (0: no integral action, so PD is in the family)",
)
TF = Parameter("tf", 5e-4, 0.03, unit="s", doc="time constant of the derivative filter")


def listed(d: Mapping) -> dict:
    """A dict of numbers and arrays as JSON-ready floats and lists."""
    return {
        k: (np.asarray(v).tolist() if np.ndim(v) else (float(v) if not isinstance(v, str) else v)) for k, v in d.items()
    }


# ------------------------------------------------------------------------------ the kind


@dataclass(frozen=True)
class ControllerKind:
    """A controller kind (see the module docstring).

    Attributes
    ----------
    name : str
        ``[controller] type`` and the tuner's family name.
    label : str
        Its name in reports.
    keys : tuple of Key
        The ``[controller]`` keys other than ``type``.
    build : callable
        ``build(plant, q_d, params) -> Controller`` on the nominal plant; ``params`` holds every
        key (defaults filled, :meth:`full`).
    describe : callable, optional
        ``describe(controller) -> dict`` JSON-ready gains (default: none).
    search : SearchSpace, optional
        The tuner's search space (None: the kind is not tuned).
    needs_design : bool
        The params carry a ``design`` the caller made (the scenario's [design] table: the paper's
        H∞ regulator); a file does not give it as a key.
    hinf : bool
        An H∞ design (reports compare the H∞ designs with the others).
    periodic : bool
        ``build`` reads ``params["period"]``, the controller period [s] the controller is built for
        (a scenario's dt·control_every, a tuning spec's; formulation §11); not a file key.
    state_size : callable, optional
        ``state_size(plant, q_d, params)`` without building it (for kinds whose build is a
        synthesis); default: build the controller and count.
    doc : str
        One line for help texts.
    """

    name: str
    label: str
    keys: tuple
    build: Callable[[Plant, Any, dict], Any]
    describe: Callable[[Any], dict] | None = None
    search: SearchSpace | None = None
    needs_design: bool = False
    hinf: bool = False
    periodic: bool = False
    state_size: Callable[[Plant, Any, dict], int] | None = None
    doc: str = ""

    @property
    def key_names(self) -> tuple:
        return tuple(k.name for k in self.keys)

    def key(self, name: str) -> Key:
        for k in self.keys:
            if k.name == name:
                return k
        raise KeyError(name)

    def full(self, params: Mapping) -> dict:
        """``params`` with every left-out key at its default (None: the controller's own)."""
        out = {k.name: (None if k.default is REQUIRED else k.default) for k in self.keys}
        out.update(params)
        return out

    def make(self, plant: Plant, q_d, params: Mapping):
        """The controller from given params (defaults filled)."""
        return self.build(plant, tuple(float(v) for v in np.atleast_1d(q_d)), self.full(params))

    def check(self, plant: Plant, q_d, params: Mapping) -> int:
        """The value rules, by building what the params describe (ParameterError naming the key
        the controller refuses); returns the size of the controller state."""
        if self.state_size is not None:
            return self.state_size(plant, q_d, self.full(params))
        return len(self.make(plant, q_d, params).state_labels)

    def tuned(self, point: Mapping, plant: Plant, q_d):
        """The controller at a point of the search space."""
        if self.search is None:
            raise ParameterError("family", self.name, "this controller kind has no tuning search space")
        names = {p.name for p in self.search.parameters}
        if set(point) != names:
            raise ParameterError("params", sorted(point), f"family {self.name!r} needs exactly {sorted(names)}")
        return self.make(plant, q_d, self.search.params(dict(point), plant, tuple(q_d)))


KINDS: dict[str, ControllerKind] = {}


def register_kind(kind: ControllerKind) -> ControllerKind:
    """Make ``[controller] type = kind.name`` known to scenario files, simulate, campaigns and,
    with a search space, to the tuner and compare."""
    if not isinstance(kind, ControllerKind):
        raise TypeError(f"kind={kind!r}: must be a ControllerKind")
    KINDS[kind.name] = kind
    return kind


def get_kind(name) -> ControllerKind:
    """A kind by name (or the kind itself); ParameterError naming ``type`` otherwise."""
    if isinstance(name, ControllerKind):
        return name
    if isinstance(name, str) and name in KINDS:
        return KINDS[name]
    raise ParameterError("type", name, f"expected one of {', '.join(map(repr, KINDS))}")


def tunable() -> tuple:
    """The names of the kinds with a search space, in registry order (the default spec's families)."""
    return tuple(name for name, kind in KINDS.items() if kind.search is not None)


def read_params(kind: ControllerKind, table: Mapping, n: int, per_joint: Callable | None = None) -> dict:
    """The params of a ``[controller]`` table (without ``type``): every given key read by its
    :class:`Key`, defaults filled, required ones present. ParameterError names the key: unknown
    (saying which kinds have it), missing, or of the wrong type or shape. ``per_joint(key, value)``
    reads a per-joint value that is not a number (a URDF arm's table by joint name). None for a
    key whose default is None (the controller's own) stays None, so that params read once read
    the same again."""
    for key in table:
        if key not in kind.key_names:
            others = [f'"{k.name}"' for k in KINDS.values() if key in k.key_names]
            rule = (f"only for type = {', '.join(others)}" if others else "unknown key; expected one of ") + (
                f' (not a key of type = "{kind.name}")' if others else ", ".join(("type",) + kind.key_names)
            )
            raise ParameterError(str(key), table[key], rule)
    out = {}
    for k in kind.keys:
        if k.name in table and not (table[k.name] is None and k.default is None):
            out[k.name] = k.read(table[k.name], n, per_joint)
        elif k.default is REQUIRED:
            raise ParameterError(k.name, None, f'required for type = "{kind.name}"')
        else:
            out[k.name] = k.default
    return out


def to_toml_lines(kind: ControllerKind, params: Mapping) -> list[str]:
    """The ``[controller]`` lines that :func:`read_params` reads back as ``params`` (keys at None
    are left out: the controller's default)."""

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v + '"'
        if np.ndim(v):
            return "[" + ", ".join(value(float(x)) for x in np.asarray(v).ravel()) + "]"
        v = float(v)
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf")

    lines = [f'type = "{kind.name}"']
    for k in kind.keys:
        v = params.get(k.name)
        if v is not None:
            lines.append(f"{k.name} = {value(v)}")
    return lines
