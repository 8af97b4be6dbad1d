"""The analysis kernel: the step-response measures every study uses (:func:`step_info`, named
after python-control's; :func:`response_metrics` and :func:`summarize` are its faces for a
result), next to the energy ratio (:func:`nlhinf.sim.result.energy_ratio`) and the L2
experiment set (:func:`nlhinf.analysis.l2gain.disturbance_set`)."""

from __future__ import annotations

import math

import numpy as np

from ..sim.result import SimulationResult

#: Steps below this [rad] are no step: the settling band's floor, and overshoot is 0 (a step of
#: 1e-313 rad would make the percentage overflow).
MIN_STEP = 1e-12


#: The tail window of the convergence test, as a fraction of the run (the last two such windows).
TAIL_FRACTION = 0.125
#: Peak-to-peak ripple below this fraction of the band is at rest, whatever its shape.
REST_RIPPLE = 1e-3


def sustained_oscillation(t, e, tol: float):
    """(amplitude, frequency [Hz]) of a sustained oscillation of the error e(t) at the end of a
    run, or None where e converges.

    e converges when its peak-to-peak over the last TAIL_FRACTION of the run is at most half of
    that over the window before (it decays), or below REST_RIPPLE·tol (at rest). Otherwise, if it
    crosses its mean at least 4 times in the last window, it is a sustained oscillation (a limit
    cycle a band alone would call "settled", formulation §11): its amplitude is half the last
    window's peak-to-peak, its frequency half the crossings per second between the first and the
    last crossing (to the sample time). A slow monotone
    approach (fewer crossings) is not an oscillation.
    """
    t, e = np.asarray(t, dtype=float), np.asarray(e, dtype=float)
    w = max(2, int(len(t) * TAIL_FRACTION))
    if len(t) < 2 * w + 1 or not np.all(np.isfinite(e[-2 * w :])):
        return None
    last, before = e[-w:], e[-2 * w : -w]
    ptp_last, ptp_before = float(np.ptp(last)), float(np.ptp(before))
    if ptp_last <= REST_RIPPLE * tol or ptp_last <= 0.5 * ptp_before:
        return None
    centred = last - last.mean()
    at = np.nonzero(np.signbit(centred[1:]) != np.signbit(centred[:-1]))[0]
    if len(at) < 4:
        return None
    tw = t[-w:]
    return 0.5 * ptp_last, (len(at) - 1) / (2.0 * (tw[at[-1]] - tw[at[0]]))


def over_time(a) -> np.ndarray:
    """A (runs, rows, n) batch as a C-contiguous (runs, n, rows) array: time the last axis.

    numpy reduces the middle axis of a (runs, rows, 2) array about 20× slower than a contiguous
    last one (a tuner evaluation spent most of its measuring there). max, min, argmax and
    comparisons are exact, so the layout changes no value; a sum over time that must equal the
    (runs, rows, n) layout's sequential one is :func:`sequential_sum`."""
    return np.ascontiguousarray(np.swapaxes(a, 1, 2))


def sequential_sum(a) -> np.ndarray:
    """Σ over the last axis, added in order: what np.sum over a non-contiguous axis (the rows of a
    (runs, rows, n) batch) computes, not the pairwise sum np.sum takes along a contiguous one."""
    return np.cumsum(a, axis=-1)[..., -1] if a.shape[-1] else np.zeros(a.shape[:-1])


def _settling_time(t, abs_err, tol):
    """(runs, n) from abs_err (runs, n, rows): the time after the last sample outside the band
    (NaN counts as outside); 0 when none is, inf when the last sample is."""
    rows = abs_err.shape[2]
    with np.errstate(invalid="ignore"):
        outside = ~(abs_err <= tol[:, :, None])
    last_out = rows - 1 - np.argmax(outside[:, :, ::-1], axis=2)
    inside_throughout = ~outside.any(axis=2)
    after = t[np.minimum(last_out + 1, rows - 1)]
    return np.where(inside_throughout, 0.0, np.where(last_out >= rows - 1, np.inf, after))


def _oscillations(t, err, tol):
    """(amplitude, frequency), each (runs, n), of a :func:`sustained_oscillation` of each joint's
    error (err: (runs, n, rows)) at the end of each run (0 where it converges)."""
    runs, n, _ = err.shape
    amplitude, frequency = np.zeros((runs, n)), np.zeros((runs, n))
    for k in range(runs):
        for j in range(n):
            cycle = sustained_oscillation(t, err[k, j], tol[k, j])
            if cycle is not None:
                amplitude[k, j], frequency[k, j] = cycle
    return amplitude, frequency


