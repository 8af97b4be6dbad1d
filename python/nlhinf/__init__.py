"""nlhinf: nonlinear H∞ output-feedback regulators for manipulators with dynamic friction.

The pieces, each in its own subpackage:

- :mod:`nlhinf.models`: arms (:class:`TwoLinkArm`; :class:`UrdfArm` from a URDF file, with the
  optional Pinocchio part), friction models (:class:`DahlFriction`,
  :class:`LuGreFriction`, the stateless :class:`SigmoidFriction`) and the :class:`Plant` they make;
- :mod:`nlhinf.design`: the synthesis :class:`Problem` and its :class:`Weights`, its linearization,
  the Riccati equations (13)–(14), γ-iteration and the verified :class:`Design` (scipy);
  :func:`weighted_design` / :func:`weighted_regulator` for tuners;
- :mod:`nlhinf.control`: controllers backed by the C++ core (:class:`HinfRegulator` (33)–(34),
  :class:`PDGravity`, :class:`PID`, :class:`FrictionObserverPD`, ...), each a real-time ``step(y, dt) -> τ``,
  and the registry of controller kinds every study reads (:mod:`nlhinf.control.registry`);
- :mod:`nlhinf.sim`: the C++ closed loop for one run or a batch, :class:`SimulationResult`;
- :mod:`nlhinf.analysis` and :mod:`nlhinf.study`: metrics, the L2-gain check, scenarios, the
  paper's reproduction, the comparison with tuned baselines (:mod:`nlhinf.study.compare`),
  robustness campaigns (:mod:`nlhinf.study.campaign`);
- :mod:`nlhinf.tuning`: design to a spec (:func:`tune`), the same search for every controller family.
"""

from ._version import __version__ as __version__
from .control import *  # noqa: F403  (the controllers and their registry: nlhinf.control.__all__)
from .control import __all__ as _control_names
from .design import (
    Design,
    GammaSearch,
    LinearModel,
    Problem,
    Weights,
    gamma_iteration,
    linearize,
    residuals_of,
    synthesize,
    weighted_design,
)
from .errors import (
    ControllerFault,
    DivergenceError,
    GammaRangeError,
    GammaTooSmallError,
    InfeasibleProblemError,
    ParameterError,
    RegulatorTooFastError,
    SynthesisError,
)
from .models import PAPER_Q_DESIRED, DahlFriction, LuGreFriction, Plant, TwoLinkArm
from .models.friction import SigmoidFriction
from .models.robot_examples import RobotExample, robot_example
from .models.urdf import UrdfArm, UrdfSupportError
from .sim import Implementation, SimulationResult, simulate, simulate_batch
from .sim.limits import JointLimitError
from .study.scenario import Scenario, ScenarioError, load_scenario, paper_case
from .tuning import Spec, SpecError, TuneResult, default_spec, load_spec, tune

# isort: split
from .identify import identify as identify  # re-exported: nlhinf.identify(...) is the function
from .study.campaign import Campaign, CampaignError, Uncertain, load_campaign

__all__ = [
    "TwoLinkArm",
    "UrdfArm",
    "UrdfSupportError",
    "JointLimitError",
    "DahlFriction",
    "LuGreFriction",
    "SigmoidFriction",
    "robot_example",
    "RobotExample",
    "Plant",
    "PAPER_Q_DESIRED",
    "Problem",
    "Weights",
    "LinearModel",
    "linearize",
    "Design",
    "GammaSearch",
    "gamma_iteration",
    "synthesize",
    "residuals_of",
    "weighted_design",
    "SimulationResult",
    "simulate",
    "Implementation",
    "simulate_batch",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "paper_case",
    "tune",
    "TuneResult",
    "Spec",
    "SpecError",
    "default_spec",
    "load_spec",
    "Campaign",
    "CampaignError",
    "Uncertain",
    "load_campaign",
    "ParameterError",
    "SynthesisError",
    "InfeasibleProblemError",
    "GammaTooSmallError",
    "GammaRangeError",
    "DivergenceError",
    "ControllerFault",
    "RegulatorTooFastError",
] + list(_control_names)
