"""Controllers: Python faces of the C++ controllers, one protocol (:class:`Controller`), and the
registry of controller kinds that files, the tuner, compare and campaigns read
(:mod:`nlhinf.control.registry`). Importing this package registers every kind; the order of the
imports is the registry's order (the default spec's families, compare's baselines)."""

# isort: off
from .base import Controller
from .pd_gravity import PDGravity
from .pid import PID
from .friction_observer import FrictionObserverPD
from .hinf import HinfRegulator
from .hinf_kinds import weighted_regulator  # (importing hinf_kinds registers hinf, hinf_paper, hinf_weighted)
from .adrc import ADRC
from .registry import KINDS, ControllerKind, get_kind, register_kind
from .tracking import Move, Tracking  # not a kind: wraps any of them for a point-to-point move

# isort: on

__all__ = [
    "Controller",
    "HinfRegulator",
    "PDGravity",
    "PID",
    "FrictionObserverPD",
    "ADRC",
    "Move",
    "Tracking",
    "KINDS",
    "ControllerKind",
    "get_kind",
    "register_kind",
    "weighted_regulator",
]
