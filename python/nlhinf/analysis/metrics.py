"""Step-response and energy measures of a closed-loop run (for the study's report)."""

from __future__ import annotations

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


def settling_time(t, q, q_d, q0, band: float = 0.02):
    """Per joint: the first time after which |q − q_d| stays within band·max(|q_d − q0|, MIN_STEP)
    and converges (no :func:`sustained_oscillation` at the end).

    Returns a list with a float [s] per joint, or None where the joint is outside the band at
    the end of the run, or oscillates inside it ("not settled within T").
    """
    out: list[float | None] = []
    for i in range(q.shape[1]):
        tol = band * max(abs(q_d[i] - q0[i]), MIN_STEP)
        outside = np.abs(q[:, i] - q_d[i]) > tol
        if outside[-1] or sustained_oscillation(t, q[:, i] - q_d[i], tol) is not None:
            out.append(None)
        elif not outside.any():
            out.append(0.0)
        else:
            out.append(float(t[np.nonzero(outside)[0][-1] + 1]))
    return out


def overshoot(q, q_d, q0):
    """Per joint: the largest excursion past q_d in the direction of the step, in % of the step
    (0 for a step smaller than MIN_STEP)."""
    out = []
    for i in range(q.shape[1]):
        step = q_d[i] - q0[i]
        if abs(step) < MIN_STEP:
            out.append(0.0)
            continue
        past = (q[:, i] - q_d[i]) * np.sign(step)
        out.append(float(max(0.0, past.max()) / abs(step) * 100.0))
    return out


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
    settle = settling_time(result.t, result.q, result.q_d, q0)
    horizon = float(result.t[-1])
    return {
        "final_q": result.q[-1].tolist(),
        "final_error": (result.q[-1] - result.q_d).tolist(),
        "max_abs_final_error": float(np.max(np.abs(result.q[-1] - result.q_d))),
        "settling_time_2pct": settle,
        "settling_text": [f"{s:.2f} s" if s is not None else f"not settled within {horizon:g} s" for s in settle],
        "overshoot_pct": overshoot(result.q, result.q_d, q0),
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
    """Step-response measures of one run or a batch, per run and joint, against the reachable
    target r = q_d − w0 (w0: the sensor bias at the end of each run).

    Parameters
    ----------
    result : SimulationResult
        A single run or a batch (diverged runs give inf/NaN measures and ``diverged`` True).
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
    target = q_d - w0
    signed = q_d - q0
    step = np.maximum(np.abs(signed), min_step)
    direction = np.where(signed >= 0, 1.0, -1.0)
    diverged = np.asarray(result.diverged, dtype=bool).copy() if batch else np.zeros(1, dtype=bool)
    err = x[:, :, :n] + w0[:, None, :]  # q − r = (q − q_d) + w0
    diverged |= ~np.isfinite(err[:, -1, :]).all(axis=1)
    abs_err = np.abs(err)
    with np.errstate(invalid="ignore"):
        outside = ~(abs_err <= band * step[:, None, :])  # NaN counts as outside
    t = result.t
    last_out = rows - 1 - np.argmax(outside[:, ::-1, :], axis=1)
    any_out = outside[:, -1, :] | outside.any(axis=1)
    settle = np.where(~any_out, 0.0, np.where(last_out >= rows - 1, np.inf, t[np.minimum(last_out + 1, rows - 1)]))
    amplitude, frequency = np.zeros((runs, n)), np.zeros((runs, n))
    for r in range(runs):
        for j in range(n):
            cycle = sustained_oscillation(t, err[r, :, j], band * step[r, j])
            if cycle is not None:
                amplitude[r, j], frequency[r, j] = cycle
    band_settle = settle.copy()  # the band alone (a noisy loop never "converges": its residual is amplitude)
    settle = np.where(amplitude > 0.0, np.inf, settle)
    dt = result.dt
    tail = max(1, int(round(rest_fraction * (rows - 1))))
    with np.errstate(invalid="ignore"):
        past = np.max(err * direction[:, None, :], axis=1)
        out = {
            "target": target,
            "step": step,
            "settling_time": settle,
            "band_settling_time": band_settle,
            "overshoot_pct": np.maximum(past, 0.0) / step * 100.0,
            "final_error": abs_err[:, -1, :],
            "final_offset": x[:, -1, :n].copy(),
            "floor": np.abs(w0),
            "iae": np.sum(abs_err[:, :-1, :], axis=1) * dt,
            "peak_tau": np.max(np.abs(tau), axis=1),
            "tail_speed": np.max(np.abs(x[:, -tail:, n : 2 * n]), axis=1),
            "oscillation_amplitude": amplitude,
            "oscillation_frequency": frequency,
            "diverged": diverged,
        }
    for key in ("overshoot_pct", "final_error", "iae", "peak_tau", "tail_speed", "settling_time", "band_settling_time"):
        out[key] = np.where(diverged[:, None], np.inf, out[key])
    return out
