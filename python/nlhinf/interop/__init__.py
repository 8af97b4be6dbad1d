"""Interoperability with other control libraries.

:mod:`nlhinf.interop.python_control`: the linearization, the standard-form generalized plant,
the linearized regulator and the linear closed loop as ``control.StateSpace`` objects with named
signals (python-control ≥ 0.9.4, an optional dependency: ``pip install control``).
"""

from .python_control import closed_loop, generalized_plant, plant, regulator

__all__ = ["plant", "generalized_plant", "regulator", "closed_loop"]
