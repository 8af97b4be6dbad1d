"""Type stub of the optional compiled module nlhinf._urdf (cpp/src/urdf/bind_urdf.cpp).

Arms read from URDF files with Pinocchio's dynamics, their plants (Dahl or LuGre friction per
joint, nlhinf._core's friction classes) and the controllers and simulator of nlhinf._core for a
run-time joint count n. Arguments are converted and checked as in nlhinf._core (see its stub).
Imported by nlhinf.models.urdf.urdf_module(), which says how to install it when it is missing.
"""

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from ._core import DahlFriction, LuGreFriction, SigmoidFriction, _Controller, _Friction

_Array = np.ndarray

class UrdfArm:
    def __init__(
        self,
        *,
        path: str,
        joints: Sequence[str],
        locked: Sequence[tuple[str, float]],
        gravity: ArrayLike,
        inertia_scale: ArrayLike | None = None,
    ) -> None: ...
    dof: int
    joint_names: list[str]
    continuous: list[bool]
    lower_limit: _Array
    upper_limit: _Array
    effort_limit: _Array
    velocity_limit: _Array
    damping: _Array
    coulomb_friction: _Array
    gravity_vector: _Array
    body_masses: _Array
    def mass(self, q: ArrayLike) -> _Array: ...
    def coriolis(self, q: ArrayLike, v: ArrayLike) -> _Array: ...
    def gravity(self, q: ArrayLike) -> _Array: ...
    def bias(self, q: ArrayLike, v: ArrayLike) -> _Array: ...
    def gravity_jacobian(self, q: ArrayLike) -> _Array: ...
    def potential_energy(self, q: ArrayLike) -> float: ...

class _UrdfPlant:
    arm: UrdfArm
    dof: int
    torque_limit: _Array
    def rhs(self, q_d: ArrayLike, x: ArrayLike, tau: ArrayLike, w: ArrayLike) -> _Array: ...
    def step(self, q_d: ArrayLike, x: ArrayLike, tau: ArrayLike, w: ArrayLike, dt: float) -> _Array: ...
    def stored_energy(self, q_d: ArrayLike, x: ArrayLike) -> float: ...

class UrdfDahlPlant(_UrdfPlant):
    def __init__(self, arm: UrdfArm, friction: DahlFriction, torque_limit: ArrayLike | None = None) -> None: ...

class UrdfLuGrePlant(_UrdfPlant):
    def __init__(self, arm: UrdfArm, friction: LuGreFriction, torque_limit: ArrayLike | None = None) -> None: ...

class UrdfSigmoidPlant(_UrdfPlant):
    def __init__(self, arm: UrdfArm, friction: SigmoidFriction, torque_limit: ArrayLike | None = None) -> None: ...

class _UrdfHinfRegulator(_Controller):
    def __init__(
        self,
        *,
        nominal: _UrdfPlant,
        P: ArrayLike,
        Z: ArrayLike,
        gamma: float,
        q_d: ArrayLike,
        u_weight: ArrayLike | None = None,
        noise_weight: ArrayLike | None = None,
        torque_weight: ArrayLike | None = None,
        friction_weight: ArrayLike | None = None,
        torque_limit: ArrayLike | None = None,
        initial_estimate: Literal["zero", "measurement"] = "zero",
        friction_compensation: bool = False,
        anti_windup: bool = True,
    ) -> None: ...
    def rhs(self, xi: ArrayLike, y: ArrayLike) -> _Array: ...
    def control(self, xi: ArrayLike) -> _Array: ...
    def torque(self, xi: ArrayLike) -> _Array: ...
    P: _Array
    Z: _Array
    gamma: float
    integral: bool
    observer_gain: _Array
    torque_limit: _Array

class UrdfDahlHinfRegulator(_UrdfHinfRegulator): ...
class UrdfLuGreHinfRegulator(_UrdfHinfRegulator): ...

class UrdfPDGravity(_Controller):
    def __init__(
        self,
        *,
        arm: UrdfArm,
        q_d: ArrayLike,
        kp: ArrayLike,
        kd: ArrayLike,
        tf: ArrayLike,
        torque_limit: ArrayLike | None = None,
    ) -> None: ...
    kp: _Array
    kd: _Array
    tf: _Array
    torque_limit: _Array

class UrdfPID(_Controller):
    def __init__(
        self,
        *,
        arm: UrdfArm,
        q_d: ArrayLike,
        kp: ArrayLike,
        ki: ArrayLike,
        kd: ArrayLike,
        tf: ArrayLike,
        torque_limit: ArrayLike | None = None,
        anti_windup: str = "back_calculation",
        tt: ArrayLike | None = None,
        gravity: str = "measured",
    ) -> None: ...

class _UrdfFrictionObserverPD(_Controller):
    def __init__(
        self,
        *,
        nominal: _UrdfPlant,
        q_d: ArrayLike,
        kp: ArrayLike,
        kd: ArrayLike,
        tf: ArrayLike,
        ko: ArrayLike,
        torque_limit: ArrayLike | None = None,
    ) -> None: ...
    def estimate(self, state: ArrayLike, y: ArrayLike, dt: float) -> tuple[_Array, _Array]: ...

class UrdfDahlFrictionObserverPD(_UrdfFrictionObserverPD): ...
class UrdfLuGreFrictionObserverPD(_UrdfFrictionObserverPD): ...

def family(friction: _Friction) -> dict[str, type]:
    """As nlhinf._core.family, for a URDF arm's classes."""

def simulate(
    plant: _UrdfPlant,
    controller: _Controller,
    x0: ArrayLike,
    dt: float,
    steps: int,
    control_every: int = 1,
    disturbance: ArrayLike | None = None,
    state_bound: float = 1e6,
    controller_state0: ArrayLike | None = None,
    implementation: tuple[int, int, float, float, int] | None = None,
) -> dict[str, _Array]: ...
def simulate_batch(
    plants: Sequence[_UrdfPlant],
    controller: _Controller,
    x0: ArrayLike,
    dt: float,
    steps: int,
    control_every: int = 1,
    disturbances: Sequence[ArrayLike | None] | None = None,
    state_bound: float = 1e6,
    threads: int = 0,
    controller_state0: ArrayLike | None = None,
    implementation: tuple[int, int, float, float, int] | None = None,
    seeds: Sequence[int] | None = None,
) -> dict[str, Any]: ...
