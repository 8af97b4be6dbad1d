"""Design to a spec (issue #10): the spec, the controller families, and the tuner that searches
every family with the same optimizer, budget and spec (:func:`tune`)."""

from .families import FAMILIES, DesignContext, Family, Parameter, get_family, modal_gains, register_family
from .spec import Case, Requirements, Spec, SpecError, default_spec, load_spec, spec_from_dict, spec_to_toml
from .tune import Evaluation, TuneResult, build, evaluate, tune, tune_families

__all__ = [
    "tune",
    "evaluate",
    "build",
    "TuneResult",
    "Evaluation",
    "Spec",
    "Requirements",
    "Case",
    "SpecError",
    "default_spec",
    "load_spec",
    "spec_from_dict",
    "spec_to_toml",
    "tune_families",
    "Family",
    "Parameter",
    "DesignContext",
    "FAMILIES",
    "register_family",
    "get_family",
    "modal_gains",
]
