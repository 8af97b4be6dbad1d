"""Every controller family tuned to one spec, compared on that spec's arm (any arm: the UR5, the
Panda, a URDF of your own): ``nlhinf compare --spec FILE``.

The paper's comparison (:mod:`nlhinf.study.compare`) is built around the 2-DOF arm's cases; this
one takes any spec (:mod:`nlhinf.tuning.spec`), with its [move] if it has one, and for every
family of the spec (tuned with the same spec, optimizer, seed and budget, or read from a file of
``nlhinf tune --out``) reports:

- **the move** on the nominal true plant (the spec's true friction when it has one), over the
  spec's horizon: settling time (2 % band of the move, from the move's start), overshoot, final
  error, IAE ∫|q − q_d| dt and tracking IAE ∫|q − r(t)| dt (worst joint; the move's own share
  of the first, ∫|r − q_d| dt, is the same for every controller), peak |τ| (worst joint, as a fraction of that joint's
  limit) and peak |q̇| as a fraction of the URDF's velocity limit (worst joint);
- **the spec's requirements** as the tuner scores them (every true plant and case of the spec);
- **sensor-noise torque**: rms of u = τ − G(q_d) from white sensor noise of the spec's
  ``noise_rms``, from equilibrium on the nominal plant (as the tuner measures it);
- **a Monte Carlo** of ``mc`` true plants with every coefficient (each body's inertia scale, each
  friction parameter) drawn uniformly in ±``mc_fraction`` (``Plant.varied("random", seed)``), the
  same move: the fraction stable (bounded and at rest at the end) and the worst IAE and settling;
- **sampled-data margins** (formulation §11), as the 2-DOF comparison reports them: each
  family's loop at q_d on the nominal (design) plant, held and discretized at the spec's period
  (:func:`nlhinf.analysis.sampled_data.analyze`): the largest stable period without and with
  one extra sample of delay and the delay margin in samples;
- **a figure** (``move.png``): per joint the tracking error q − r(t) and the torque of every
  family along the nominal move.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._files import staged_output
from ..analysis.metrics import response_metrics
from ..control.tracking import tracking
from ..errors import DivergenceError
from ..sim.simulate import simulate_batch
from ..tuning.families import get_family
from ..tuning.record import load_tuned
from ..tuning.spec import STATE_BOUND, Spec
from ..tuning.tune import build, evaluate, tune_families
from .compare import monte_carlo_plants
from .contenders import SAMPLED_MAX_DELAY, SAMPLED_T_MAX

FILES = ("comparison.md", "comparison.json", "move.png")


@dataclass
class SpecComparison:
    """The result of :func:`compare_spec`: per family, its row of measures (JSON-ready)."""

    spec: Spec
    rows: dict = field(default_factory=dict)
    mc_runs: int = 0
    mc_fraction: float = 0.2
    seed: int = 0
    params: dict = field(default_factory=dict)
    moves: dict = field(default_factory=dict)  # family -> its nominal move run (for the figure)

    def table(self) -> str:
        """The markdown table of the rows."""
        head = (
            "| family | settling [s] | overshoot [%] | final error [mrad] | IAE [mrad s] | tracking IAE [mrad s] | "
            "peak τ / limit | "
            "peak q̇ / limit | meets spec | noise τ rms [N m] | MC stable | MC worst IAE [mrad s] | "
            "MC worst settling [s] | stable up to [ms] | +1 delay [ms] | delay margin [samples] |"
        )
        lines = [head, "|" + "---|" * (head.count("|") - 1)]
        for r in self.rows.values():
            if "error" in r:
                lines.append(f"| {r['label']} | " + " | ".join(["—"] * (head.count("|") - 2)) + " |")
                continue
            lines.append(
                f"| {r['label']} | {_f(r['settling_time'])} | {_f(r['overshoot'], 2)} | "
                f"{_f(1e3 * r['final_error'], 3)} | "
                f"{_f(1e3 * r['iae'], 3)} | {_f(1e3 * r['tracking_iae'], 3)} | "
                f"{_f(r['peak_torque_ratio'], 2)} | {_f(r['peak_speed_ratio'], 2)} | "
                f"{'yes' if r['meets_spec'] else 'no: ' + ', '.join(r['violated'])} | {_f(r['noise_torque'], 3)} | "
                f"{r['mc_stable']}/{self.mc_runs} | {_f(1e3 * r['mc_worst_iae'], 2)} | "
                f"{_f(r['mc_worst_settling'])} | {_sampled_cells(r)} |"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready: the spec, the Monte Carlo settings, the rows and the parameters used."""
        return {
            "spec": self.spec.to_dict(),
            "mc": {"runs": self.mc_runs, "fraction": self.mc_fraction, "seed": self.seed},
            "rows": {k: {kk: _json(vv) for kk, vv in v.items()} for k, v in self.rows.items()},
            "params": self.params,
        }

    def write(self, out_dir, replace: bool = False) -> list[Path]:
        """comparison.md, comparison.json and move.png into ``out_dir``, all or nothing."""
        md = f"# {self.spec.name}: every family tuned to the same spec\n\n{self.table()}\n{SAMPLED_NOTE}\n"
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        fig = move_figure(self)
        try:
            with staged_output(out_dir, names=FILES, replace=replace) as stage:
                (stage / "comparison.md").write_text(md, encoding="utf-8")
                (stage / "comparison.json").write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
                fig.savefig(stage / "move.png", dpi=110)
        finally:
            plt.close(fig)
        return [Path(out_dir) / f for f in FILES]


