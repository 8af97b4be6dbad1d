"""Type stub of the compiled C++ core nlhinf._core (cpp/src/*.cpp).

Every argument is converted strictly (real numbers only; bool, complex, str and object values
refused with a TypeError naming the argument) and every value rule is the core's own: a broken
rule raises nlhinf.ParameterError naming the argument. Arrays are float64 numpy arrays.
"""

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

_Array = np.ndarray

# --- models -------------------------------------------------------------------------------------

class TwoLinkArm:
    def __init__(self, *, m11: float, m12: float, m22: float, b: float, g1: float, g2: float) -> None: ...
    @property
    def dof(self) -> int: ...
    m11: float
    m12: float
    m22: float
    b: float
    g1: float
    g2: float
    def mass(self, q: ArrayLike) -> _Array: ...
    def coriolis(self, q: ArrayLike, v: ArrayLike) -> _Array: ...
    def bias(self, q: ArrayLike, v: ArrayLike) -> _Array: ...
    def gravity(self, q: ArrayLike) -> _Array: ...
    def gravity_jacobian(self, q: ArrayLike) -> _Array: ...
    def potential_energy(self, q: ArrayLike) -> float: ...

class _Friction:
    @property
    def dof(self) -> int: ...
    def evaluate(self, v: ArrayLike, s: ArrayLike, w2: ArrayLike) -> tuple[_Array, _Array]: ...
    def linear_blocks(self, v_bar: ArrayLike) -> dict[str, _Array]: ...
    def stored_energy(self, s: ArrayLike) -> float: ...

class DahlFriction(_Friction):
    def __init__(self, *, fv: ArrayLike, sigma1: ArrayLike, fc: ArrayLike) -> None: ...
    @property
    def fv(self) -> _Array: ...
    @property
    def sigma1(self) -> _Array: ...
    @property
    def fc(self) -> _Array: ...

class LuGreFriction(_Friction):
    def __init__(
        self, *, sigma0: ArrayLike, sigma1: ArrayLike, sigma2: ArrayLike, fc: ArrayLike, fs: ArrayLike, vs: ArrayLike
    ) -> None: ...
    @property
    def sigma0(self) -> _Array: ...
    @property
    def sigma1(self) -> _Array: ...
    @property
    def sigma2(self) -> _Array: ...
    @property
    def fc(self) -> _Array: ...
    @property
    def fs(self) -> _Array: ...
    @property
    def vs(self) -> _Array: ...
    def advance(self, v0: ArrayLike, v1: ArrayLike, w2: ArrayLike, h: float, z: ArrayLike) -> _Array: ...

class SigmoidFriction(_Friction):
    def __init__(self, *, phi1: ArrayLike, phi2: ArrayLike, phi3: ArrayLike, fv: ArrayLike) -> None: ...
    @property
    def phi1(self) -> _Array: ...
    @property
    def phi2(self) -> _Array: ...
    @property
    def phi3(self) -> _Array: ...
    @property
    def fv(self) -> _Array: ...

class _Plant:
    @property
    def dof(self) -> int: ...
    @property
    def arm(self) -> TwoLinkArm: ...
    @property
    def torque_limit(self) -> _Array: ...
    def rhs(self, q_d: ArrayLike, x: ArrayLike, tau: ArrayLike, w: ArrayLike) -> _Array: ...
    def step(self, q_d: ArrayLike, x: ArrayLike, tau: ArrayLike, w: ArrayLike, dt: float) -> _Array: ...
    def stored_energy(self, q_d: ArrayLike, x: ArrayLike) -> float: ...

class TwoLinkDahlPlant(_Plant):
    def __init__(self, arm: TwoLinkArm, friction: DahlFriction, torque_limit: ArrayLike | None = None) -> None: ...

class TwoLinkLuGrePlant(_Plant):
    def __init__(self, arm: TwoLinkArm, friction: LuGreFriction, torque_limit: ArrayLike | None = None) -> None: ...

