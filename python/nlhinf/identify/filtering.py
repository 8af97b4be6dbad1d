"""q̇ and q̈ from a joint log by non-causal (zero-phase) filtering on a uniform resample.

The choice, and why:

1. **Uniform resample** at the log's median step by linear interpolation of q and q̇ (if
   logged), for the filter; its results are interpolated back to the log's own time stamps,
   where τ was measured (time stamps with jitter are the true sample times). The interpolation
   error of q is ≤ h² max|q̈| / 8 (1e-6 rad for h = 1 ms and q̈ = 8 rad/s²), below the 1e-4 rad
   encoder noise.
2. **Zero-phase Butterworth** (order 4, applied forward and backward by
   ``scipy.signal.sosfiltfilt``, so an effective order 8 with no phase lag) on q (or on the
   logged q̇), then central differences (``numpy.gradient``): q̇ = Dq_f, q̈ = D²q_f. A causal
   filter's lag would bias every inertial parameter; the zero-phase filter has none.
3. **Cut-off** ``cutoff`` (default 5 Hz): above the content of an exciting trajectory (a
   Fourier series up to ~1–2 Hz keeps |H|² ≥ 1 − (2/5)⁸ ≈ 0.9993 of it), low enough that
   encoder noise σ_q differentiated twice stays small: q̈'s noise is about
   σ_q (2π f_c)² √(2 f_c h) ≈ 0.01 rad/s² for σ_q = 1e-4 rad, f_c = 5 Hz, h = 1 ms.
   The torque is NOT filtered: its noise is the fit's noise (white, unbiased), and a friction
   torque that switches at a velocity reversal must keep its edge for the dynamic models.
4. **Edges** trimmed by ``6 / cutoff`` seconds at each end: the padding at the ends (odd
   extension) keeps q and q̇ continuous but flips q̈, and the filter's slowest pole (damping
   0.38 of the 4th-order Butterworth) forgets that jump with a time constant 1/(0.38·2π f_c)
   (84 ms at 5 Hz); 6/f_c is 14 of them (e^{-14} ≈ 1e-6 of the jump).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from .log import JointLog, LogError

#: Default cut-off of the derivative filter [Hz].
CUTOFF = 5.0
#: Order of the Butterworth filter (applied twice by sosfiltfilt).
ORDER = 4
#: Seconds × cut-off [Hz] trimmed at each end of the log (see 4. above).
EDGE_TRIM = 6.0


@dataclass(frozen=True)
class Derivatives:
    """A log with filtered derivatives at its own time stamps (every array has N rows).

    Attributes
    ----------
    t : ndarray, shape (N,)
        The log's own time stamps (non-uniform), the filter's edges trimmed.
    q, dq, ddq : ndarray, shape (N, n)
        Filtered position, velocity and acceleration.
    tau : ndarray, shape (N, n)
        The measured torque (neither filtered nor resampled).
    step : float
        The median step [s] (the filter's grid).
    cutoff : float
        The filter's cut-off [Hz].
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    step: float
    cutoff: float

    def part(self, index) -> Derivatives:
        """The rows ``index`` (a slice or mask)."""
        return Derivatives(
            self.t[index], self.q[index], self.dq[index], self.ddq[index], self.tau[index], self.step, self.cutoff
        )


def _resample(t_grid: np.ndarray, t: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.column_stack([np.interp(t_grid, t, x[:, k]) for k in range(x.shape[1])])


def derivatives(log: JointLog, cutoff: float = CUTOFF) -> Derivatives:
    """Resample ``log`` uniformly and differentiate its positions (see the module docstring).

    Parameters
    ----------
    log : JointLog
    cutoff : float
        Cut-off [Hz] of the zero-phase Butterworth filter, 0 < cutoff < a quarter of the
        sampling rate.

    Returns
    -------
    Derivatives

    Raises
    ------
    LogError
        A cut-off the sampling rate cannot carry, or a log too short for its edge trims.
    """
    h = log.median_step
    rate = 1.0 / h
    if not (np.isfinite(cutoff) and 0.0 < cutoff < rate / 4.0):
        raise LogError("cutoff", cutoff, f"must be > 0 and below a quarter of the sampling rate ({rate / 4.0:.4g} Hz)")
    n_grid = int(np.floor((log.t[-1] - log.t[0]) / h)) + 1
    t_grid = log.t[0] + h * np.arange(n_grid)
    sos = signal.butter(ORDER, cutoff, fs=rate, output="sos")
    source = log.dq if log.dq is not None else log.q
    filtered = signal.sosfiltfilt(sos, _resample(t_grid, log.t, source), axis=0)
    if log.dq is None:
        q = filtered
        dq = np.gradient(q, h, axis=0)
    else:  # a logged velocity: filtered itself (no double differentiation of q), q from its log
        dq = filtered
        q = signal.sosfiltfilt(sos, _resample(t_grid, log.t, log.q), axis=0)
    ddq = np.gradient(dq, h, axis=0)
    trim = int(np.ceil(EDGE_TRIM / cutoff / h))
    if n_grid - 2 * trim < 100:
        raise LogError(
            "log",
            log.source,
            f"lasts {log.t[-1] - log.t[0]:.4g} s: too short for the filter's edge trims of {trim * h:.3g} s",
        )
    # back at the log's own time stamps, where τ was measured: the filtered signals are smooth, so
    # linear interpolation costs ≤ h²/8 of their second derivative (q̈: ~1e-5 rad/s²), while τ
    # keeps its own white noise (an interpolated τ would average neighbours and hide noise, and a
    # torque paired with the grid instead of its stamp would be off by τ̇ × jitter)
    inside = (log.t >= t_grid[trim]) & (log.t <= t_grid[n_grid - 1 - trim])
    t = log.t[inside]
    q, dq, ddq = (_resample(t, t_grid, x) for x in (q, dq, ddq))
    return Derivatives(t, q, dq, ddq, log.tau[inside], h, float(cutoff))
