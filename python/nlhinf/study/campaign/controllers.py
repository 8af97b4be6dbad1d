"""The controllers a campaign can evaluate, by the name of its ``[controller] type``.

Every controller kind of the registry (:mod:`nlhinf.control.registry`: hinf, pd_gravity, pid,
friction_observer, hinf_paper, hinf_weighted, ...) with its own keys, read as a scenario file
reads them, plus the campaign's own ``"tuned"`` (a tuner family at given or committed tuned
parameters). A campaign designs its controller once, on the nominal plant, on the machine that
starts the campaign, and sends the result — a plain picklable *recipe* — to the workers, which
build the controller from it once per process. A campaign kind is three functions:

- ``parse(table, n)``: the ``[controller]`` keys other than ``type`` (a dict), checked; raise
  :class:`CampaignError` naming ``[controller] key``;
- ``prepare(nominal, q_d, params, design)``: the recipe, where ``design`` holds the ``[design]``
  table (rho, gamma, eps, v_bar) and the campaign's ``scenario``;
- ``build(recipe)``: the :class:`nlhinf.Controller`.

A registry kind's recipe is (kind, nominal plant, q_d, params with the H∞ design made here); a
campaign-only kind is one :func:`register_controller` call (see ``tuned`` below).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ...control.base import Controller
from ...control.registry import KINDS, get_kind, read_params
from ...errors import ParameterError, SynthesisError
from ...errors import short_repr as _short
from ...models.plant import Plant
from .uncertainty import CampaignError, finite_number


@dataclass(frozen=True)
class ControllerKind:
    """How a campaign parses, designs and builds one type of controller."""

    name: str
    keys: tuple
    parse: Callable[[dict, int], dict]
    prepare: Callable[[Plant, tuple, dict, dict], dict]
    build: Callable[[dict], Controller]
    doc: str = ""


#: The campaign-only kinds (register_controller); the registry's kinds are adapted on demand.
CONTROLLERS: dict[str, ControllerKind] = {}


def register_controller(kind: ControllerKind) -> ControllerKind:
    """Make ``[controller] type = kind.name`` available to campaigns (a controller for every
    study: :func:`nlhinf.control.register_kind`)."""
    CONTROLLERS[kind.name] = kind
    return kind


def controller_kind(name, where: str = "[controller] type") -> ControllerKind:
    """The campaign kind of a ``[controller] type``: a campaign-only kind, else the registry's."""
    if isinstance(name, str) and name in CONTROLLERS:
        return CONTROLLERS[name]
    if isinstance(name, str) and name in KINDS:
        return _adapted(name)
    known = list(KINDS) + [k for k in CONTROLLERS if k not in KINDS]
    raise CampaignError(f"{where}: expected one of {', '.join(map(repr, known))}, got {_short(name)}")


# --- every kind of the controller registry -----------------------------------------------------


def _adapted(name: str) -> ControllerKind:
    kind = get_kind(name)

    def parse(table: dict, n: int) -> dict:
        try:
            return read_params(kind, table, n)
        except ParameterError as exc:
            got = "" if exc.value is None else f", got {_short(exc.value)}"
            raise CampaignError(f"[controller] {exc.name}: {exc.rule}{got}") from None

    def prepare(nominal: Plant, q_d, params: dict, design: dict) -> dict:
        params = kind.full(params)
        recipe: dict = {"kind": kind.name, "plant": nominal, "q_d": tuple(float(v) for v in q_d)}
        if kind.needs_design:
            d = design["scenario"].design()
            params["design"] = d
            recipe.update(
                gamma=float(d.gamma), rho=float(d.rho), residual_13=float(d.residual_P), residual_14=float(d.residual_Z)
            )
        recipe["params"] = params
        try:
            _registry_build(recipe)  # built here once, so a controller that fails is refused before any run
        except ParameterError as exc:
            raise CampaignError(f"[controller] {exc.name}: {exc.rule}, got {_short(exc.value)}") from None
        except SynthesisError as exc:
            raise CampaignError(f"[controller] type = {kind.name!r}: no design ({exc})") from None
        return recipe

    return ControllerKind(kind.name, kind.key_names, parse, prepare, _registry_build, kind.doc)


def _registry_build(recipe: dict) -> Controller:
    return get_kind(recipe["kind"]).make(recipe["plant"], recipe["q_d"], recipe["params"])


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
        params = {key: finite_number(value, f"[controller] params.{key}") for key, value in given.items()}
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
