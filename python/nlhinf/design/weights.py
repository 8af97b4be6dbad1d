"""Weights of the general H∞ problem: performance output and disturbance inputs (formulation §10).

The paper's problem weighs z = [u; ρ e] and lets w = (w0, w1, w2) enter with unit weights. The
general problem built here weighs both sides, per joint (diagonal weights):

    z = [W_u u ; W_e e ; W_v v ; W_i σ],        σ = ∫ (q − q_d) dt  (integral action, W_i ≠ 0)
    y − q_d = e + W_n w0,   torque disturbance W_d w1,   friction-state disturbance W_f w2,

with w = (w0, w1, w2) of unit size. The paper's design is W_u = 1, W_e = ρ, W_v = W_i = 0 and
W_n = W_d = W_f = 1 (:class:`Weights` with its defaults). See :mod:`nlhinf.design.linearization`
for the standard form these weights are brought into.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as check
from ..errors import ParameterError

#: Largest accepted weight (and largest 1/weight for W_u, W_n and δ): beyond it a square of
#: the weight in the Riccati data is not representable sensibly.
WEIGHT_MAX = 1e100
#: Largest δ (the integrator's fictitious measurement noise): it must be small against the
#: integral it measures; beyond 1 the "exact integral" of the regulator is no longer its δ → 0 limit.
DELTA_MAX = 1.0

# name: (rule, what it is)
_RULES = {
    "u": ("positive", "control weight W_u (z_u = W_u u)"),
    "e": ("nonnegative", "position-error weight W_e (z_e = W_e (q − q_d)); None: ρ of the problem"),
    "v": ("nonnegative", "velocity weight W_v (z_v = W_v q̇)"),
    "i": ("nonnegative", "integral weight W_i (z_i = W_i ∫(q − q_d) dt)"),
    "noise": ("positive", "sensor-noise weight W_n [rad] (y = q + W_n w0)"),
    "torque": ("nonnegative", "torque-disturbance weight W_d [N m] (W_d w1)"),
    "friction": ("nonnegative", "friction-disturbance weight W_f (W_f w2)"),
}
FIELDS = tuple(_RULES)


def _checked(value, name: str, rule: str):
    """A scalar float or a tuple of floats obeying the rule (sizes are checked by the problem)."""
    where = f"weights.{name}"
    if np.ndim(value) == 0:
        x = check.positive(value, where) if rule == "positive" else check.nonnegative(value, where)
        values: tuple[float, ...] = (x,)
    else:
        arr = check.array(value, where)
        if arr.ndim != 1 or arr.size == 0:
            raise ParameterError(where, value, "must be a number or a 1-D sequence with one entry per joint")
        values = tuple(float(a) for a in arr)
        for k, a in enumerate(values):
            if rule == "positive" and not a > 0.0:
                raise ParameterError(where, value, f"every entry must be > 0 (entry {k} is {a:g})")
            if a < 0.0:
                raise ParameterError(where, value, f"every entry must be >= 0 (entry {k} is {a:g})")
    for a in values:
        if a > WEIGHT_MAX:
            raise ParameterError(where, value, f"every entry must be <= {WEIGHT_MAX:g}")
        if rule == "positive" and a < 1.0 / WEIGHT_MAX:
            raise ParameterError(where, value, f"every entry must be >= {1.0 / WEIGHT_MAX:g} (its inverse is used)")
    return values[0] if np.ndim(value) == 0 else values


@dataclass(frozen=True)
class Weights:
    """Diagonal weights of the general H∞ problem; the defaults are the paper's.

    Every weight is a number (the same for every joint) or a sequence with one entry per joint.

    Parameters
    ----------
    u : float or sequence, > 0
        W_u: z_u = W_u u. Default 1. The control law is u = −W_u⁻² g2ᵀ P ξ.
    e : float or sequence, ≥ 0, or None
        W_e: z_e = W_e (q − q_d). None (default): ρ of the :class:`~nlhinf.Problem` (the paper's
        z = [u; ρ e]).
    v : float or sequence, ≥ 0
        W_v: z_v = W_v q̇ (damping asked for explicitly). Default 0 (no such rows in z).
    i : float or sequence, ≥ 0
        W_i: z_i = W_i σ, σ = ∫(q − q_d) dt. Any entry > 0 turns on integral action on every
        joint: the synthesis state gains σ (σ̇ = e) and the regulator integrates the measured
        error y − q_d exactly. Default 0 (the paper's: no integrator).
    noise : float or sequence, > 0
        W_n [rad]: the measurement is y = q + W_n w0. Default 1 (the paper's unit weight, which
        makes the design nearly passive: formulation §10); an encoder is 1e-4 … 1e-2.
    torque : float or sequence, ≥ 0
        W_d [N m]: the torque disturbance is W_d w1. Default 1.
    friction : float or sequence, ≥ 0
        W_f: the friction-state disturbance is W_f w2. Default 1.
    delta : float, in (0, 1]
        δ: the synthesis measures σ as σ + δ w3 so that the measurement rows keep D21 D21ᵀ = I
        (the regulator itself uses the exact σ, the δ → 0 limit). Default 1e-2; used only with
        integral action.

    Raises
    ------
    ParameterError
        A weight out of its range (the message names ``weights.<field>``); the joint count is
        checked by the problem.
    TypeError
        A weight that is not a real number or sequence of them.

    Examples
    --------
    >>> import nlhinf
    >>> w = nlhinf.Weights(u=0.02, e=30.0, i=60.0, noise=1e-3, torque=1.0, friction=0.1)
    >>> problem = nlhinf.Problem(nlhinf.Plant(torque_limit=40.0), (0.1, 0.3), weights=w)
    """

    u: float | tuple = 1.0
    e: float | tuple | None = None
    v: float | tuple = 0.0
    i: float | tuple = 0.0
    noise: float | tuple = 1.0
    torque: float | tuple = 1.0
    friction: float | tuple = 1.0
    delta: float = 1e-2

    def __post_init__(self):
        for name, (rule, _) in _RULES.items():
            value = getattr(self, name)
            if name == "e" and value is None:
                continue
            object.__setattr__(self, name, _checked(value, name, rule))
        delta = check.positive(self.delta, "weights.delta")
        if delta > DELTA_MAX:
            raise ParameterError("weights.delta", delta, f"must be in (0, {DELTA_MAX:g}] (a small fictitious noise)")
        if delta < 1e-8:
            raise ParameterError(
                "weights.delta",
                delta,
                "must be >= 1e-8 (1/δ² must stay far from overflow against the other Riccati data)",
            )
        object.__setattr__(self, "delta", delta)

    @classmethod
    def paper(cls, rho: float = 1.45) -> Weights:
        """The paper's weights: W_u = 1, W_e = ρ, W_v = W_i = 0, W_n = W_d = W_f = 1."""
        return cls(e=rho)

    def to_dict(self) -> dict:
        """The weights as given (numbers or lists; e may be None)."""
        return {
            name: (list(v) if isinstance(v, tuple) else v)
            for name, v in ((f, getattr(self, f)) for f in FIELDS + ("delta",))
        }

    def resolve(self, n: int, rho: float | None) -> JointWeights:
        """Per-joint arrays for n joints, W_e = ρ where ``e`` is None."""
        arrays = {}
        for name in FIELDS:
            value = getattr(self, name)
            if name == "e" and value is None:
                if rho is None:
                    raise ParameterError("weights.e", None, "needs ρ of the problem (or give weights.e)")
                value = rho
            if isinstance(value, tuple):
                if len(value) != n:
                    raise ParameterError(
                        f"weights.{name}", value, f"must have one entry per joint ({n}), got {len(value)}"
                    )
                arr = np.array(value, dtype=np.float64)
            else:
                arr = np.full(n, float(value))
            arr.setflags(write=False)
            arrays[name] = arr
        return JointWeights(**arrays, delta=self.delta)


@dataclass(frozen=True, eq=False)
class JointWeights:
    """The weights resolved per joint (read-only arrays of n entries); see :class:`Weights`."""

    u: np.ndarray
    e: np.ndarray
    v: np.ndarray
    i: np.ndarray
    noise: np.ndarray
    torque: np.ndarray
    friction: np.ndarray
    delta: float

    @property
    def integral(self) -> bool:
        """Integral action: some W_i > 0 (then every joint has its integrator state)."""
        return bool(np.any(self.i > 0.0))

    @property
    def velocity_rows(self) -> bool:
        """z has W_v v rows: some W_v > 0."""
        return bool(np.any(self.v > 0.0))

    @property
    def paper_form(self) -> bool:
        """z = [u; ρ e] with one ρ and unit disturbance weights: the paper's problem (28)."""
        return (
            not self.integral
            and not self.velocity_rows
            and bool(np.all(self.u == 1.0))
            and bool(np.all(self.noise == 1.0))
            and bool(np.all(self.torque == 1.0))
            and bool(np.all(self.friction == 1.0))
            and bool(np.all(self.e == self.e[0]))
            and self.e[0] > 0.0
        )

    def as_dict(self) -> dict:
        return {name: getattr(self, name).tolist() for name in FIELDS} | {"delta": self.delta}

    def __repr__(self) -> str:
        parts = ", ".join(f"{k}={_compact(getattr(self, k))}" for k in FIELDS)
        return f"JointWeights({parts}, delta={self.delta:g})"


def _compact(a: np.ndarray) -> str:
    return f"{a[0]:g}" if np.all(a == a[0]) else "(" + ", ".join(f"{x:g}" for x in a) + ")"


__all__ = ["Weights", "JointWeights", "WEIGHT_MAX", "FIELDS"]
