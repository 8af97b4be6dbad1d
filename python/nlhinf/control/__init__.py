"""Controllers: Python faces of the C++ controllers, one protocol (:class:`Controller`)."""

from .base import Controller
from .friction_observer import FrictionObserverPD
from .hinf import HinfRegulator
from .pd_gravity import PDGravity
from .pid import PID

__all__ = ["Controller", "HinfRegulator", "PDGravity", "PID", "FrictionObserverPD"]