def step_info(
    t, e, step, *, sensor_bias=None, band: float = 0.02, min_step: float = MIN_STEP, diverged=None, dt=None
) -> dict:
    """The step-response measures of one run or a batch, per run and joint: the one definition
    every study uses (named after python-control's ``step_info``).

    The response is measured against a stated reference: the target q_d, or with a constant
    sensor bias w0 the reachable target r = q_d − w0 (:func:`reachable_target`). With the error
    ε = q − r = e + w0 (e = q − q_d) and the commanded step s = q_d − q0:

    - ``settling_time`` [s]: the first sample time after which |ε| ≤ band·max(|s|, min_step)
      holds to the end and ε converges (no :func:`sustained_oscillation` at the end); 0 when ε
      is inside the band throughout. **inf**: not settled within the run (outside the band at
      the end, or a sustained oscillation inside it), and for a diverged run.
    - ``band_settling_time`` [s]: the same by the band alone, a sustained oscillation inside it
      allowed (a loop with sensor noise or quantization keeps moving inside the band; its
      residual motion is ``oscillation_amplitude``); inf outside the band at the end or diverged.
    - ``overshoot_pct``: the largest excursion of ε in the direction of s, in % of |s|; 0 for a
      step smaller than ``min_step`` (no step) and for a response short of r.
    - ``iae`` ∫|ε| dt [rad s] by the rectangle rule on rows 0..N−1 (the samples held over each step).
    - ``final_error`` |ε(T)| [rad].
    - ``oscillation_amplitude`` [rad], ``oscillation_frequency`` [Hz]: a sustained oscillation's (else 0).
    - ``diverged`` (runs,) bool: given, or any non-finite ε at the end. A diverged run's
      settling_time, overshoot_pct, iae and final_error are inf.

    Parameters
    ----------
    t : array_like, shape (N+1,)
        Sample times [s], uniformly spaced.
    e : array_like, shape (N+1, n) or (runs, N+1, n)
        The joint errors q − q_d [rad] (a result's ``e``).
    step : array_like, shape (n,) or (runs, n)
        The commanded step q_d − q0 [rad].
    sensor_bias : array_like, shape (n,) or (runs, n), optional
        w0: measure against r = q_d − w0 instead of q_d.
    band : float
        Settling band as a fraction of the step, in (0, 1).
    min_step : float
        Steps below this [rad] are no step: the floor of the band's scale, and overshoot 0.
    diverged : array_like of bool, shape (runs,), optional
        Runs known to have diverged (a batch's ``diverged``).
    dt : float, optional
        The sample spacing of the IAE's rectangle rule [s] (default t[1] − t[0]).

    Returns
    -------
    dict of numpy.ndarray, each (runs, n) (runs = 1 for a single run) except ``diverged``;
    also ``step`` max(|s|, min_step).
    """
    t = np.asarray(t, dtype=float)
    err, signed, size = _error_to_reference(e, step, sensor_bias, min_step)
    rows = err.shape[2]
    moves = np.abs(signed) >= min_step
    direction = np.where(signed >= 0, 1.0, -1.0)
    bad = _diverged_runs(err, diverged)
    abs_err = np.abs(err)
    tol = band * size
    settle = _settling_time(t, abs_err, tol)
    band_settle = settle.copy()  # the band alone: a noisy loop never converges, its residual is an amplitude
    amplitude, frequency = _oscillations(t, err, tol)
    settle = np.where(amplitude > 0.0, np.inf, settle)
    if dt is None:
        dt = float(t[1] - t[0]) if rows > 1 else 0.0
    with np.errstate(invalid="ignore"):
        past = np.max(err * direction[:, :, None], axis=2)
        out = {
            "step": size,
            "settling_time": settle,
            "band_settling_time": band_settle,
            "overshoot_pct": np.where(moves, np.maximum(past, 0.0) / size * 100.0, 0.0),
            "iae": sequential_sum(abs_err[:, :, :-1]) * dt,
            "final_error": abs_err[:, :, -1],
            "oscillation_amplitude": amplitude,
            "oscillation_frequency": frequency,
        }
    for key in ("settling_time", "band_settling_time", "overshoot_pct", "iae", "final_error"):
        out[key] = np.where(bad[:, None], np.inf, out[key])
    out["diverged"] = bad
    return out