class TwoLinkSigmoidPlant(_Plant):
    def __init__(self, arm: TwoLinkArm, friction: SigmoidFriction, torque_limit: ArrayLike | None = None) -> None: ...

def family(friction: _Friction) -> dict[str, type]:
    """{"Plant": ..., "HinfRegulator": ..., "FrictionObserverPD": ...}: this module's classes for the
    friction model (only "Plant" for a model without a friction state)."""

# --- controllers: each a shared model and its own state (bind_controller.hpp) ---------------------

class _Controller:
    def step(self, y: ArrayLike, dt: float) -> _Array: ...
    def reset(self, y0: ArrayLike | None = None) -> None: ...
    def set_state(self, state: ArrayLike) -> None: ...
    def copy(self) -> Any: ...
    @property
    def state(self) -> _Array: ...
    @property
    def started(self) -> bool: ...
    @property
    def state_labels(self) -> list[str]: ...
    @property
    def q_d(self) -> _Array: ...
    @property
    def equilibrium_torque(self) -> _Array: ...
    state_bound: float

class _HinfRegulator(_Controller):
    def __init__(
        self,
        *,
        nominal: _Plant,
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
    @property
    def P(self) -> _Array: ...
    @property
    def Z(self) -> _Array: ...
    @property
    def gamma(self) -> float: ...
    @property
    def integral(self) -> bool: ...
    @property
    def observer_gain(self) -> _Array: ...
    @property
    def u_weight(self) -> _Array: ...
    @property
    def noise_weight(self) -> _Array: ...
    @property
    def torque_weight(self) -> _Array: ...
    @property
    def friction_weight(self) -> _Array: ...
    @property
    def torque_limit(self) -> _Array: ...
    @property
    def initial_estimate(self) -> str: ...
    @property
    def friction_compensation(self) -> bool: ...
    @property
    def anti_windup(self) -> bool: ...

class TwoLinkDahlHinfRegulator(_HinfRegulator): ...
class TwoLinkLuGreHinfRegulator(_HinfRegulator): ...

class TwoLinkPDGravity(_Controller):
    def __init__(
        self,
        *,
        arm: TwoLinkArm,
        q_d: ArrayLike,
        kp: ArrayLike,
        kd: ArrayLike,
        tf: ArrayLike,
        torque_limit: ArrayLike | None = None,
    ) -> None: ...
    @property
    def kp(self) -> _Array: ...
    @property
    def kd(self) -> _Array: ...
    @property
    def tf(self) -> _Array: ...
    @property
    def torque_limit(self) -> _Array: ...

class TwoLinkPID(_Controller):
    def __init__(
        self,
        *,
        arm: TwoLinkArm,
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
    kp: _Array
    ki: _Array
    kd: _Array
    tf: _Array
    tt: _Array
    torque_limit: _Array
    anti_windup: str
    gravity: str

class _FrictionObserverPD(_Controller):
    def __init__(
        self,
        *,
        nominal: _Plant,
        q_d: ArrayLike,
        kp: ArrayLike,
        kd: ArrayLike,
        tf: ArrayLike,
        ko: ArrayLike,
        torque_limit: ArrayLike | None = None,
    ) -> None: ...
    def estimate(self, state: ArrayLike, y: ArrayLike, dt: float) -> tuple[_Array, _Array]: ...
    kp: _Array
    kd: _Array
    tf: _Array
    ko: _Array
    torque_limit: _Array

class TwoLinkDahlFrictionObserverPD(_FrictionObserverPD): ...
class TwoLinkLuGreFrictionObserverPD(_FrictionObserverPD): ...

# --- simulation (sim/simulate.hpp, sim/batch.hpp) -----------------------------------------------

def simulate(
    plant: _Plant,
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
def check_implementation(delay: int, counts_per_rev: int, noise_rms: float, jitter: float, seed: int) -> None: ...
def simulate_batch(
    plants: Sequence[_Plant],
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
