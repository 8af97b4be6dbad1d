"""nlhinf: nonlinear H∞ output-feedback regulators for manipulators with dynamic friction.

The pieces, each in its own subpackage:

- :mod:`nlhinf.models`: arms (:class:`TwoLinkArm`; :class:`UrdfArm` from a URDF file, with the
  optional Pinocchio part), friction models (:class:`DahlFriction`,
  :class:`LuGreFriction`) and the :class:`Plant` they make;
- :mod:`nlhinf.design`: the synthesis :class:`Problem`, its linearization, the Riccati equations
  (13)–(14), γ-iteration and the verified :class:`Design` (scipy);
- :mod:`nlhinf.control`: controllers backed by the C++ core (:class:`HinfRegulator` (33)–(34),
  :class:`PDGravity`), each a real-time ``step(y, dt) -> τ``;
- :mod:`nlhinf.sim`: the C++ closed loop for one run or a batch, :class:`SimulationResult`;
- :mod:`nlhinf.analysis` and :mod:`nlhinf.study`: metrics, the L2-gain check, scenarios, the
  paper's reproduction.
"""

from importlib.metadata import PackageNotFoundError, version

from .control import Controller, HinfRegulator, PDGravity
from .design import Design, GammaSearch, LinearModel, Problem, gamma_iteration, linearize, residuals_of, synthesize
from .errors import (ControllerFault, DivergenceError, GammaRangeError, GammaTooSmallError, InfeasibleProblemError,
                     ParameterError, SynthesisError)
from .models import PAPER_Q_DESIRED, DahlFriction, LuGreFriction, Plant, TwoLinkArm
from .models.urdf import UrdfArm, UrdfSupportError
from .sim import SimulationResult, simulate, simulate_batch
from .sim.limits import JointLimitError
from .study.scenario import Scenario, ScenarioError, load_scenario, paper_case

try:
    __version__ = version("nlhinf")
except PackageNotFoundError:  # a source tree used in place
    __version__ = "0+unknown"

__all__ = [
    "TwoLinkArm", "UrdfArm", "UrdfSupportError", "JointLimitError",
    "DahlFriction", "LuGreFriction", "Plant", "PAPER_Q_DESIRED",
    "Problem", "LinearModel", "linearize", "Design", "GammaSearch", "gamma_iteration", "synthesize", "residuals_of",
    "Controller", "HinfRegulator", "PDGravity",
    "SimulationResult", "simulate", "simulate_batch",
    "Scenario", "ScenarioError", "load_scenario", "paper_case",
    "ParameterError", "SynthesisError", "InfeasibleProblemError", "GammaTooSmallError", "GammaRangeError",
    "DivergenceError", "ControllerFault",
]
