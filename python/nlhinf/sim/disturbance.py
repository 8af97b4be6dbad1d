"""Time grids and disturbance samples of a run: what the simulator is given as w = (w0, w1, w2)."""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ..errors import ParameterError

#: Most plant steps one run may take: every step keeps a row of samples (about 400 bytes with
#: the Python copies), so 1e7 steps is about 4 GB.
MAX_STEPS = 10_000_000


def steps_for(horizon, dt) -> int:
    """Number of plant steps in horizon, which must be a whole multiple of dt (≤ MAX_STEPS)."""
    horizon = check.positive(horizon, "horizon")
    dt = check.positive(dt, "dt")
    ratio = horizon / dt
    if not ratio <= MAX_STEPS:  # also inf (horizon/dt overflows) and nan
        raise ParameterError(
            "horizon",
            horizon,
            f"horizon/dt = {ratio:.3g} steps exceeds the limit of {MAX_STEPS:.0e} "
            "(every step is stored); use a larger dt or a shorter horizon",
        )
    steps = int(round(ratio))
    if steps < 1 or abs(steps * dt - horizon) > 1e-9 * max(1.0, horizon):
        raise ParameterError("horizon", horizon, f"must be a whole multiple of dt={dt:g}")
    return steps


def disturbance_samples(disturbance, steps: int, dt: float, nw: int, name: str = "disturbance"):
    """None, a (nw,) constant, a (steps, nw) array, or a callable of t sampled at t_k = k·dt.

    Row k is held on [t_k, t_{k+1}).
    """
    if disturbance is None:
        return None
    if callable(disturbance):
        t = np.arange(steps) * dt
        rows = []
        for tk in t:
            try:
                value = disturbance(tk)
            except TypeError as exc:  # e.g. a function of no or two arguments
                raise TypeError(f"{name}(t={tk:g}): {exc}") from None
            rows.append(check.vector(value, f"{name}(t={tk:g})", nw))
        return np.array(rows) if steps else np.zeros((0, nw))
    if check.ndim(disturbance) == 1:
        return check.vector(disturbance, name, nw)
    return check.array(disturbance, name, (steps, nw))


def held_rows(w, steps: int, nw: int) -> np.ndarray:
    """The (steps + 1, nw) table of the disturbance held on each step (the last row repeats)."""
    rows = np.broadcast_to(np.zeros(nw) if w is None else w, (steps, nw))
    return np.vstack([rows, rows[-1:] if steps else np.zeros((1, nw))])
