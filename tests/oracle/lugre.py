"""LuGre friction, plain numpy, written from the model's definition (Canudas de Wit, Olsson,
Åström, Lischinsky 1995) as the task states it; independent of nlhinf.

Per joint, bristle deflection z:

    ż = v − σ0 |v| z / g(v) + w2/σ0,   g(v) = FC + (FS − FC) exp(−(v/vs)²)     (Stribeck curve)
    (w2 a friction force rate [N m/s], as for Dahl: σ0 ż gets w2)
    F = σ0 z + σ1 ż + σ2 v

The exponential update (:func:`advance`) over a time h of a step whose velocity goes from v0 to
v1 holds the mid-point velocity v̄ = (v0 + v1)/2 and the decay a = a(v̄), and solves
ż = v̄ − a z + w2 exactly:

    z(h) = e^{−ah} z0 + ∫_0^h e^{−a(h−t)} dt (v̄ + w2) = e^{−x} z0 + h φ1(x) (v̄ + w2),
    x = a h,   φ1(x) = (1 − e^{−x})/x.

Why v̄ and not v(t) itself: for w2 = 0 the bristle equation is ż = |v| (sign v − z/ζ) with
ζ = g/σ0, linear with constant coefficients in the distance travelled s = ∫|v| dt. For v linear
in t without a sign change and g constant (|v| ≫ vs) it is solved exactly by
z(h) = sign(v̄) ζ + (z0 − sign(v̄) ζ) e^{−Δs/ζ} with Δs = h|v̄|, which is the formula above
(Δs/ζ = x and sign(v̄) ζ (1 − e^{−x}) = h φ1(x) v̄). For small x, φ1 is summed from its Taylor
series Σ (−x)^k/(k+1)! until the terms drop below 1e-17 of the sum (the core uses expm1
instead): the oracle is accurate to round-off everywhere.

The friction object is duck-typed: anything with ``sigma0, sigma1, sigma2, fc, fs, vs``
(one value per joint).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["params", "stribeck", "decay", "bristle_rate", "torque", "w2_torque", "storage", "phi1", "advance"]


def params(friction):
    """(σ0, σ1, σ2, FC, FS, vs) as float arrays."""
    return tuple(
        np.asarray(getattr(friction, name), dtype=float) for name in ("sigma0", "sigma1", "sigma2", "fc", "fs", "vs")
    )


def stribeck(friction, v) -> np.ndarray:
    """g(v) = FC + (FS − FC) exp(−(v/vs)²), elementwise."""
    _, _, _, fc, fs, vs = params(friction)
    v = np.asarray(v, dtype=float)
    return fc + (fs - fc) * np.exp(-((v / vs) ** 2))


def decay(friction, v) -> np.ndarray:
    """a(v) = σ0 |v| / g(v): the rate at which z relaxes at velocity v."""
    sigma0 = params(friction)[0]
    v = np.asarray(v, dtype=float)
    return sigma0 * np.abs(v) / stribeck(friction, v)


def bristle_rate(friction, v, z, w2) -> np.ndarray:
    """ż = v − σ0 |v| z / g(v) + w2/σ0 (w2 a friction force rate [N m/s], as for Dahl)."""
    v, z, w2 = (np.asarray(a, dtype=float) for a in (v, z, w2))
    return v - decay(friction, v) * z + w2 / params(friction)[0]


def torque(friction, v, z, w2) -> np.ndarray:
    """F = σ0 z + σ1 ż + σ2 v (the bristle damping sees ż, so F depends on w2)."""
    sigma0, sigma1, sigma2 = params(friction)[:3]
    v, z = np.asarray(v, dtype=float), np.asarray(z, dtype=float)
    return sigma0 * z + sigma1 * bristle_rate(friction, v, z, w2) + sigma2 * v


def w2_torque(friction) -> np.ndarray:
    """D = ∂F/∂w2 = σ1/σ0 (through σ1 ż)."""
    return params(friction)[1] / params(friction)[0]


def w2_rate(friction) -> np.ndarray:
    """B = ∂ż/∂w2 = 1/σ0."""
    return 1.0 / params(friction)[0]


def storage(friction, z) -> float:
    """Σ σ0 z²/2, the elastic energy of the bristles."""
    sigma0 = params(friction)[0]
    z = np.asarray(z, dtype=float)
    return float(np.sum(0.5 * sigma0 * z**2))


def _series(x: float) -> float:
    """φ1(x) = Σ_{k≥0} (−x)^k / (k + 1)!, summed until the terms are negligible (0 ≤ x ≤ 1)."""
    total, term, k = 0.0, 1.0, 0
    while abs(term) >= 1e-17 * abs(total) or k == 0:
        total += term
        k += 1
        term *= -x / (k + 1)
    return total


def phi1(x: float) -> float:
    """φ1(x) = (1 − e^{−x})/x for x ≥ 0 (φ1(0) = 1), accurate to round-off."""
    x = float(x)
    if x <= 1.0:
        return _series(x)
    return (1.0 - math.exp(-x)) / x


def advance(friction, v0, v1, w2, h, z) -> np.ndarray:
    """z after a time h from z for a step whose velocity goes from v0 to v1 (w2 held): the
    exact solution of ż = v̄ − a(v̄) z + w2/σ0 with v̄ = (v0 + v1)/2 (see the module docstring)."""
    v0, v1, w2, z = (np.asarray(a, dtype=float) for a in (v0, v1, w2, z))
    h = float(h)
    v_mid = 0.5 * (v0 + v1)
    a = decay(friction, v_mid)
    out = np.empty_like(z)
    for i in range(z.size):
        x = a[i] * h
        out[i] = math.exp(-x) * z[i] + h * phi1(x) * (v_mid[i] + w2[i] / params(friction)[0][i])
    return out
