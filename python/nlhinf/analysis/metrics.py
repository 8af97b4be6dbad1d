"""Step-response and energy measures of a closed-loop run (for the study's report)."""

from __future__ import annotations

import numpy as np

from ..sim.result import SimulationResult


def settling_time(t, q, q_d, q0, band: float = 0.02):
    """Per joint: the first time after which |q − q_d| stays within band·|q_d − q0|.

    Returns a list with a float [s] per joint, or None where the joint is outside the band at
    the end of the run ("not settled within T").
    """
    out = []
    for i in range(q.shape[1]):
        tol = band * max(abs(q_d[i] - q0[i]), 1e-12)
        outside = np.abs(q[:, i] - q_d[i]) > tol
        if outside[-1]:
            out.append(None)
        elif not outside.any():
            out.append(0.0)
        else:
            out.append(float(t[np.nonzero(outside)[0][-1] + 1]))
    return out


def overshoot(q, q_d, q0):
    """Per joint: the largest excursion past q_d in the direction of the step, in % of the step."""
    out = []
    for i in range(q.shape[1]):
        step = q_d[i] - q0[i]
        if step == 0:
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
        "energy_ratio_initial_condition": "from q(0) = " + str(q0.tolist()) + ", q_d = " + str(result.q_d.tolist())
        + (" (includes the initial-condition response: not the L2 gain of (3))" if np.any(q0 != result.q_d) else ""),
    }


def _finite_or_none(value: float):
    return value if np.isfinite(value) else None
