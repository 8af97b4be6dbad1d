"""Controllers: Python faces of the C++ controllers, one protocol (:class:`Controller`)."""

from .base import Controller
from .hinf import HinfRegulator
from .pd_gravity import PDGravity

__all__ = ["Controller", "HinfRegulator", "PDGravity"]
