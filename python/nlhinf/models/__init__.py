"""The plant models: arms, friction models and the plant they make."""

from .arm import TwoLinkArm
from .friction import DahlFriction, LuGreFriction
from .plant import PAPER_Q_DESIRED, Plant

__all__ = ["TwoLinkArm", "DahlFriction", "LuGreFriction", "Plant", "PAPER_Q_DESIRED"]