def _error_to_reference(e, step, sensor_bias, min_step: float):
    """step_info's inputs: the error ε = e + w0 to the reference as a (runs, n, N+1) array (time
    last: :func:`over_time`), the commanded step s per run and joint, and the band's scale
    max(|s|, min_step)."""
    e = np.asarray(e, dtype=float)
    if e.ndim == 2:
        e = e[None]
    runs, _, n = e.shape
    signed = np.broadcast_to(np.asarray(step, dtype=float), (runs, n))
    size = np.maximum(np.abs(signed), min_step)
    err = over_time(e)  # may be a view of e (n = 1): not written to
    if sensor_bias is not None:
        err = err + np.broadcast_to(np.asarray(sensor_bias, dtype=float), (runs, n))[:, :, None]
    return err, signed, size


def _diverged_runs(err: np.ndarray, diverged) -> np.ndarray:
    """(runs,) bool: the runs given as diverged, and those with a non-finite error at the end."""
    bad = np.zeros(err.shape[0], dtype=bool) if diverged is None else np.asarray(diverged, dtype=bool).copy()
    bad |= ~np.isfinite(err[:, :, -1]).all(axis=1)
    return bad


def settling_time(t, q, q_d, q0, band: float = 0.02):
    """Per joint: :func:`step_info`'s settling time against q_d, as a JSON-ready list (None where
    the joint has not settled within the run)."""
    e = np.asarray(q, dtype=float) - np.asarray(q_d, dtype=float)
    step = np.asarray(q_d, dtype=float) - np.asarray(q0, dtype=float)
    settle = step_info(t, e, step, band=band)["settling_time"][0]
    return [float(s) if np.isfinite(s) else None for s in settle]


def overshoot(q, q_d, q0):
    """Per joint: :func:`step_info`'s overshoot against q_d in % of the step (0 for a step
    smaller than MIN_STEP), as a list."""
    e = np.asarray(q, dtype=float) - np.asarray(q_d, dtype=float)
    step = np.asarray(q_d, dtype=float) - np.asarray(q0, dtype=float)
    t = np.arange(e.shape[0], dtype=float)  # overshoot does not depend on the times
    return step_info(t, e, step)["overshoot_pct"][0].tolist()


def summarize(result: SimulationResult, q0, rho: float | None = None) -> dict:
    """The report's numbers for one run (plain floats and lists, JSON-ready).

    The energy ratio uses z = [u; ρ e] with ``rho`` (default: the design's); it is None when
    w ≡ 0 or when neither gives a ρ.
    """
    q0 = np.asarray(q0, dtype=float)
    try:
        f_hat = result.F_hat[-1].tolist()
    except AttributeError:  # the controller has no friction estimate
        f_hat = None
    ratio = result.energy_ratio(rho) if (rho is not None or result.rho is not None) else float("inf")
    info = step_info(result.t, result.q - result.q_d, result.q_d - q0, dt=result.dt)
    settle = [float(s) if np.isfinite(s) else None for s in info["settling_time"][0]]
    horizon = float(result.t[-1])
    return {
        "final_q": result.q[-1].tolist(),
        "final_error": (result.q[-1] - result.q_d).tolist(),
        "max_abs_final_error": float(np.max(np.abs(result.q[-1] - result.q_d))),
        "settling_time_2pct": settle,
        "settling_text": [f"{s:.2f} s" if s is not None else f"not settled within {horizon:g} s" for s in settle],
        "overshoot_pct": info["overshoot_pct"][0].tolist(),
        "peak_abs_u": np.max(np.abs(result.u), axis=0).tolist(),
        "peak_abs_tau": np.max(np.abs(result.tau), axis=0).tolist(),
        "final_Fd": result.s[-1].tolist(),
        "final_F_hat": f_hat,
        "energy_ratio": _finite_or_none(ratio),  # None: w ≡ 0
        "energy_ratio_initial_condition": "from q(0) = "
        + str(q0.tolist())
        + ", q_d = "
        + str(result.q_d.tolist())
        + (" (includes the initial-condition response: not the L2 gain of (3))" if np.any(q0 != result.q_d) else ""),
    }


def _finite_or_none(value: float):
    return value if np.isfinite(value) else None


# ------------------------------------------------------------------ step responses against a reachable target


def reachable_target(q_d, w0) -> np.ndarray:
    """Where an output feedback can put the joints under a constant sensor bias w0: q_d − w0.

    Any controller that drives the measured y = q + w0 to q_d leaves q − q_d = −w0 (issue #10):
    that is the floor of the final error, whatever the design.
    """
    return np.asarray(q_d, dtype=float) - np.asarray(w0, dtype=float)


