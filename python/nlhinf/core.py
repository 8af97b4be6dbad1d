"""The bridge from the Python parameter objects to the compiled C++ core (``nlhinf._core``)."""

from __future__ import annotations

from . import _core
from .params import PlantParams


def core_plant(plant: PlantParams) -> "_core.TwoLinkPlant":
    """The C++ plant (2-DOF arm + viscous/Dahl friction) for these parameters."""
    if not isinstance(plant, PlantParams):
        raise TypeError(f"plant={plant!r}: must be a PlantParams")
    f = plant.friction
    return _core.TwoLinkPlant(plant.arm.as_array(), f.fv, f.sigma1, f.fc)
