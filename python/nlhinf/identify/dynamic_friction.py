"""Dahl and LuGre friction torques along a measured velocity, in numpy (for the simulation-error fits).

Both friction states obey a first-order ODE that is linear in the state once the velocity is
known (python/nlhinf/models/friction.py gives the models):

    LuGre:  ż  = q̇ − a(q̇) z,        a = σ0 |q̇| / g(q̇),   F = σ0 z + σ1 ż + σ2 q̇
    Dahl:   Ḟd = σ1 q̇ − a(q̇) Fd,    a = σ1 |q̇| / FC,     F = fv q̇ + Fd

so each step is the exact exponential update at the step's mid-point velocity v̄ (as the C++
plant does, cpp/include/nlhinf/friction/lugre.hpp): s⁺ = e^{−a h} s + h φ(a h) b v̄ with
φ(x) = (1 − e^{−x}) / x and b = 1 (LuGre) or σ1 (Dahl), stable for stiff bristles (σ0 = 1e5 at
h = 1 ms). The state starts at its sliding steady state for the first velocity.

Every parameter may carry extra trailing axes (one column per candidate parameter set), so a
fit evaluates all joints and all finite-difference perturbations in one pass over time.
"""

from __future__ import annotations

import numpy as np

from ..models.static_friction import stribeck


def _phi(x):
    small = x < 1e-8
    return np.where(small, 1.0 - 0.5 * x, -np.expm1(-x) / np.where(small, 1.0, x))


def _steps(h, v_mid):
    """The step(s) h, a number or one per step (N − 1,), against v_mid (N − 1, J, ...)."""
    h = np.asarray(h, dtype=float)
    return h if h.ndim == 0 else h.reshape((-1,) + (1,) * (v_mid.ndim - 1))


def _expand(v, params):
    """v as (N, J, 1...) against parameters of shape (J, ...)."""
    arrays = [np.asarray(p, dtype=float) for p in params]
    extra = max(a.ndim for a in arrays) - 1
    arrays = [a.reshape(a.shape + (1,) * (extra + 1 - a.ndim)) for a in arrays]
    return v.reshape(v.shape + (1,) * extra), arrays


#: Steps per block of the blocked recursion in _run, and the largest decay a·h per step used
#: in it (e^{-30} ≈ 1e-13: the state has forgotten; BLOCK·MAX_DECAY < 709 keeps e^{±} finite).
BLOCK = 20
MAX_DECAY = 30.0


def _run(x, beta, s0):
    """s_{k+1} = e^{−x_k} s_k + β_k for every k, from s_0, in blocks of BLOCK steps.

    Within a block, with D the cumulative decay from its start c, s_k = e^{−D_k} s_c +
    Σ_{c≤j<k} β_j e^{−(D_k − D_{j+1})}: a vectorized cumulative sum; only the block starts are
    advanced one after the other (N/BLOCK Python steps instead of N)."""
    steps = x.shape[0]
    blocks = -(-steps // BLOCK)
    pad = blocks * BLOCK - steps
    tail = x.shape[1:]
    x = np.minimum(x, MAX_DECAY)
    if pad:
        x = np.concatenate([x, np.zeros((pad,) + tail)])
        beta = np.concatenate([beta, np.zeros((pad,) + tail)])
    x = x.reshape((blocks, BLOCK) + tail)
    beta = beta.reshape((blocks, BLOCK) + tail)
    D = np.cumsum(x, axis=1)  # decay from the block start to the end of step j
    D_before = D - x  # ... to the start of step j
    # particular part from 0 at the block start: at the end of step k, Σ_{j≤k} β_j e^{−(D_k − D_j)}
    particular = np.exp(-D) * np.cumsum(beta * np.exp(D), axis=1)
    s = np.empty((blocks * BLOCK + 1,) + tail)
    s[0] = s0
    start = np.broadcast_to(s0, tail).copy()
    out = s[1:].reshape((blocks, BLOCK) + tail)
    for b in range(blocks):
        out[b] = np.exp(-D[b]) * start + particular[b]
        start = out[b, -1]
    del D_before
    return s[: steps + 1]


def lugre_torque(v, h, sigma0, sigma1, sigma2, fc, fs, vs):
    """LuGre friction torque along velocity samples ``v`` (N, J) at steps ``h`` (a number or
    (N − 1,) steps [s]); returns (N, J, ...)."""
    v, (sigma0, sigma1, sigma2, fc, fs, vs) = _expand(np.asarray(v, dtype=float), (sigma0, sigma1, sigma2, fc, fs, vs))
    v_mid = 0.5 * (v[:-1] + v[1:])
    h = _steps(h, v_mid)
    g_mid = stribeck(v_mid, fc, fs, vs)
    x = sigma0 * np.abs(v_mid) / g_mid * h
    beta = h * _phi(x) * v_mid
    s0 = np.sign(v[0]) * stribeck(v[0], fc, fs, vs) / sigma0 * np.ones_like(x[0])
    z = _run(x, beta, s0)
    g = stribeck(v, fc, fs, vs)
    z_dot = v - sigma0 * np.abs(v) * z / g
    return sigma0 * z + sigma1 * z_dot + sigma2 * v


def dahl_torque(v, h, fv, sigma1, fc):
    """Viscous + Dahl friction torque along velocity samples ``v`` (N, J) at steps ``h`` (a number
    or (N − 1,) steps [s]); returns (N, J, ...)."""
    v, (fv, sigma1, fc) = _expand(np.asarray(v, dtype=float), (fv, sigma1, fc))
    v_mid = 0.5 * (v[:-1] + v[1:])
    h = _steps(h, v_mid)
    x = sigma1 * np.abs(v_mid) / fc * h
    beta = h * _phi(x) * sigma1 * v_mid
    s0 = np.sign(v[0]) * fc * np.ones_like(x[0])
    return fv * v + _run(x, beta, s0)
