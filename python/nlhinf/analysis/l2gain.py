"""The L2-gain claim (3), checked honestly (formulation §9).

Two views:
- linear: the H∞ norm of the linearized closed loop w → z (plant + observer-controller), on the
  synthesis model (with the Dahl leak, what γ bounds) and on the true linearization (no leak,
  the regulator's own linearization). The true one has n poles at s = 0 (the conserved Dahl
  quantity F − σ1 e integrates w2), so its norm from w2 is infinite; from (w0, w1) it is finite
  and computed on the invariant subspace where that mode is absent.
- nonlinear: the C++ closed loop started at the equilibrium x = 0, ξ = 0 (q = q_d) and driven by
  finite-energy disturbances; the ratio √(∫|z|²/∫|w|²) over the run is compared with γ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, signal

from ..control.hinf import HinfRegulator
from ..design.hinf import closed_loop_matrix
from ..models.plant import Plant
from ..sim.result import energy_ratio, held_energy
from ..sim.simulate import simulate


@dataclass(frozen=True)
class LinearLoop:
    """ẋ = A x + B w, z = C x of the linearized closed loop with states (x, ξ)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray


def linear_closed_loop(design, literal: bool = False) -> LinearLoop:
    """The linearized closed loop (x, ξ) from w = (w0, w1, w2) to z = [u; ρ e].

    Parameters
    ----------
    design : Design
        A synthesis result.
    literal : bool
        Use the leak-free A1 (the true plant's and the regulator's linearization) instead of
        the synthesis model.
    """
    m = design.model
    A = np.array(m.A1_literal if literal else m.A1)
    B1 = np.array(m.B1_literal if literal else m.B1)
    P, Z = design.P, design.Z
    A_cl = closed_loop_matrix(A, B1, m.B2, m.C2, P, Z, design.gamma)
    B_cl = np.vstack([B1, Z @ m.C2.T @ m.D21])
    C_cl = np.hstack([m.C1, -m.D12 @ m.B2.T @ P])
    return LinearLoop(A_cl, B_cl, C_cl)


def without_conserved_dahl_mode(loop: LinearLoop, design, inputs) -> LinearLoop:
    """Restrict the literal loop to ker ℓ, ℓ = [−k, 0, I, 0] (k = ∂ṡ/∂v, σ1 for Dahl): the
    A-invariant subspace that holds every response to inputs ℓ annihilates (w0, w1); exact for those inputs."""
    n = design.model.dof
    sigma1 = np.array(design.model.friction_rate_v)
    ell = np.zeros((n, loop.A.shape[0]))
    ell[:, :n] = -np.diag(sigma1)
    ell[:, 2 * n : 3 * n] = np.eye(n)
    B = loop.B[:, inputs]
    if np.max(np.abs(ell @ B)) > 1e-12 or np.max(np.abs(ell @ loop.A)) > 1e-9 * np.linalg.norm(loop.A):
        raise ValueError("inputs: they drive the conserved Dahl quantity; the restriction would not be exact")
    _, _, vt = np.linalg.svd(ell)
    V = vt[n:].T  # orthonormal basis of ker ℓ
    return LinearLoop(V.T @ loop.A @ V, V.T @ B, loop.C @ V)


@dataclass(frozen=True)
class HinfNorm:
    """‖G‖∞ with the frequency [rad/s] and input direction where it is reached."""

    value: float
    frequency: float
    direction: np.ndarray
    stable: bool


def hinf_norm(loop: LinearLoop, inputs=None, w_min: float = 1e-4, w_max: float = 1e4, points: int = 1500) -> HinfNorm:
    """H∞ norm of C (sI − A)⁻¹ B by a log-frequency sweep refined by a bounded 1-D search.

    Returns value = inf (stable = False) if A is not Hurwitz. The sweep is checked against
    SLICOT's ab13dd in the tests.
    """
    B = loop.B if inputs is None else loop.B[:, inputs]
    eig = np.linalg.eigvals(loop.A)
    if np.max(eig.real) >= -1e-9 * max(1.0, np.max(np.abs(eig))):
        return HinfNorm(float("inf"), 0.0, np.zeros(B.shape[1]), False)
    eye = np.eye(loop.A.shape[0])

    def gain(w):
        G = loop.C @ np.linalg.solve(1j * w * eye - loop.A, B)
        return np.linalg.svd(G, compute_uv=False)[0]

    freqs = np.concatenate([[0.0], np.logspace(np.log10(w_min), np.log10(w_max), points)])
    # also sample at the lightly damped modes' natural frequencies, where peaks sit
    freqs = np.sort(np.concatenate([freqs, np.abs(eig.imag[eig.imag > 0])]))
    gains = np.array([gain(w) for w in freqs])
    k = int(np.argmax(gains))
    best_w, best = freqs[k], gains[k]
    if 0 < k < len(freqs) - 1 and freqs[k - 1] > 0:
        res = optimize.minimize_scalar(
            lambda lw: -gain(np.exp(lw)),
            bounds=(np.log(freqs[k - 1]), np.log(freqs[k + 1])),
            method="bounded",
            options={"xatol": 1e-10},
        )
        if -res.fun > best:
            best_w, best = float(np.exp(res.x)), float(-res.fun)
    G = loop.C @ np.linalg.solve(1j * best_w * eye - loop.A, B)
    _, _, vh = np.linalg.svd(G)
    return HinfNorm(float(best), float(best_w), vh[0].conj(), True)


