"""Closed-loop simulation of plant + regulator in the C++ core, and its result object."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field

import numpy as np

from . import _validate as check
from .core import core_plant
from .errors import ParameterError
from .params import PlantParams
from .regulator import Regulator

STATE_LABELS = ("e1", "e2", "v1", "v2", "F1", "F2")
DISTURBANCE_LABELS = ("w0_1", "w0_2", "w1_1", "w1_2", "w2_1", "w2_2")


@dataclass
class SimulationResult:
    """A closed-loop run sampled at t_k = k·dt, k = 0..steps.

    Attributes
    ----------
    t : (N,) time [s]
    q, v, Fd : (N, 2) joint position [rad], velocity [rad/s] and Dahl friction [N m]
    xi : (N, 6) regulator state (ê, v̂, F̂) that produced the control held from t_k
    u, tau : (N, 2) control u held on [t_k, t_{k+1}) and applied torque τ = G(q_d) + u [N m]
    z : (N, 4) controlled output [u; ρ (q − q_d)] (28)
    w : (N, 6) disturbance (w0, w1, w2) held on [t_k, t_{k+1}) (last row repeats the one before)
    q_d : (2,) target position; dt, control_every: the step and the controller period in steps
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    Fd: np.ndarray
    xi: np.ndarray
    u: np.ndarray
    tau: np.ndarray
    z: np.ndarray
    w: np.ndarray
    q_d: np.ndarray
    dt: float
    control_every: int = 1
    meta: dict = field(default_factory=dict)

    @property
    def e(self) -> np.ndarray:
        """Position error q − q_d, (N, 2)."""
        return self.q - self.q_d

    @property
    def F_hat(self) -> np.ndarray:
        """Friction estimate F̂ from the regulator state, (N, 2)."""
        return self.xi[:, 4:6]

    @property
    def x(self) -> np.ndarray:
        """Plant state in deviation coordinates (e, v, F), (N, 6)."""
        return np.hstack([self.e, self.v, self.Fd])

    def columns(self) -> dict[str, np.ndarray]:
        """Every signal as a named 1-D column (a plain table)."""
        cols = {"t": self.t}
        for name, arr in (("q", self.q), ("v", self.v), ("Fd", self.Fd), ("u", self.u), ("tau", self.tau)):
            for i in range(arr.shape[1]):
                cols[f"{name}{i + 1}"] = arr[:, i]
        for i, label in enumerate(("xi_e1", "xi_e2", "xi_v1", "xi_v2", "xi_F1", "xi_F2")):
            cols[label] = self.xi[:, i]
        for i, label in enumerate(("z_u1", "z_u2", "z_e1", "z_e2")):
            cols[label] = self.z[:, i]
        for i, label in enumerate(DISTURBANCE_LABELS):
            cols[label] = self.w[:, i]
        return cols

    def to_pandas(self):
        """The table as a pandas DataFrame (pandas is optional)."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    def to_csv(self, path) -> None:
        """Write the table as CSV with a header row."""
        cols = self.columns()
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(cols.keys())
            writer.writerows(np.column_stack(list(cols.values())).tolist())

    def to_npz(self, path) -> None:
        """Write every signal as arrays of a compressed .npz (t, q, v, Fd, xi, u, tau, z, w, q_d)."""
        np.savez_compressed(path, t=self.t, q=self.q, v=self.v, Fd=self.Fd, xi=self.xi, u=self.u, tau=self.tau,
                            z=self.z, w=self.w, q_d=self.q_d)

    def energy_ratio(self) -> float:
        """√(∫|z|²dt / ∫|w|²dt) over the run (rectangle rule on the held samples).

        This is the L2-gain of (3) only when the run starts at the equilibrium (x, ξ) = 0;
        otherwise it includes the initial-condition response (formulation §9).
        """
        zz = float(np.sum(self.z[:-1] ** 2) * self.dt)
        ww = float(np.sum(self.w[:-1] ** 2) * self.dt)
        return float(np.sqrt(zz / ww)) if ww > 0 else float("inf")

    def plot(self, axes=None, label: str | None = None):
        """Joint positions against q_d, Fd with F̂, and the torque: three stacked axes."""
        from .plots import plot_result

        return plot_result(self, axes=axes, label=label)


def simulate(plant: PlantParams, regulator: Regulator, *, horizon: float = 20.0, dt: float = 1e-3,
             control_every: int = 1, q0=None, v0=None, Fd0=None, xi0=None, disturbance=None,
             state_bound: float = 1e6) -> SimulationResult:
    """Simulate the sampled-data closed loop in C++ (RK4 plant steps, zero-order-held u).

    Parameters
    ----------
    plant : PlantParams
        The true plant (may differ from the regulator's nominal model).
    regulator : Regulator
        The controller; it is copied, so its own state is left as it was.
    horizon : float
        Simulated time [s] > 0; must be a whole number of steps dt.
    dt : float
        Plant integration step [s] > 0.
    control_every : int
        Controller period in plant steps (≥ 1): u is held for control_every·dt.
    q0, v0, Fd0 : array_like, shape (2,), optional
        Initial absolute position [rad] (default 0, the paper's start), velocity, Dahl friction.
    xi0 : array_like, shape (6,), optional
        Initial regulator state (default 0).
    disturbance : None, array_like (6,), array_like (steps, 6), or callable
        w = (w0, w1, w2): none, constant, one row per plant step, or a function of t returning (6,),
        sampled at t_k and held over each step.
    state_bound : float
        The run stops with :class:`~nlhinf.DivergenceError` when any state leaves ±state_bound.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        Bad shapes, non-finite values, dt/horizon not > 0, horizon not a multiple of dt.
    DivergenceError
        The state became non-finite or exceeded ``state_bound``; says when and which component.
    """
    if not isinstance(plant, PlantParams):
        raise TypeError(f"plant={plant!r}: must be a PlantParams")
    if not isinstance(regulator, Regulator):
        raise TypeError(f"regulator={regulator!r}: must be a Regulator")
    steps = steps_for(horizon, dt)
    control_every = check.positive_int(control_every, "control_every")
    q_d = regulator.q_d
    n = plant.dof
    q0 = np.zeros(n) if q0 is None else check.vector(q0, "q0", n)
    v0 = np.zeros(n) if v0 is None else check.vector(v0, "v0", n)
    Fd0 = np.zeros(n) if Fd0 is None else check.vector(Fd0, "Fd0", n)
    xi0 = None if xi0 is None else check.vector(xi0, "xi0", 3 * n)
    x0 = np.concatenate([q0 - q_d, v0, Fd0])
    state_bound = check.positive(state_bound, "state_bound")
    for name, value in (("q0", q0 - q_d), ("v0", v0), ("Fd0", Fd0), ("xi0", xi0)):
        if value is not None and np.max(np.abs(value)) > state_bound:
            raise ParameterError(name, value, f"must lie within state_bound={state_bound:g} (as q0 - q_d for q0)")
    w = disturbance_samples(disturbance, steps, dt, 3 * n)
    core_reg = regulator._core.copy()
    core_reg.reset(xi0)
    raw = _core_simulate(core_plant(plant), core_reg, x0, dt, steps, control_every, w, state_bound)
    w_rows = np.broadcast_to(np.zeros(3 * n) if w is None else w, (steps, 3 * n))
    w_rows = np.vstack([w_rows, w_rows[-1:] if steps else np.zeros((1, 3 * n))])
    return SimulationResult(t=raw["t"], q=raw["x"][:, :n] + q_d, v=raw["x"][:, n:2 * n], Fd=raw["x"][:, 2 * n:],
                            xi=raw["xi"], u=raw["u"], tau=raw["tau"], z=raw["z"], w=w_rows, q_d=q_d, dt=dt,
                            control_every=control_every)


def _core_simulate(*args):
    from . import _core

    return _core.simulate(*args)


#: Most plant steps one run may take: every step keeps a row of samples (about 400 bytes with
#: the Python copies), so 1e7 steps is about 4 GB.
MAX_STEPS = 10_000_000


def steps_for(horizon, dt) -> int:
    """Number of plant steps in horizon, which must be a whole multiple of dt (≤ MAX_STEPS)."""
    horizon = check.positive(horizon, "horizon")
    dt = check.positive(dt, "dt")
    ratio = horizon / dt
    if ratio > MAX_STEPS:
        raise ParameterError("horizon", horizon, f"horizon/dt = {ratio:.3g} steps exceeds the limit of {MAX_STEPS:.0e} "
                                                 "(every step is stored); use a larger dt or a shorter horizon")
    steps = int(round(ratio))
    if steps < 1 or abs(steps * dt - horizon) > 1e-9 * max(1.0, horizon):
        raise ParameterError("horizon", horizon, f"must be a whole multiple of dt={dt:g}")
    return steps


def disturbance_samples(disturbance, steps: int, dt: float, nw: int):
    """None, a (nw,) constant, or a (steps, nw) array sampled at t_k = k·dt."""
    if disturbance is None:
        return None
    if callable(disturbance):
        t = np.arange(steps) * dt
        rows = np.array([np.asarray(disturbance(tk), dtype=float) for tk in t]) if steps else np.zeros((0, nw))
        return check.array(rows, "disturbance(t)", (steps, nw))
    if np.ndim(disturbance) == 1:
        return check.vector(disturbance, "disturbance", nw)
    return check.array(disturbance, "disturbance", (steps, nw))
