"""Identification of an arm's friction and inertial parameters from its own joint log (issue 21).

One concept a module: :mod:`.log` (reading and checking logs), :mod:`.filtering` (q̇, q̈ by
zero-phase filtering), :mod:`.rigid_body` (regressors, base parameters), :mod:`.linear_fit`,
:mod:`nlhinf.models.static_friction` and :mod:`.dynamic_friction` (the friction models' torques),
:mod:`.friction_fit`, :mod:`.pipeline` (:func:`identify`), :mod:`.synthetic` (logs with known
parameters), :mod:`.excitation` (what to run on the robot: an optimized exciting trajectory),
:mod:`.outputs` (report, plot, URDF, campaign file).
"""

from .excitation import ExcitingTrajectory, FourierTrajectory, exciting_trajectory
from .log import JointLog, LogError, read_log
from .pipeline import FRICTION_MODELS, IdentifyResult, identify
from .synthetic import StaticFriction, SyntheticLog, synthetic_log

__all__ = [
    "identify",
    "IdentifyResult",
    "FRICTION_MODELS",
    "JointLog",
    "LogError",
    "read_log",
    "synthetic_log",
    "SyntheticLog",
    "StaticFriction",
    "exciting_trajectory",
    "ExcitingTrajectory",
    "FourierTrajectory",
]