def peak_of_true_loop(design) -> HinfNorm:
    """Peak of the true linearization from (w0, w1), the channels where it is finite; the
    direction is padded with zeros for w2 (6 entries)."""
    n = design.model.dof
    inputs = slice(0, 2 * n)
    reduced = without_conserved_dahl_mode(linear_closed_loop(design, literal=True), design, inputs)
    peak = hinf_norm(reduced)
    return HinfNorm(peak.value, peak.frequency, np.concatenate([peak.direction, np.zeros(n)]), peak.stable)


# ------------------------------------------------------------------------- nonlinear experiment


@dataclass(frozen=True)
class Experiment:
    name: str
    ratio: float
    energy_w: float
    energy_z: float
    horizon: float


def disturbance_set(
    dt: float,
    steps: int,
    n: int,
    amplitude: float,
    seed: int,
    *,
    frequencies,
    noise_cutoff_hz: float,
    direction=None,
    periods: float | None = None,
) -> dict:
    """The L2 experiment set: finite-energy disturbances w = (w0, w1, w2) of an n-joint plant,
    rows held over each of ``steps`` steps of ``dt``, every study's one definition (formulation §9).

    - ``pulse w0``, ``pulse w1``, ``pulse w2``, ``pulse all``: ``amplitude`` on that channel group
      for the first min(2 s, T/4);
    - ``sinusoid {f} rad/s`` for each of ``frequencies``: amplitude·√(3n)·sin(f t) along the unit
      ``direction`` (default (1, …, 1)/√(3n); a complex one contributes its real part);
    - ``band-limited noise (seed {seed})``: white noise through a 4th-order Butterworth low-pass at
      ``noise_cutoff_hz`` (normalized to Nyquist, kept in [1e-4, 0.9]), scaled to rms ``amplitude``.

    Sinusoids and noise are on for the first T/2, or for ``periods`` periods of the lowest
    frequency when that is shorter (T = steps·dt).
    """
    nw = 3 * n
    t = np.arange(steps) * dt
    on = t < min(2.0, max(t[-1], dt) / 4) if steps else t
    out = {}
    for name, cols in (
        ("pulse w0", slice(0, n)),
        ("pulse w1", slice(n, 2 * n)),
        ("pulse w2", slice(2 * n, nw)),
        ("pulse all", slice(0, nw)),
    ):
        w = np.zeros((steps, nw))
        w[on, cols] = amplitude
        out[name] = w
    duration = t[-1] / 2 if steps else 0.0
    if periods is not None:
        duration = min(periods * 2 * np.pi / max(min(frequencies), 1e-3), duration)
    window = t < duration
    d = np.ones(nw) if direction is None else np.real(np.asarray(direction))
    d = d / (np.linalg.norm(d) or 1.0)
    for f in frequencies:
        out[f"sinusoid {f:.3g} rad/s"] = amplitude * np.sqrt(nw) * np.outer(np.sin(f * t) * window, d)
    rng = np.random.default_rng(seed)
    b, a = signal.butter(4, min(0.9, max(1e-4, 2 * noise_cutoff_hz * dt)))
    noise = signal.lfilter(b, a, rng.standard_normal((steps, nw)), axis=0)
    noise *= amplitude / (np.std(noise) or 1.0)
    out[f"band-limited noise (seed {seed})"] = noise * window[:, None]
    return out


def paper_disturbances(dt: float, steps: int, peak: HinfNorm, amplitude: float, seed: int) -> dict:
    """The paper study's L2 set: one sinusoid at the peak frequency of the true loop in its worst
    input direction, and noise cut off at 4× that frequency, both for 20 periods (at most T/2)."""
    n = len(peak.direction) // 3
    return disturbance_set(
        dt,
        steps,
        n,
        amplitude,
        seed,
        frequencies=(peak.frequency,),
        noise_cutoff_hz=4 * peak.frequency / (2 * np.pi),
        direction=peak.direction,
        periods=20.0,
    )


def empirical_l2(
    design,
    plant: Plant | None = None,
    *,
    horizon: float = 60.0,
    dt: float = 1e-3,
    amplitude: float = 0.05,
    seed: int = 0,
    peak: HinfNorm | None = None,
) -> list[Experiment]:
    """√(∫|z|²/∫|w|²) of the nonlinear C++ loop from the equilibrium (q = q_d, ξ = 0) for the
    disturbances of :func:`paper_disturbances`."""
    plant = design.plant if plant is None else plant
    reg = HinfRegulator(design)
    steps = int(round(horizon / dt))
    if peak is None:
        peak = peak_of_true_loop(design)
    out = []
    for name, w in paper_disturbances(dt, steps, peak, amplitude, seed).items():
        run = simulate(plant, reg, horizon=horizon, dt=dt, q0=np.asarray(design.q_d), disturbance=w)
        ez, ew = float(held_energy(run.z, dt)), float(held_energy(run.w, dt))
        out.append(Experiment(name, energy_ratio(ez, ew), ew, ez, horizon))
    return out