def _f(v, digits=3) -> str:
    v = float(v)
    return "∞" if v == math.inf else ("—" if not math.isfinite(v) else f"{v:.{digits}g}")


def _json(v):
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def _q0(spec: Spec) -> np.ndarray:
    return np.asarray(spec.q0, dtype=float)


def _move_runs(spec: Spec, controller, plants, horizon):
    c = tracking(controller, spec.move) if spec.move is not None else controller
    res = simulate_batch(
        plants, c, horizon=horizon, dt=spec.dt, control_every=spec.control_every, q0=_q0(spec), state_bound=STATE_BOUND
    )
    return res, response_metrics(res, _q0(spec), band=spec.requirements.band)


def _tracking_iae(spec: Spec, res) -> float:
    """∫|q − r(t)| dt of the first run, worst joint (r = q_d for a step)."""
    q = res.q[0]
    r = spec.move.at(res.t)[0] if spec.move is not None else np.asarray(spec.q_d)[None, :]
    return float(np.max(np.sum(np.abs(q - r)[:-1], axis=0) * spec.dt))


def compare_spec(
    spec: Spec, tuned=None, *, budget=None, mc: int = 100, mc_fraction: float = 0.2, seed: int = 0, progress=None
) -> SpecComparison:
    """Every family of ``spec`` (tuned now, or from ``tuned``: a file of ``nlhinf tune --out`` for
    this spec) on the spec's move, its requirements, sensor noise and a Monte Carlo; see the
    module docstring.

    Parameters
    ----------
    spec : Spec
        The spec (a robot's: ``[plant] robot``, ``[move]``).
    tuned : path, optional
        A tuned-designs file; its spec must be ``spec``. Default: tune every family now.
    budget : int, optional
        Tuning budget per family when tuning now (default: the spec's).
    mc : int
        Monte Carlo plants (≥ 0).
    mc_fraction : float
        Their coefficient spread, in [0, 1).
    seed : int
        The first Monte Carlo seed.
    """
    if tuned is not None:
        tuned_spec, params, _ = load_tuned(tuned)
        if tuned_spec.to_dict() != spec.to_dict():
            from ..tuning.spec import SpecError

            raise SpecError(f"--tuned {tuned}: its spec is not the spec given (tune it with this spec)")
    else:
        results = tune_families(spec, budget=budget, progress=progress)
        params = {r.family.name: r.best.params for r in results}
    base = spec.true_plants()[0][1]
    mc_plants, _, _ = monte_carlo_plants(base, mc, seed, mc_fraction) if mc else ([], [], [])
    arm = spec.plant.arm
    v_lim = np.asarray(getattr(arm, "velocity_limit", np.full(spec.plant.dof, np.inf)), dtype=float)
    limit = spec.plant.limits
    out = SpecComparison(
        spec, mc_runs=len(mc_plants), mc_fraction=mc_fraction, seed=seed, params={k: dict(v) for k, v in params.items()}
    )
    for name, p in params.items():
        fam = get_family(name)
        row: dict = {"label": fam.label}
        try:
            controller = build(name, p, spec)
            ev = evaluate(controller, spec, p)
            res, m = _move_runs(spec, controller, [base], spec.horizon)
        except DivergenceError as exc:
            out.rows[name] = {**row, "error": str(exc)}
            continue
        row.update(
            settling_time=float(np.max(m["settling_time"][0])),
            overshoot=float(np.max(m["overshoot_pct"][0])),
            final_error=float(np.max(m["final_error"][0])),
            iae=float(np.max(m["iae"][0])),
            tracking_iae=_tracking_iae(spec, res),
            peak_torque_ratio=float(np.max(np.max(np.abs(res.tau[0]), axis=0) / limit)),
            peak_speed_ratio=float(np.max(np.max(np.abs(res.v[0]), axis=0) / v_lim)),
            meets_spec=ev.meets_spec,
            violated=list(ev.violated),
            noise_torque=float(ev.values.get("noise_torque", math.nan)),
            **sampled_margins(controller, spec),
        )
        out.moves[name] = res[0]
        if mc_plants:
            _, mm = _move_runs(spec, controller, mc_plants, spec.horizon)
            stable = ~mm["diverged"] & np.all(mm["tail_speed"] <= spec.requirements.rest_speed, axis=1)
            row.update(
                mc_stable=int(np.sum(stable)),
                mc_worst_iae=float(np.max(mm["iae"])) if stable.all() else math.inf,
                mc_worst_settling=float(np.max(mm["settling_time"])) if stable.all() else math.inf,
            )
        else:
            row.update(mc_stable=0, mc_worst_iae=math.nan, mc_worst_settling=math.nan)
        out.rows[name] = row
    return out


