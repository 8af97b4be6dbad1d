"""The summary of a finished campaign: failure probability with its Clopper–Pearson interval,
quantiles of every metric, the worst runs re-simulated with trajectories, and figures.

Conventions (also written into summary.md):

- the failure probability is over the *valid* runs (samples the models refuse are counted and
  reported, not simulated); a run fails when it diverges or breaks a limit of ``[failure]``;
- quantiles are order statistics (numpy's ``inverted_cdf``: an attained value, never an
  interpolation, so ``inf`` — "not settled" — is reported as it is) over the valid runs that did
  not diverge; NaN values (an energy ratio without disturbance) are left out and counted;
- the worst runs are the diverged ones first (earliest divergence first), then the largest
  values of ``rank_by``; each is simulated again on this machine with its full trajectory, and
  its metrics are compared with the stored ones (they must be identical).
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from ...sim.result import SimulationResult
from .engine import evaluate
from .metrics import METRICS, UNITS
from .plan import CampaignPlan

QUANTILES = (0.05, 0.5, 0.95, 0.99)


def clopper_pearson(failures: int, runs: int, confidence: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper–Pearson) two-sided confidence interval of a binomial proportion."""
    from scipy.stats import beta

    if runs < 1 or not 0 <= failures <= runs:
        raise ValueError(f"failures={failures}, runs={runs}: need 0 <= failures <= runs and runs >= 1")
    alpha = 1.0 - confidence
    lo = 0.0 if failures == 0 else float(beta.ppf(alpha / 2, failures, runs - failures + 1))
    hi = 1.0 if failures == runs else float(beta.ppf(1 - alpha / 2, failures + 1, runs - failures))
    return lo, hi


def metric_stats(values: np.ndarray) -> dict:
    """count, NaN count, min, quantiles, max and mean of one metric (inf kept, NaN left out)."""
    values = np.asarray(values, dtype=float)
    nan = int(np.count_nonzero(np.isnan(values)))
    v = values[~np.isnan(values)]
    out: dict = {"count": int(v.size), "nan": nan, "inf": int(np.count_nonzero(np.isinf(v)))}
    if v.size == 0:
        out.update({"min": None, "max": None, "mean": None, **{f"q{q:g}": None for q in QUANTILES}})
        return out
    qs = np.quantile(v, QUANTILES, method="inverted_cdf")
    out["min"] = float(np.min(v))
    for q, x in zip(QUANTILES, qs):
        out[f"q{q:g}"] = float(x)
    out["max"] = float(np.max(v))
    out["mean"] = float(np.mean(v)) if np.all(np.isfinite(v)) else (math.inf if np.any(v == math.inf) else None)
    return out


def _json_number(x):
    if x is None:
        return None
    if isinstance(x, float) and not math.isfinite(x):
        return "inf" if x > 0 else ("-inf" if x < 0 else None)
    return x


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating,)):
        return _json_number(float(obj))
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, float):
        return _json_number(obj)
    return obj


def worst_order(cols: dict, rank_by: str) -> np.ndarray:
    """Row order of the valid runs, worst first (diverged by time, then rank_by descending)."""
    valid = ~np.asarray(cols["invalid"], dtype=bool)
    rows = np.flatnonzero(valid)
    div = np.asarray(cols["diverged"], dtype=bool)[rows]
    at = np.asarray(cols["diverged_at"], dtype=float)[rows]
    val = np.asarray(cols[rank_by], dtype=float)[rows]
    key_val = np.where(np.isnan(val), -math.inf, val)
    # lexsort: last key is primary. diverged first, earliest first, then value descending, then run
    order = np.lexsort((np.asarray(cols["run"])[rows], -key_val, np.where(div, at, math.inf), ~div))
    return rows[order]


def resimulate(plan: CampaignPlan, runs, seeds, given=None) -> tuple[dict, SimulationResult | None, list]:
    """Simulate runs again on this machine with their trajectories (all cores)."""
    threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    out = evaluate(
        plan, np.asarray(runs, dtype=np.int64), np.asarray(seeds, dtype=np.int64), given, threads=threads, keep=True
    )
    return out["columns"], out["result"], out["rows"]


def _same(a, b) -> bool:
    a, b = float(a), float(b)
    return (math.isnan(a) and math.isnan(b)) or a == b


