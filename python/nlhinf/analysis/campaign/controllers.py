"""The controllers a campaign can evaluate, by the name of its ``[controller] type``.

A campaign designs its controller once, on the nominal plant, on the machine that starts the
campaign (the H∞ synthesis), and sends the result — a plain picklable *recipe* — to the workers,
which build the controller from it once per process. A kind is three functions:

- ``parse(table, n)``: the ``[controller]`` keys other than ``type`` (a dict), checked; raise
  :class:`CampaignError` naming ``[controller] key``;
- ``prepare(nominal, q_d, params, design)``: the recipe (e.g. P, Z of the H∞ design), where
  ``design`` holds the ``[design]`` table (rho, gamma, eps, v_bar);
- ``build(recipe)``: the :class:`nlhinf.Controller`.

Adding a controller is one :func:`register_controller` call (see the three below).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ...control.base import Controller
from ...control.hinf import HinfRegulator
from ...control.pd_gravity import PDGravity
from ...errors import ParameterError, SynthesisError, _short
from ...models.plant import Plant
from .uncertainty import CampaignError, _finite


@dataclass(frozen=True)
class ControllerKind:
    """How a campaign parses, designs and builds one type of controller."""

    name: str
    keys: tuple
    parse: Callable[[dict, int], dict]
    prepare: Callable[[Plant, tuple, dict, dict], dict]
    build: Callable[[dict], Controller]
    doc: str = ""


CONTROLLERS: dict[str, ControllerKind] = {}


def register_controller(kind: ControllerKind) -> ControllerKind:
    """Make ``[controller] type = kind.name`` available to campaigns."""
    CONTROLLERS[kind.name] = kind
    return kind


def controller_kind(name, where: str = "[controller] type") -> ControllerKind:
    if name not in CONTROLLERS:
        raise CampaignError(f"{where}: expected one of {', '.join(map(repr, CONTROLLERS))}, got {_short(name)}")
    return CONTROLLERS[name]


def _gain(table: dict, key: str, n: int, default=None, positive: bool = False):
    if key not in table:
        if default is None:
            raise CampaignError(f"[controller] {key}: required for this controller type")
        return default
    value = table[key]
    where = f"[controller] {key}"
    if isinstance(value, list):
        if len(value) != n:
            raise CampaignError(f"{where}: expected a number or a list of {n} numbers, got {_short(value)}")
        out = tuple(_finite(v, f"{where}[{i}]") for i, v in enumerate(value))
    else:
        out = (_finite(value, where),) * n
    for v in out:
        if v < 0 or (positive and v == 0):
            raise CampaignError(f"{where}: must be {'> 0' if positive else '>= 0'}, got {_short(value)}")
    return out


# --- the paper's H∞ regulator, designed from [design] -------------------------------------------


def _hinf_parse(table: dict, n: int) -> dict:
    return {}


def _hinf_prepare(nominal: Plant, q_d, params: dict, design: dict) -> dict:
    from ...design.problem import Problem

    problem = Problem(nominal, q_d, rho=design["rho"], eps=design["eps"], v_bar=design["v_bar"])
    d = problem.synthesize(design["gamma"])
    return {
        "plant": nominal,
        "q_d": tuple(float(v) for v in q_d),
        "P": np.array(d.P),
        "Z": np.array(d.Z),
        "gamma": float(d.gamma),
        "rho": float(d.rho),
        "residual_13": float(d.residual_P),
        "residual_14": float(d.residual_Z),
    }


def _hinf_build(recipe: dict) -> Controller:
    reg = HinfRegulator.from_matrices(recipe["plant"], recipe["q_d"], recipe["P"], recipe["Z"], recipe["gamma"])
    reg.rho = recipe["rho"]
    return reg


register_controller(
    ControllerKind(
        "hinf",
        (),
        _hinf_parse,
        _hinf_prepare,
        _hinf_build,
        "the paper's nonlinear H∞ regulator (33)-(34), synthesized at [design] gamma on the nominal plant",
    )
)


# --- PD + gravity compensation ----------------------------------------------------------------------


def _pd_parse(table: dict, n: int) -> dict:
    return {"kp": _gain(table, "kp", n), "kd": _gain(table, "kd", n), "tf": _gain(table, "tf", n, (0.01,) * n, True)}


def _pd_prepare(nominal: Plant, q_d, params: dict, design: dict) -> dict:
    recipe = {"plant": nominal, "q_d": tuple(float(v) for v in q_d), **params}
    try:
        _pd_build(recipe)
    except ParameterError as exc:
        raise CampaignError(f"[controller] {exc.name}: {exc.rule}, got {_short(exc.value)}") from None
    return recipe


def _pd_build(recipe: dict) -> Controller:
    return PDGravity(recipe["plant"], recipe["q_d"], kp=recipe["kp"], kd=recipe["kd"], tf=recipe["tf"])


register_controller(
    ControllerKind(
        "pd_gravity",
        ("kp", "kd", "tf"),
        _pd_parse,
        _pd_prepare,
        _pd_build,
        "PD + gravity compensation from y (kp, kd per joint or one for all; tf the derivative filter, 0.01 s)",
    )
)


# --- any tuner family (nlhinf.tuning): the tuned weighted H∞ design, PID, ... --------------------


def _tuned_parse(table: dict, n: int) -> dict:
    from ...tuning import get_family
    from ...tuning.record import load_tuned

    name = table.get("family")
    if not isinstance(name, str):
        raise CampaignError(
            f'[controller] family: required for type = "tuned" (a tuner family name), got {_short(name)}'
        )
    try:
        family = get_family(name)
    except ParameterError as exc:
        raise CampaignError(f"[controller] family: {exc.rule}, got {_short(name)}") from None
    if "params" in table:
        given = table["params"]
        if not isinstance(given, dict):
            raise CampaignError(
                f"[controller] params: expected a table of {family.name}'s parameters, got {_short(given)}"
            )
        params = {key: _finite(value, f"[controller] params.{key}") for key, value in given.items()}
    else:  # the committed design of the default spec (nlhinf tune --out python/nlhinf/tuning/tuned_default.json)
        _, tuned, _ = load_tuned()
        if family.name not in tuned:
            raise CampaignError(f"[controller] params: required: the committed tuned designs have no {family.name!r}")
        params = dict(tuned[family.name])
    names = sorted(p.name for p in family.parameters)
    if sorted(params) != names:
        raise CampaignError(
            f"[controller] params: family {family.name!r} needs exactly {', '.join(names)}, got "
            f"{_short(sorted(params))}"
        )
    from ...tuning.record import family_params  # the keys as written, in the family's box (issue #23)

    return {"family": family.name, "params": family_params(family, params, "[controller] params", CampaignError)}


def _tuned_prepare(nominal: Plant, q_d, params: dict, design: dict) -> dict:
    recipe = {"plant": nominal, "q_d": tuple(float(v) for v in q_d), **params}
    try:
        _tuned_build(recipe)  # designed here once, so a design that fails is refused before any run
    except (ParameterError, SynthesisError) as exc:
        raise CampaignError(f"[controller] params: {exc}") from None
    return recipe


def _tuned_build(recipe: dict) -> Controller:
    from ...tuning import get_family
    from ...tuning.families import DesignContext

    return get_family(recipe["family"]).make(recipe["params"], DesignContext(recipe["plant"], recipe["q_d"]))


register_controller(
    ControllerKind(
        "tuned",
        ("family", "params"),
        _tuned_parse,
        _tuned_prepare,
        _tuned_build,
        "a tuner family's controller (nlhinf.tuning: hinf_weighted, hinf_paper, pid, pd_gravity, friction_observer) "
        "built on the nominal plant from [controller] params, by default the committed tuned design",
    )
)