#: What the sampled-data columns of the table are (written under it).
SAMPLED_NOTE = (
    "\nSampled-data columns (formulation §11): the loop at q_d on the nominal (design) plant, held by a "
    "zero-order hold and exactly discretized, the controller as its own one-step map re-built for each period: "
    "the largest period up to which it is stable, the same with one extra sample of delay, and the extra "
    f"samples of delay it tolerates at the spec's period (searched up to {1e3 * SAMPLED_T_MAX:g} ms and "
    f"{SAMPLED_MAX_DELAY} samples)."
)


def sampled_margins(controller, spec: Spec) -> dict:
    """The sampled-data margins of a family's controller (about q_d, untracked) on the spec's
    nominal plant at its period, as :func:`nlhinf.study.compare.sampled_data_margins` finds them."""
    from ..analysis.sampled_data import analyze

    r = analyze(controller, spec.plant, period=spec.period, t_max=SAMPLED_T_MAX, max_delay=SAMPLED_MAX_DELAY)
    return {
        "largest_stable_period": float(r.largest_stable_period),
        "largest_stable_period_delayed": float(r.largest_stable_period_delayed),
        "delay_margin": int(r.delay_margin),
    }


def _sampled_cells(row: dict) -> str:
    def period(v):
        return f"≥ {1e3 * SAMPLED_T_MAX:g}" if v == math.inf else f"{1e3 * v:.3g}"

    d = row["delay_margin"]
    delay = "unstable" if d < 0 else (f"≥ {d}" if d >= SAMPLED_MAX_DELAY else str(d))
    return f"{period(row['largest_stable_period'])} | {period(row['largest_stable_period_delayed'])} | {delay}"


def move_figure(result: SpecComparison):
    """Per joint (rows) the tracking error q − r(t) and the torque τ (columns) of every family
    along the nominal move, in the colours and line widths of the 2-DOF comparison's figures."""
    import matplotlib.pyplot as plt

    spec = result.spec
    n = spec.plant.dof
    fig, axes = plt.subplots(n, 2, figsize=(12, 1.7 * n + 1.2), sharex=True, squeeze=False)
    names = spec.plant.arm.joint_names if hasattr(spec.plant.arm, "joint_names") else [f"q{i + 1}" for i in range(n)]
    for k, (name, run) in enumerate(result.moves.items()):
        label = result.rows[name]["label"]
        r = spec.move.at(run.t)[0] if spec.move is not None else np.asarray(spec.q_d)[None, :]
        for i in range(n):
            axes[i, 0].plot(run.t, 1e3 * (run.q[:, i] - r[:, i]), color=f"C{k}", lw=1.0, label=label)
            axes[i, 1].plot(run.t, run.tau[:, i], color=f"C{k}", lw=0.8, label=label)
    for i in range(n):
        axes[i, 0].set_ylabel(f"{names[i]}\nq − r [mrad]", fontsize=8)
        axes[i, 1].set_ylabel("τ [N m]", fontsize=8)
        for ax in axes[i]:
            ax.grid(True, alpha=0.3)
            if spec.move is not None:
                ax.axvline(spec.move.duration, color="k", ls="--", lw=0.7)
    axes[0, 0].set_title("tracking error q − r(t) (dashed: the move's end)", fontsize=10)
    axes[0, 1].set_title("torque", fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle(f"{spec.name}: the nominal move, every family", fontsize=11)
    fig.tight_layout()
    return fig