def build_summary(plan: CampaignPlan, table, envelope, worst_case=None) -> tuple[dict, dict]:
    """(summary dict, trajectories of the worst runs by run index) from the finished table."""
    cols = {name: table.column(name).to_numpy(zero_copy_only=False) for name in table.column_names}
    n_runs = len(cols["run"])
    invalid = np.asarray(cols["invalid"], dtype=bool)
    diverged = np.asarray(cols["diverged"], dtype=bool)
    failed_col = np.asarray(cols["failed"], dtype=bool)
    valid = ~invalid
    n_valid = int(valid.sum())
    k = int((failed_col & valid).sum())
    failure = {
        "criteria": {"diverged": True, **{m: f"> {v:g}" for m, v in plan.failure.items()}},
        "failed": k,
        "valid_runs": n_valid,
        "probability": None,
        "ci95": None,
        "method": "Clopper-Pearson",
    }
    if n_valid:
        failure["probability"] = k / n_valid
        failure["ci95"] = list(clopper_pearson(k, n_valid))
    ok = valid & ~diverged
    stats = {name: metric_stats(cols[name][ok]) for name in plan.metric_names}
    order = worst_order(cols, plan.rank_by)[: plan.worst]
    worst, trajectories = [], {}
    if len(order):
        runs, seeds = cols["run"][order], cols["seed"][order]
        again, result, rows = resimulate(plan, runs, seeds)
        for j, r in enumerate(order):
            metrics = {m: float(cols[m][r]) for m in plan.metric_names}
            reproduced = all(_same(cols[m][r], again[m][j]) for m in plan.metric_names) and bool(
                again["diverged"][j]
            ) == bool(cols["diverged"][r])
            entry = {
                "run": int(cols["run"][r]),
                "seed": int(cols["seed"][r]),
                "rank_by": plan.rank_by,
                "value": float(cols[plan.rank_by][r]),
                "diverged": bool(cols["diverged"][r]),
                "reason": str(cols["reason"][r]),
                "failed": bool(failed_col[r]),
                "parameters": {name: float(cols[name][r]) for name in plan.knob_names},
                "metrics": metrics,
                "reproduced": reproduced,
            }
            worst.append(entry)
            if result is not None and j in rows:
                trajectories[int(cols["run"][r])] = run_arrays(result, rows.index(j))
    summary = {
        "campaign": plan.name,
        "digest": plan.digest,
        "runs": n_runs,
        "seed": plan.seed,
        "controller": {
            "type": plan.controller,
            **{k: v for k, v in plan.recipe.items() if k in ("gamma", "rho", "residual_13", "residual_14")},
            **plan.description["controller"],
        },
        "horizon": plan.horizon,
        "dt": plan.dt,
        "chunk_runs": plan.chunk_runs,
        "chunks": plan.chunks,
        "valid_runs": n_valid,
        "invalid_runs": int(invalid.sum()),
        "diverged_runs": int((diverged & valid).sum()),
        "failure": failure,
        "metrics": stats,
        "units": {m: UNITS.get(m.split("[")[0], "") for m in plan.metric_names},
        "knobs": {kn.name: kn.describe() for kn in plan.knobs},
        "disturbances": plan.description["disturbances"],
        "worst_runs": worst,
        "worst_case": None if worst_case is None else worst_case.summary(),
        "envelope": None if envelope is None else {"bins": int(len(envelope["t"]))},
    }
    return _clean(summary), trajectories


def run_arrays(result: SimulationResult, j: int) -> dict:
    return {
        "t": result.t,
        "q": result.x[j][:, : result.dof] + result.q_d,
        "v": result.x[j][:, result.dof : 2 * result.dof],
        "s": result.x[j][:, 2 * result.dof :],
        "u": result.u[j],
        "tau": result.tau[j],
        "controller_state": result.controller_state[j],
        "w": result.w[j],
        "q_d": result.q_d,
    }


# ------------------------------------------------------------------------------------- files


def _fmt(x, unit: str = "") -> str:
    if x is None:
        return "—"
    if isinstance(x, str):
        return "∞" if x == "inf" else x
    if x == math.inf:
        return "∞"
    return f"{x:.4g}"


