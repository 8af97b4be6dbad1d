"""Static friction torques as numpy functions of the joint velocity (one place for both formulas).

- Coulomb + viscous: ``τ_f = FC sign(q̇) + fv q̇``;
- the sigmoid: ``τ_f = φ1 / (1 + e^{−φ2 (q̇ + φ3)}) − φ1 / (1 + e^{−φ2 φ3}) + fv q̇`` (zero at rest;
  with φ3 = 0 it is (φ1/2) tanh(φ2 q̇ / 2) + fv q̇, so its Coulomb level is φ1/2);
- the LuGre model's steady state (sliding at constant q̇, ż = 0):
  ``τ_f = sign(q̇) (FC + (FS − FC) e^{−(q̇/vs)²}) + σ2 q̇``, used to start its dynamic fit.

Arguments broadcast (a velocity array and per-joint parameters of its last axis).
"""

from __future__ import annotations

import numpy as np


def coulomb_viscous(v, fc, fv):
    """FC sign(v) + fv v."""
    return fc * np.sign(v) + fv * v


def _logistic(x):
    # 1 / (1 + e^{-x}) without overflow for large |x|
    return 0.5 * (1.0 + np.tanh(0.5 * x))


def sigmoid(v, phi1, phi2, phi3, fv):
    """φ1 / (1 + e^{−φ2 (v + φ3)}) − φ1 / (1 + e^{−φ2 φ3}) + fv v."""
    return phi1 * (_logistic(phi2 * (v + phi3)) - _logistic(phi2 * phi3)) + fv * v


def stribeck(v, fc, fs, vs):
    """g(v) = FC + (FS − FC) e^{−(v/vs)²}, the LuGre model's sliding level."""
    return fc + (fs - fc) * np.exp(-((v / vs) ** 2))


def lugre_steady_state(v, fc, fs, vs, sigma2):
    """sign(v) g(v) + σ2 v."""
    return np.sign(v) * stribeck(v, fc, fs, vs) + sigma2 * v
