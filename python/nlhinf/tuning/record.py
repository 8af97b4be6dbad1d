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

from .._files import read_json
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

    from .. import __version__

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


def load_tuned(path=None) -> tuple[Spec, dict, dict]:
    """(spec, {family: params}, the whole record) from a tuned-designs file (default: the committed one).

    Raises
    ------
    SpecError
        The file is missing, not JSON, not of this format, or its spec is malformed.
    """
    path = DEFAULT_TUNED if path is None else Path(path)
    record = read_json(path, "tuned-designs file", SpecError)
    if not isinstance(record, dict) or record.get("format") != FORMAT:
        raise SpecError(f'{path}: not a tuned-designs file (expected "format": "{FORMAT}")')
    try:
        spec = spec_from_dict(tomllib.loads(record["spec_toml"]), where=f"{path}: spec")
        families = record["families"]
        params = {name: dict(entry["params"]) for name, entry in families.items()}
    except (KeyError, TypeError, AttributeError, tomllib.TOMLDecodeError) as exc:
        raise SpecError(f"{path}: malformed tuned-designs file ({type(exc).__name__}: {exc})") from None
    for name, p in params.items():
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p.values()):
            raise SpecError(f"{path}: family {name!r}: parameters must be numbers")
    return spec, params, record
