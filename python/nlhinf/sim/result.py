"""The result of a simulation: one type for one run or many (a leading run axis).

A single run (:func:`nlhinf.simulate`) has signals of shape (N, k); a batch
(:func:`nlhinf.simulate_batch`) has (runs, N, k), with ``result[i]`` the single-run result of run
i. Labels come from the joint count, the friction model and the controller.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field, replace

import numpy as np

from .. import _validate as check
from ..errors import ParameterError


def _label(signal: str, joint: str) -> str:
    return f"{signal}{joint}" if joint.isdigit() else f"{signal}[{joint}]"


def held_energy(signal, dt: float):
    """∫|signal|² dt of a sampled record by the rectangle rule on the held rows 0..N−1 (the last
    row, at t_N, holds over no step): the energy of z = [u; ρ e] or of w in the L2 ratio.

    ``signal`` is (N+1, k) or (runs, N+1, k); the result a float or one per run.
    """
    s = np.asarray(signal, dtype=float)
    return np.sum(s[..., :-1, :] ** 2, axis=(-2, -1)) * dt


def energy_ratio(z_energy, w_energy):
    """√(∫|z|² / ∫|w|²), the one definition of the energy ratio every study uses (the L2 gain
    of (3) when the run starts at the equilibrium). inf when ∫|w|² = 0 (w ≡ 0) and when the ratio
    exceeds the largest double; a float, or an array for arrays."""
    zz, ww = np.asarray(z_energy, dtype=float), np.asarray(w_energy, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio = np.where(ww > 0, np.sqrt(zz / np.where(ww > 0, ww, 1.0)), np.inf)
    return float(ratio) if ratio.ndim == 0 else ratio


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Closed-loop samples at t_k = k·dt, k = 0..steps.

    Attributes
    ----------
    t : (N,) time [s]
    x : ([runs,] N, 3n) plant state in deviation coordinates (e, v, s), e = q − q_d
    controller_state : ([runs,] N, nc) the controller state that produced the torque held from t_k
    u : ([runs,] N, n) τ − τ_eq, the control on top of the equilibrium torque τ_eq = G(q_d)
    tau : ([runs,] N, n) applied torque (after the plant's limits) [N m]
    w : ([runs,] N, 3n) disturbance (w0, w1, w2) held on [t_k, t_{k+1}) (last row repeats)
    q_d : (n,) set point; dt, control_every: the plant step and the controller period in steps
    joint_names, friction_state, controller_labels : labels (friction_state "F" for Dahl, "z" for LuGre)
    rho : weight of z = [u; ρ e] when the controller is an H∞ design (None otherwise)
    y : ([runs,] N, n) the measurement the controller received at the last tick (after the
        implementation effects' noise and quantization, :mod:`nlhinf.sim.implementation`)
    sample_time : ([runs,] N) the real time of each sample under tick jitter (None without:
        then it is t); within jitter·T of t
    diverged, rows, errors, plants, threads : batch only — per run: stopped by divergence,
        rows holding samples (later rows NaN), the DivergenceError or None, the true plant
    """

    t: np.ndarray
    x: np.ndarray
    controller_state: np.ndarray
    u: np.ndarray
    tau: np.ndarray
    w: np.ndarray
    q_d: np.ndarray
    dt: float
    control_every: int
    joint_names: tuple
    friction_state: str
    controller_labels: tuple
    rho: float | None = None
    batch: bool = False
    diverged: np.ndarray | None = None
    rows: np.ndarray | None = None
    errors: list | None = None
    plants: list | None = None
    threads: int = 1
    meta: dict = field(default_factory=dict)
    y: np.ndarray | None = None
    sample_time: np.ndarray | None = None

    # --- shape -----------------------------------------------------------------------------
    @property
    def dof(self) -> int:
        return len(self.q_d)

    @property
    def runs(self) -> int:
        """Number of runs (1 for a single run)."""
        return self.x.shape[0] if self.batch else 1

    def __len__(self) -> int:
        return self.runs

    def __getitem__(self, i) -> SimulationResult:
        """Run ``i`` of a batch as a single-run result (raises its DivergenceError if it diverged)."""
        if not self.batch:
            raise TypeError("a single-run result has no runs to index; it is the run")
        i = check.integer(i, "i", minimum=-self.runs, maximum=self.runs - 1) % self.runs
        assert self.errors is not None  # a batch result has one entry per run
        if self.errors[i] is not None:
            raise self.errors[i]
        return replace(
            self,
            x=self.x[i],
            controller_state=self.controller_state[i],
            u=self.u[i],
            tau=self.tau[i],
            y=None if self.y is None else self.y[i],
            sample_time=None if self.sample_time is None else self.sample_time[i],
            w=self.w[i],
            batch=False,
            diverged=None,
            rows=None,
            errors=None,
            plants=None if self.plants is None else [self.plants[i]],
            meta={"run": i, **self.meta},
        )

    def __iter__(self):
        """Each run in order (a batch; raises at the first diverged one)."""
        if not self.batch:
            raise TypeError("a single-run result is not iterable; index a batch result instead")
        return (self[i] for i in range(self.runs))

    @property
    def ok(self) -> np.ndarray:
        """Indices of the runs that finished without diverging."""
        if not self.batch:
            return np.array([0])
        assert self.diverged is not None  # a batch result has one flag per run
        return np.flatnonzero(~self.diverged)

    def raise_if_diverged(self) -> None:
        """Raise the DivergenceError of the first diverged run (its message names the run)."""
        for err in self.errors or ():
            if err is not None:
                raise err

    # --- signals -----------------------------------------------------------------------------
    @property
    def e(self) -> np.ndarray:
        """Position error q − q_d."""
        return self.x[..., : self.dof]

    @property
    def q(self) -> np.ndarray:
        """Joint positions [rad]."""
        return self.x[..., : self.dof] + self.q_d

    @property
    def v(self) -> np.ndarray:
        """Joint velocities [rad/s]."""
        return self.x[..., self.dof : 2 * self.dof]

    @property
    def s(self) -> np.ndarray:
        """Friction state (Dahl: the friction force Fd [N m]; LuGre: the bristle deflection z [rad])."""
        return self.x[..., 2 * self.dof :]

    @property
    def Fd(self) -> np.ndarray:
        """The Dahl friction state Fd [N m] (Dahl friction only)."""
        if self.friction_state != "F":
            raise AttributeError(f"Fd: the friction state of this plant is {self.friction_state!r}; use .s")
        return self.s

    @property
    def xi(self) -> np.ndarray:
        """The controller state (alias of ``controller_state``, the H∞ regulator's ξ)."""
        return self.controller_state

    @property
    def F_hat(self) -> np.ndarray:
        """The controller's estimate of the friction state (the H∞ regulator's ŝ)."""
        cols = [i for i, lab in enumerate(self.controller_labels) if lab.startswith(f"xi_{self.friction_state}")]
        if len(cols) != self.dof:
            raise AttributeError("F_hat: this controller has no friction estimate")
        return self.controller_state[..., cols]

    def performance_output(self, rho: float | None = None) -> np.ndarray:
        """z = [u; ρ e] (28) with the given ρ (default: the design's)."""
        rho = self._rho(rho)
        return np.concatenate([self.u, rho * self.e], axis=-1)

    @property
    def z(self) -> np.ndarray:
        """z = [u; ρ e] (28) with the design's ρ."""
        return self.performance_output()

    def energy_ratio(self, rho: float | None = None):
        """√(∫|z|²dt / ∫|w|²dt) over the run (rectangle rule on the held samples), per run for a batch.

        This is the L2-gain of (3) only when the run starts at the equilibrium (x, ξ) = 0;
        otherwise it includes the initial-condition response (formulation §9). inf when w ≡ 0, and
        when the ratio exceeds the largest double (a disturbance of 1e-156 makes ∫|w|² subnormal).
        """
        z = self.performance_output(rho)
        return energy_ratio(held_energy(z, self.dt), held_energy(self.w, self.dt))

    def _rho(self, rho):
        if rho is None:
            if self.rho is None:
                raise ParameterError("rho", None, "this controller has no design ρ: give rho for z = [u; ρ e]")
            return self.rho
        return check.positive(rho, "rho")

    # --- tables and files -------------------------------------------------------------------------
    def labels(self) -> dict:
        """The column names of every signal, from the joint names and the controller."""
        j = self.joint_names
        return {
            "q": [_label("q", n) for n in j],
            "v": [_label("v", n) for n in j],
            "s": [_label(self.friction_state if self.friction_state != "F" else "Fd", n) for n in j],
            "u": [_label("u", n) for n in j],
            "tau": [_label("tau", n) for n in j],
            "controller": list(self.controller_labels),
            "w": [_label(f"w{k}_", n) for k in (0, 1, 2) for n in j],
        }

    def columns(self) -> dict[str, np.ndarray]:
        """Every signal of a single run as a named 1-D column (a plain table)."""
        if self.batch:
            raise TypeError("columns() is for a single run; use result[i].columns()")
        names = self.labels()
        cols = {"t": self.t}
        for key, arr in (
            ("q", self.q),
            ("v", self.v),
            ("s", self.s),
            ("u", self.u),
            ("tau", self.tau),
            ("controller", self.controller_state),
            ("w", self.w),
        ):
            for i, label in enumerate(names[key]):
                cols[label] = arr[:, i]
        return cols

    def to_pandas(self):
        """The table as a pandas DataFrame (pandas is optional: ``pip install pandas``)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError(
                "SimulationResult.to_pandas() needs pandas, which is not installed: pip install pandas"
            ) from None
        return pd.DataFrame(self.columns())

    def to_csv(self, path) -> None:
        """Write the table of a single run as CSV with a header row."""
        cols = self.columns()
        with open(path, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(cols.keys())
            writer.writerows(np.column_stack(list(cols.values())).tolist())

    def to_npz(self, path) -> None:
        """Write every signal as arrays of a compressed .npz (t, q, v, s, controller_state, u, tau, w, q_d)."""
        np.savez_compressed(
            path,
            t=self.t,
            q=self.q,
            v=self.v,
            s=self.s,
            controller_state=self.controller_state,
            u=self.u,
            tau=self.tau,
            w=self.w,
            q_d=self.q_d,
            controller_labels=np.array(self.controller_labels),
            joint_names=np.array(self.joint_names),
        )

    def plot(self, axes=None, label: str | None = None):
        """Joint positions against q_d, the friction state (with the controller's estimate if it
        has one), and the torque: three stacked axes."""
        from .plots import plot_result

        return plot_result(self, axes=axes, label=label)