def response_metrics(
    result: SimulationResult, q0, *, band: float = 0.02, rest_fraction: float = 0.1, min_step: float = 1e-3
) -> dict:
    """:func:`step_info` of one run or a batch against the reachable target r = q_d − w0 (w0: the
    sensor bias at the end of each run), with the torque and rest measures of the tuner and compare.

    Parameters
    ----------
    result : SimulationResult
        A single run or a batch (a diverged run's measures are inf, ``diverged`` True).
    q0 : array_like, shape (n,) or (runs, n)
        Initial positions [rad]: the commanded step is q_d − q0.
    band : float
        Settling band as a fraction of the commanded step |q_d − q0| (at least ``min_step``), in (0, 1).
    rest_fraction : float
        The last fraction of the horizon over which ``tail_speed`` is taken, in (0, 1].
    min_step : float
        Smallest step [rad] used to scale the band and the overshoot (a joint that is not
        commanded to move is held to band·min_step).

    Returns
    -------
    dict of numpy.ndarray, each (runs, n) unless noted (runs = 1 for a single run)
        ``target`` r; ``step`` |q_d − q0| (≥ min_step); ``settling_time`` [s]: the first time after
        which |q − r| ≤ band·step holds to the end and q converges (inf: not settled, or a
        sustained oscillation); ``band_settling_time`` [s]: the first time after which
        |q − r| ≤ band·step holds to the end, whether or not q converges (under sensor noise or
        quantization q keeps moving by a few counts: its residual motion is then
        ``oscillation_amplitude``); ``oscillation_amplitude`` [rad] and ``oscillation_frequency`` [Hz]
        of a :func:`sustained_oscillation` at the end (0 where q converges); ``overshoot_pct``: the largest
        excursion past r in the direction of the step, in % of the step; ``final_error`` |q(T) − r|
        [rad]; ``final_offset`` q(T) − q_d (signed) [rad]; ``floor`` |w0| (the final error relative to
        q_d that no output feedback avoids);
        ``iae`` ∫|q − r| dt [rad s]; ``peak_tau`` max |τ| [N m]; ``tail_speed`` max |v| over the
        last ``rest_fraction`` of the run [rad/s]; ``diverged`` (runs,) bool.
    """
    from .. import _validate as check
    from ..errors import ParameterError

    if not isinstance(result, SimulationResult):
        raise TypeError(f"result={result!r}: must be a SimulationResult (nlhinf.simulate or simulate_batch)")
    band = check.positive(band, "band")
    if band >= 1.0:
        raise ParameterError("band", band, "must be < 1 (a fraction of the step)")
    rest_fraction = check.positive(rest_fraction, "rest_fraction")
    min_step = check.positive(min_step, "min_step")
    batch = result.batch
    x = result.x if batch else result.x[None]
    tau = result.tau if batch else result.tau[None]
    w = result.w if batch else result.w[None]
    runs, rows, nx = x.shape
    n = nx // 3
    q0 = check.array(q0, "q0")
    if q0.shape not in ((n,), (runs, n)):
        raise ParameterError("q0", q0, f"must have shape ({n},) or ({runs}, {n})")
    q0 = np.broadcast_to(q0, (runs, n))
    q_d = np.asarray(result.q_d, dtype=float)
    w0 = w[:, -1, :n]
    diverged = np.asarray(result.diverged, dtype=bool) if batch else None
    out = step_info(
        result.t, x[:, :, :n], q_d - q0, sensor_bias=w0, band=band, min_step=min_step, diverged=diverged, dt=result.dt
    )
    out["target"] = reachable_target(q_d, w0)
    tail = max(1, int(round(rest_fraction * (rows - 1))))
    out["final_offset"] = x[:, -1, :n].copy()
    out["floor"] = np.abs(w0)
    out["peak_tau"] = np.max(np.abs(over_time(tau)), axis=2)
    out["tail_speed"] = np.max(np.abs(over_time(x[:, -tail:, n : 2 * n])), axis=2)
    for key in ("peak_tau", "tail_speed"):
        out[key] = np.where(out["diverged"][:, None], np.inf, out[key])
    return out


def tail_decay_rate(result: SimulationResult, start: float = 5.0) -> float | None:
    """The measured rate λ [1/s] at which the largest joint error decays from ``start`` to the
    end of a run, λ = ln(e(start)/e(T))/(T − start), e = max_joint abs(q − q_d + w0) (None if
    the run is too short or the error is 0 or grows)."""
    t = result.t
    if t[-1] <= start + 1.0:
        return None
    k = int(np.searchsorted(t, start))
    err = np.max(np.abs(result.e + result.w[:, : result.e.shape[1]]), axis=1)
    a, b = float(err[k]), float(err[-1])
    if not (a > 0 and b > 0 and b < a and math.isfinite(a)):
        return None
    return math.log(a / b) / (t[-1] - t[k])
