"""Many closed-loop simulations in one call, run in C++ on all cores (a Monte Carlo study).

Every run has its own true plant, initial state and disturbance; all share one regulator
design. The runs execute on ``threads`` C++ ``std::thread`` workers with the GIL released.
Run ``i`` is bit-identical to ``nlhinf.simulate(plants[i], regulator, ...)`` with the same
arguments, whatever the number of threads.

A run that diverges does not stop the others: it is flagged in :attr:`BatchResult.diverged`,
its :class:`~nlhinf.DivergenceError` is kept in :attr:`BatchResult.errors` (with ``run`` set to
its index), its rows after the last finite sample are NaN, and :meth:`BatchResult.result`
raises that error. :meth:`BatchResult.raise_if_diverged` turns any divergence into an exception
after all runs have finished.
"""

from __future__ import annotations

import numbers
import os
from dataclasses import dataclass, field

import numpy as np

from . import _validate as check
from .core import core_plant
from .errors import DivergenceError, ParameterError
from .params import PlantParams
from .regulator import Regulator
from .simulation import SimulationResult, disturbance_samples, steps_for

__all__ = ["BatchResult", "simulate_batch"]


@dataclass
class BatchResult:
    """N closed-loop runs sampled at t_k = k·dt, k = 0..steps, stacked along the first axis.

    Attributes
    ----------
    t : (N,) time [s], common to all runs
    q, v, Fd : (runs, N, 2) joint position [rad], velocity [rad/s], Dahl friction [N m]
    xi : (runs, N, 6) regulator state that produced the control held from t_k
    u, tau : (runs, N, 2) control held on [t_k, t_{k+1}) and torque G(q_d) + u [N m]
    z : (runs, N, 4) controlled output [u; ρ (q − q_d)]
    diverged : (runs,) bool, True for a run stopped by divergence
    rows : (runs,) int, rows that hold samples (N unless diverged; later rows are NaN)
    errors : list of DivergenceError or None, one per run
    plants : list of PlantParams, the true plant of each run
    q_d : (2,) target; dt, control_every: plant step and controller period in steps
    threads : the number of threads that ran the batch
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    Fd: np.ndarray
    xi: np.ndarray
    u: np.ndarray
    tau: np.ndarray
    z: np.ndarray
    diverged: np.ndarray
    rows: np.ndarray
    errors: list
    plants: list
    q_d: np.ndarray
    dt: float
    control_every: int = 1
    threads: int = 1
    meta: dict = field(default_factory=dict)
    _disturbances: list = field(default_factory=list, repr=False)

    def __len__(self) -> int:
        return self.q.shape[0]

    @property
    def runs(self) -> int:
        """Number of runs."""
        return self.q.shape[0]

    @property
    def e(self) -> np.ndarray:
        """Position error q − q_d, (runs, N, 2)."""
        return self.q - self.q_d

    @property
    def ok(self) -> np.ndarray:
        """Indices of the runs that finished without diverging."""
        return np.flatnonzero(~self.diverged)

    @property
    def messages(self) -> list:
        """The DivergenceError message of each run (None for a run that finished)."""
        return [None if err is None else str(err) for err in self.errors]

    def raise_if_diverged(self) -> None:
        """Raise the DivergenceError of the first diverged run (its message names the run)."""
        for err in self.errors:
            if err is not None:
                raise err

    def result(self, i: int) -> SimulationResult:
        """Run ``i`` as a :class:`~nlhinf.SimulationResult` (the same arrays nlhinf.simulate returns).

        Raises
        ------
        DivergenceError
            Run ``i`` diverged (as :func:`nlhinf.simulate` would have raised).
        """
        if isinstance(i, bool) or not isinstance(i, (numbers.Integral, np.integer)):
            raise TypeError(f"i={i!r}: must be an integer run index")
        if not -self.runs <= i < self.runs:
            raise ParameterError("i", i, f"must be a run index in [0, {self.runs})")
        i = int(i) % self.runs
        if self.errors[i] is not None:
            raise self.errors[i]
        steps = self.t.shape[0] - 1
        nw = 3 * self.q.shape[2]
        w = self._disturbances[i] if self._disturbances else None
        w_rows = np.broadcast_to(np.zeros(nw) if w is None else w, (steps, nw))
        w_rows = np.vstack([w_rows, w_rows[-1:] if steps else np.zeros((1, nw))])
        return SimulationResult(t=self.t, q=self.q[i], v=self.v[i], Fd=self.Fd[i], xi=self.xi[i], u=self.u[i],
                                tau=self.tau[i], z=self.z[i], w=w_rows, q_d=self.q_d, dt=self.dt,
                                control_every=self.control_every, meta={"run": i, **self.meta})

    def __iter__(self):
        """SimulationResult of each run in order (raises at the first diverged one)."""
        return (self.result(i) for i in range(self.runs))


def simulate_batch(plants, regulator: Regulator, *, horizon: float = 20.0, dt: float = 1e-3,
                   control_every: int = 1, q0=None, v0=None, Fd0=None, xi0=None, disturbances=None,
                   state_bound: float = 1e6, threads: int | None = None) -> BatchResult:
    """Simulate N sampled-data closed loops in C++ on several threads (same algorithm as simulate).

    Parameters
    ----------
    plants : sequence of PlantParams
        The true plant of each run (N ≥ 1 runs), e.g. ``[nominal.varied("random", seed=s) for s in ...]``.
    regulator : Regulator
        The controller design shared by all runs; each run uses a copy (the regulator itself is
        not changed) started at ``xi0``.
    horizon, dt, control_every, state_bound
        As for :func:`nlhinf.simulate`.
    q0, v0, Fd0 : None, array_like (2,) or array_like (N, 2)
        Initial absolute position [rad], velocity, Dahl friction: default 0, one for all runs,
        or one row per run.
    xi0 : None or array_like (6,)
        Initial regulator state of every run (default 0, as in :func:`nlhinf.simulate`).
    disturbances : None, array_like, callable, or list
        w = (w0, w1, w2). None: no disturbance; a (6,) array, a (steps, 6) array or a callable
        of t: the same for every run; a list or tuple (or an (N, steps, 6) array): one entry per
        run, each None, (6,), (steps, 6) or a callable.
    threads : int, optional
        Worker threads (≥ 1); default: every core this process may use; never more than N.

    Returns
    -------
    BatchResult

    Raises
    ------
    TypeError
        ``plants`` is not a sequence of PlantParams, ``regulator`` not a Regulator, a non-numeric value.
    ParameterError
        A bad shape, value or count; the message names the argument (e.g. ``disturbances[3]``).
    """
    if isinstance(plants, PlantParams) or isinstance(plants, (str, bytes)) or not hasattr(plants, "__len__"):
        raise TypeError(f"plants={plants!r}: must be a sequence (list) of PlantParams, one per run")
    plants = list(plants)
    if not plants:
        raise ParameterError("plants", plants, "must hold at least one PlantParams")
    for i, p in enumerate(plants):
        if not isinstance(p, PlantParams):
            raise TypeError(f"plants[{i}]={p!r}: must be a PlantParams")
    if not isinstance(regulator, Regulator):
        raise TypeError(f"regulator={regulator!r}: must be a Regulator")
    runs = len(plants)
    n = plants[0].dof
    steps = steps_for(horizon, dt)
    control_every = check.positive_int(control_every, "control_every")
    state_bound = check.positive(state_bound, "state_bound")
    if threads is None:
        threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    elif isinstance(threads, bool) or not isinstance(threads, (int, np.integer)):
        raise TypeError(f"threads={threads!r}: must be an integer >= 1 or None")
    elif threads < 1:
        raise ParameterError("threads", threads, "must be >= 1 (or None for all cores)")
    threads = int(min(threads, runs))

    q_d = regulator.q_d
    q0 = _per_run(q0, "q0", runs, n)
    v0 = _per_run(v0, "v0", runs, n)
    Fd0 = _per_run(Fd0, "Fd0", runs, n)
    # the same arithmetic as nlhinf.simulate: x0 = (q0 − q_d, v0, Fd0), row by row
    x0 = np.ascontiguousarray(np.concatenate([q0 - q_d, v0, Fd0], axis=1))
    w = _disturbances(disturbances, runs, steps, dt, 3 * n)

    core_reg = regulator._core.copy()
    core_reg.reset(None if xi0 is None else check.vector(xi0, "xi0", 3 * n))
    from . import _core

    raw = _core.simulate_batch([core_plant(p) for p in plants], core_reg, x0, dt, steps, control_every,
                               w, state_bound, threads)
    errors = []
    for i, err in enumerate(raw["errors"]):
        if err is None:
            errors.append(None)
            continue
        message, time, component, last_state = err
        exc = DivergenceError(f"run {i}: {message}", time, component, last_state)
        exc.run = i
        errors.append(exc)
    x = raw["x"]
    return BatchResult(t=raw["t"], q=x[:, :, :n] + q_d, v=x[:, :, n:2 * n], Fd=x[:, :, 2 * n:], xi=raw["xi"],
                       u=raw["u"], tau=raw["tau"], z=raw["z"], diverged=raw["diverged"], rows=raw["rows"],
                       errors=errors, plants=plants, q_d=q_d, dt=float(dt), control_every=control_every,
                       threads=int(raw["threads"]), _disturbances=w)


def _per_run(value, name: str, runs: int, n: int) -> np.ndarray:
    """None (zeros), one (n,) vector for all runs, or (runs, n): as a (runs, n) float array."""
    if value is None:
        return np.zeros((runs, n))
    if np.ndim(value) == 1:
        return np.tile(check.vector(value, name, n), (runs, 1))
    return check.array(value, name, (runs, n))


def _disturbances(disturbances, runs: int, steps: int, dt: float, nw: int) -> list:
    """One checked entry per run (None, (nw,) or (steps, nw)); a shared entry is the same object."""
    if disturbances is None:
        return [None] * runs
    per_run = isinstance(disturbances, (list, tuple)) or (
        isinstance(disturbances, np.ndarray) and disturbances.ndim == 3)
    if not per_run:
        return [_samples(disturbances, "disturbances", steps, dt, nw)] * runs
    if len(disturbances) != runs:
        raise ParameterError("disturbances", f"<{len(disturbances)} entries>",
                             f"a list needs one entry per run ({runs}); pass an array for one shared disturbance")
    return [_samples(d, f"disturbances[{i}]", steps, dt, nw) for i, d in enumerate(disturbances)]


def _samples(d, name: str, steps: int, dt: float, nw: int):
    """simulation.disturbance_samples with the errors naming this argument."""
    try:
        return disturbance_samples(d, steps, dt, nw)
    except ParameterError as exc:
        raise ParameterError(name, exc.value, exc.rule) from None
    except TypeError as exc:
        raise TypeError(f"{name}: {exc}") from None
