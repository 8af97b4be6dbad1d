"""The file of tuned designs that ``nlhinf tune --out`` writes and ``nlhinf compare`` reads.

It holds, for each family, the best parameters and gains with their values, margins and binding
requirement, together with the full spec (as TOML text, so it is read back exactly) and how it
was produced (command, versions, budget, seed, time). The committed
``nlhinf/tuning/tuned_default.json`` is this file for the default spec: ``nlhinf compare`` uses it
unless told otherwise, so the comparison is reproducible without re-tuning.
"""

from __future__ import annotations

import platform
import sys
from datetime import datetime, timezone
from pathlib import Path

from .._files import read_json, shown_path
from .._validate import ANY, conform
from ..errors import short_repr as _short
from .spec import Spec, SpecError, spec_from_dict, spec_to_toml

try:  # Python ≥ 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

FORMAT = "nlhinf-tuned/1"
#: The committed tuned designs of the default spec.
DEFAULT_TUNED = Path(__file__).with_name("tuned_default.json")


def tuned_record(results, command: str) -> dict:
    """The JSON-ready record of a list of TuneResult of one spec."""
    import numpy
    import scipy

    from .._version import __version__

    if not results:
        raise SpecError("no tuned families to record")
    spec = results[0].spec
    return {
        "format": FORMAT,
        "produced_by": command,
        "date_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "versions": {
            "nlhinf": __version__,
            "numpy": numpy.__version__,
            "scipy": scipy.__version__,
            "python": sys.version.split()[0],
            "platform": platform.platform(),
        },
        "optimizer": "scipy.optimize.differential_evolution (best1bin, population 5 x dim, mutation (0.5, 1), "
        "recombination 0.7, latin hypercube init, no polish) for 70 % of the budget, then Nelder-Mead "
        "from the best point; exactly `budget` closed-loop evaluations per family, on the unit box",
        "seconds_total": round(sum(r.seconds for r in results), 2),
        "spec_toml": spec_to_toml(spec),
        "spec": spec.to_dict(),
        "families": {r.family.name: r.to_dict() for r in results},
    }


#: The shape of a family's entry: what compare reads is required, the tuner's log optional.
_ENTRY = {
    "params": {str: float},
    "meets_spec": bool,
    "binding": (str, None),
    "violated": [str],
    "values": {str: (float, None)},
    "margins": {str: (float, None)},
    "family?": str,
    "label?": str,
    "worst_run?": {str: (str, None)},
    "objective?": (float, None),
    "error?": (str, None),
    "gains?": {str: ANY},
    "evaluations?": int,
    "failed_candidates?": int,
    "budget?": int,
    "seed?": int,
    "seconds?": float,
}
#: The shape of a tuned-designs file (``spec`` is a copy of ``spec_toml``, which is what is read).
_RECORD = {
    "format": str,
    "spec_toml": str,
    "families": {str: _ENTRY},
    "spec?": {str: ANY},
    "produced_by?": str,
    "date_utc?": str,
    "versions?": {str: str},
    "optimizer?": str,
    "seconds_total?": float,
}


def load_tuned(path=None) -> tuple[Spec, dict, dict]:
    """(spec, {family: params}, the whole record) from a tuned-designs file (default: the committed one).

    The file is checked whole before use: its shape (every key compare reads, their types; no
    unknown key), its spec, every family known, and each family's parameters exactly the
    family's, each a finite number in the family's box (where the tuner searches; outside it the
    controllers the parameters derive may not exist). The record's ``spec`` is rewritten from
    ``spec_toml``.

    Raises
    ------
    SpecError
        The file is missing, not JSON, not of this format, or malformed: the message names the
        file, the key (``families.pid.params.omega``), its value and the rule.
    """
    from .families import FAMILIES

    path = DEFAULT_TUNED if path is None else Path(path)
    where = shown_path(path)
    record = read_json(path, "tuned-designs file", SpecError)
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise SpecError(f'{where}: not a tuned-designs file (expected "format": "{FORMAT}")')
    conform(record, _RECORD, SpecError, where)
    try:
        toml = tomllib.loads(record["spec_toml"])
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{where}: spec_toml: not valid TOML: {exc}") from None
    except RecursionError:
        raise SpecError(f"{where}: spec_toml: not valid TOML: nested too deeply") from None
    try:
        spec = spec_from_dict(toml, where="spec_toml")
    except SpecError as exc:  # the spec's own messages name [table] key: say which file holds it
        raise SpecError(f"{where}: spec_toml: {str(exc).removeprefix('spec_toml: ')}") from None
    record["spec"] = spec.to_dict()
    params = {}
    for name, entry in record["families"].items():
        key = f"families.{name}" if name.isidentifier() else f"families[{_short(name)}]"
        family = FAMILIES.get(name)
        if family is None:
            raise SpecError(f"{where}: {key}: unknown controller family; known: {sorted(FAMILIES)}")
        params[name] = family_params(family, entry["params"], f"{where}: {key}.params", SpecError)
    return spec, params, record


def family_params(family, given: dict, where: str, error=SpecError) -> dict:
    """A family's parameters as the user wrote them (a tuned file, a campaign's [controller]
    params), checked where the keys become parameters: exactly the family's names, each a finite
    number in the family's box (where the tuner searches; outside it the gains, filters and
    weights they derive may not exist, and an error would name those instead). ``error``
    (a FileError kind) names ``where.<key>``, the value and the box."""
    names = [p.name for p in family.parameters]
    if not isinstance(given, dict) or set(given) != set(names):
        shown = sorted(given) if isinstance(given, dict) else _short(given)
        raise error(f"{where}: has {shown}; the family's parameters are {sorted(names)}")
    for p in family.parameters:
        value = given[p.name]
        inside = False
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            try:
                inside = p.low <= float(value) <= p.high
            except OverflowError:  # an int beyond the float range
                inside = False
        if not inside:
            raise error(
                f"{where}.{p.name} = {_short(value)}: must be a number in the family's box "
                f"[{p.low:g}, {p.high:g}]{' ' + p.unit if p.unit else ''} ({p.doc or p.name})"
            )
    return {p.name: float(given[p.name]) for p in family.parameters}