def summary_markdown(s: dict, figures: list[str]) -> str:
    f = s["failure"]
    lines = [f"# Robustness campaign: {s['campaign']}", ""]
    ctrl = s["controller"]
    lines += [
        f"- controller: `{ctrl['type']}`"
        + (f" (γ = {ctrl['gamma']:g}, ρ = {ctrl['rho']:g})" if "gamma" in ctrl else ""),
        f"- {s['runs']} runs (seed {s['seed']}), {s['horizon']:g} s at dt = {s['dt']:g} s, "
        f"{s['chunks']} chunks of {s['chunk_runs']}",
        f"- valid runs: {s['valid_runs']}; refused samples: {s['invalid_runs']}; diverged: {s['diverged_runs']}",
        "",
    ]
    crit = ", ".join(["diverged"] + [f"{m} {v}" for m, v in f["criteria"].items() if m != "diverged"])
    lines += ["## Failure probability", "", f"A run fails when: {crit}.", ""]
    if f["probability"] is None:
        lines.append("No valid run: no failure probability.")
    else:
        lo, hi = f["ci95"]
        lines.append(
            f"**{f['failed']} of {f['valid_runs']} runs failed: p = {f['probability']:.4g}, "
            f"95 % Clopper–Pearson interval [{lo:.4g}, {hi:.4g}].**"
        )
    lines += [
        "",
        "## Metrics (valid runs that did not diverge)",
        "",
        "| metric | unit | min | 5 % | median | 95 % | 99 % | max | NaN |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name in METRICS:
        m = s["metrics"][name]
        lines.append(
            f"| {name} | {s['units'][name]} | {_fmt(m['min'])} | {_fmt(m['q0.05'])} | {_fmt(m['q0.5'])} | "
            f"{_fmt(m['q0.95'])} | {_fmt(m['q0.99'])} | {_fmt(m['max'])} | {m['nan']} |"
        )
    lines += [
        "",
        "Quantiles are attained values (order statistics); ∞ is a joint not settled by the horizon. "
        "Per-joint metrics are in summary.json.",
        "",
    ]
    lines += ["## Uncertainty", "", "| knob | nominal | lo | hi | distribution |", "|---|---|---|---|---|"]
    for name, k in s["knobs"].items():
        dist = k["dist"] + (f" (σ = {k['sigma']:.4g})" if k["dist"] == "normal" else "")
        lines.append(f"| {name} | {_fmt(k['nominal'])} | {_fmt(k['lo'])} | {_fmt(k['hi'])} | {dist} |")
    lines += ["", "## Worst runs (re-simulated with trajectories)", ""]
    if s["worst_runs"]:
        lines += [
            f"| run | seed | {s['worst_runs'][0]['rank_by']} | diverged | failed | reproduced |",
            "|---|---|---|---|---|---|",
        ]
        for w in s["worst_runs"]:
            lines.append(
                f"| {w['run']} | {w['seed']} | {_fmt(w['value'])} | "
                f"{w['reason'] if w['diverged'] else 'no'} | {'yes' if w['failed'] else 'no'} | "
                f"{'yes' if w['reproduced'] else 'NO'} |"
            )
    else:
        lines.append("None.")
    wc = s.get("worst_case")
    if wc:
        lines += [
            "",
            "## Worst-case search (differential evolution over the box)",
            "",
            f"Maximised `{wc['metric']}`: {_fmt(wc['value'])}"
            + (" (diverged)" if wc["diverged"] else "")
            + f" after {wc['evaluations']} runs in {wc['generations']} generations; the campaign's worst was "
            f"{_fmt(wc['campaign_worst'])}. {wc['message']}",
            "",
            "| knob | worst case | nominal | lo | hi |",
            "|---|---|---|---|---|",
        ]
        for name, v in wc["parameters"].items():
            k = s["knobs"][name]
            lines.append(f"| {name} | {_fmt(v)} | {_fmt(k['nominal'])} | {_fmt(k['lo'])} | {_fmt(k['hi'])} |")
    if figures:
        lines += ["", "## Figures", ""] + [f"![{name}]({name})" for name in figures]
    lines.append("")
    return "\n".join(lines)


def write_figures(
    tmp, plan: CampaignPlan, table, envelope, trajectories: dict, summary: dict, worst_case=None
) -> list[str]:
    """The figures into the folder ``tmp``: histograms of the metrics, the envelope of every run
    with the worst one, the worst run's and the worst case's trajectories; returns their names."""
    import matplotlib

    matplotlib.use("Agg", force=False)

    cols = {name: table.column(name).to_numpy(zero_copy_only=False) for name in list(METRICS) + ["diverged", "invalid"]}
    ok = ~cols["diverged"].astype(bool) & ~cols["invalid"].astype(bool)
    names = [_histograms(tmp / "histograms.png", plan, cols, ok, summary["campaign"])]
    worst_run = summary["worst_runs"][0]["run"] if summary["worst_runs"] else None
    traj = trajectories.get(worst_run) if worst_run is not None else None
    if envelope is not None and np.any(np.isfinite(envelope["e_min"])):
        title = (
            f"{summary['campaign']}\nmin–max envelope of the {int(ok.sum())} runs that did not diverge, "
            "and the worst run"
        )
        names.append(_envelope_figure(tmp / "envelope.png", plan, envelope, traj, worst_run, title))
    if traj is not None:
        names.append(
            _trajectory_figure(
                tmp / "worst_run.png",
                traj,
                plan,
                f"worst run {worst_run} ({plan.rank_by} = {_fmt(summary['worst_runs'][0]['value'])})",
            )
        )
    if worst_case is not None and worst_case.trajectory is not None:
        names.append(
            _trajectory_figure(
                tmp / "worst_case.png",
                worst_case.trajectory,
                plan,
                f"worst case found: {worst_case.metric} = {_fmt(worst_case.value)}",
            )
        )
    return names


def _histograms(path, plan: CampaignPlan, cols: dict, ok: np.ndarray, campaign: str) -> str:
    """One histogram per metric over the runs ``ok`` (∞ and NaN counted in the title), with the
    failure limit; returns the file's name."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5))
    for ax, name in zip(axes.flat, METRICS):
        v = cols[name][ok].astype(float)
        finite = v[np.isfinite(v)]
        extra = []
        if np.any(np.isinf(v)):
            extra.append(f"{int(np.isinf(v).sum())} ∞")
        if np.any(np.isnan(v)):
            extra.append(f"{int(np.isnan(v).sum())} NaN")
        if finite.size:
            ax.hist(finite, bins=min(50, max(5, int(math.sqrt(finite.size)))), color="C0", alpha=0.8)
        else:
            ax.text(
                0.5,
                0.5,
                "no finite value" + (" (no run settled)" if name == "settling_time" else ""),
                ha="center",
                va="center",
                transform=ax.transAxes,
                fontsize=9,
            )
        if name in plan.failure:
            ax.axvline(plan.failure[name], color="C3", ls="--", lw=1, label="failure limit")
            ax.legend(fontsize=7)
        ax.set_title(f"{name} [{UNITS[name]}]" + (f" ({', '.join(extra)} not shown)" if extra else ""), fontsize=9)
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{campaign}: {int(ok.sum())} runs that did not diverge", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path.name


def _envelope_figure(path, plan: CampaignPlan, envelope: dict, traj: dict | None, worst_run, title: str) -> str:
    """The min–max envelope of q and τ over every run, per joint, and the worst run's trajectory
    when there is one; returns the file's name."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    t = np.append(envelope["t"], plan.horizon)  # bin starts, then the end of the last bin

    def edge(v):
        return np.append(v, v[-1])

    for i in range(plan.dof):
        axes[0].fill_between(
            t,
            edge(envelope["e_min"][i] + plan.q_d[i]),
            edge(envelope["e_max"][i] + plan.q_d[i]),
            step="post",
            color=f"C{i}",
            alpha=0.25,
            label=f"q{i + 1}: min–max of all runs",
        )
        axes[0].axhline(plan.q_d[i], color=f"C{i}", ls="--", lw=0.8)
        axes[1].fill_between(
            t,
            edge(envelope["tau_min"][i]),
            edge(envelope["tau_max"][i]),
            step="post",
            color=f"C{i}",
            alpha=0.25,
            label=f"τ{i + 1}: min–max of all runs",
        )
        if traj is not None:
            axes[0].plot(traj["t"], traj["q"][:, i], color=f"C{i}", lw=1, label=f"q{i + 1}, worst run {worst_run}")
            axes[1].plot(traj["t"], traj["tau"][:, i], color=f"C{i}", lw=1, label=f"τ{i + 1}, worst run")
    axes[0].set_ylabel("q [rad]")
    axes[1].set_ylabel("τ [N m]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5))
    axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path.name


def _trajectory_figure(path, traj: dict, plan: CampaignPlan, title: str) -> str:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for i in range(plan.dof):
        axes[0].plot(traj["t"], traj["q"][:, i], color=f"C{i}", label=f"q{i + 1}")
        axes[0].axhline(plan.q_d[i], color=f"C{i}", ls="--", lw=0.8)
        axes[1].plot(traj["t"], traj["s"][:, i], color=f"C{i}", label=f"s{i + 1} (friction state)")
        axes[2].plot(traj["t"], traj["tau"][:, i], color=f"C{i}", label=f"τ{i + 1}")
    for ax, label in zip(axes, ("q [rad]", "friction state", "τ [N m]")):
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    axes[2].set_xlabel("t [s]")
    axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path.name


def write_summary(out, plan: CampaignPlan, store, worst_case=None) -> dict:
    """Write summary.json, summary.md, the figures and the worst runs' trajectories into ``out``
    (all or nothing); returns the summary dict."""
    from ..._files import staged_output

    table = store.table()
    envelope = store.envelope()
    summary, trajectories = build_summary(plan, table, envelope, worst_case)
    with staged_output(out, replace=True) as tmp:  # the campaign's own folder: a resume rewrites them
        figures = write_figures(tmp, plan, table, envelope, trajectories, summary, worst_case)
        arrays = {f"run{run}.{key}": value for run, traj in trajectories.items() for key, value in traj.items()}
        files = list(figures)
        if arrays:
            np.savez_compressed(tmp / "worst_runs.npz", **arrays)
            files.append("worst_runs.npz")
        if worst_case is not None and worst_case.trajectory is not None:
            np.savez_compressed(tmp / "worst_case.npz", **worst_case.trajectory)
            files.append("worst_case.npz")
        summary["files"] = ["summary.json", "summary.md"] + files
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        (tmp / "summary.md").write_text(summary_markdown(summary, figures))
    return summary
