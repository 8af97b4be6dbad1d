"""The paper's simulation study end to end (formulation §8–§9): γ-iteration, the design at
γ = 350, cases 1 and 2 in C++, Figure 1, the L2-gain experiment and an honest report."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from . import l2gain, paper_values
from ._files import staged_output
from .errors import InfeasibleProblemError
from .metrics import summarize
from .progress import Progress
from .regulator import Regulator
from .scenario import Scenario, paper_case
from .simulation import SimulationResult, simulate
from .synthesis import gamma_iteration, linearize, residuals_of, synthesize


@dataclass
class CaseResult:
    """One simulated case: the scenario, the run and its summary numbers."""

    scenario: Scenario
    result: SimulationResult
    summary: dict


@dataclass
class StudyResult:
    """Everything :func:`reproduce` computed; ``write(out_dir)`` saves it."""

    search: object
    design: object
    cases: list
    l2: dict
    paper: dict
    leak_sensitivity: list = field(default_factory=list)

    def summary(self) -> dict:
        """The JSON-ready summary (also written as summary.json)."""
        d = self.design
        return {
            "gamma_star": self.search.gamma_star,
            "gamma_star_bracket": [self.search.gamma_lower, self.search.gamma_star],
            "gamma_star_failed_condition_below": self.search.failed_condition,
            "gamma_iterations": self.search.iterations,
            "design": {"gamma": d.gamma, "eps": d.eps, "rho": d.rho, "v_bar": d.v_bar, "q_d": list(d.q_d),
                       "P": d.P.tolist(), "Z": d.Z.tolist(),
                       "residual_13": d.residual_P, "residual_14": d.residual_Z,
                       "closed_loop_eigenvalues_synthesis_model": _complex_list(d.closed_loop_eigenvalues),
                       "closed_loop_eigenvalues_true_plant": _complex_list(d.closed_loop_eigenvalues_literal)},
            "cases": {c.scenario.name: {**c.summary, "variation": c.scenario.variation,
                                        "disturbance": list(c.scenario.disturbance),
                                        "horizon": c.scenario.horizon, "dt": c.scenario.dt}
                      for c in self.cases},
            "l2_gain": self.l2,
            "paper_comparison": self.paper,
            "gamma_star_vs_v_bar": self.leak_sensitivity,
        }

    def figure(self):
        """Figure 1: columns case 1 and case 2; rows q vs q_d, Fd with F̂, torque."""
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(3, len(self.cases), figsize=(12, 9), sharex=True, squeeze=False)
        for j, case in enumerate(self.cases):
            case.result.plot(axes=axes[:, j])
            axes[0, j].set_title(case.scenario.name + (" — no disturbance, nominal" if j == 0 else
                                 f" — w = {case.scenario.disturbance[0]:g}, {case.scenario.variation} parameters"),
                                 fontsize=10)
        fig.suptitle(f"Nonlinear H∞ regulator, γ = {self.design.gamma:g}, ε = {self.design.eps:g}, "
                     f"ρ = {self.design.rho:g} (γ* = {self.search.gamma_star:.4g})", fontsize=11)
        fig.tight_layout()
        return fig

    def plot(self):
        """Figure 1 as a matplotlib Figure (same as :meth:`figure`)."""
        return self.figure()

    def write(self, out_dir) -> list[Path]:
        """Write figure1.png, caseN.npz/.csv, summary.json and report.md into out_dir.

        Files are first written to a temporary folder beside out_dir, then moved into place,
        so an error leaves no half-written file.
        """
        names = []
        with staged_output(out_dir) as tmp:
            fig = self.figure()
            fig.savefig(tmp / "figure1.png", dpi=110)
            import matplotlib.pyplot as plt

            plt.close(fig)
            names.append("figure1.png")
            for k, case in enumerate(self.cases, start=1):
                r = case.result
                r.to_npz(tmp / f"case{k}.npz")
                r.to_csv(tmp / f"case{k}.csv")
                names += [f"case{k}.npz", f"case{k}.csv"]
            (tmp / "summary.json").write_text(json.dumps(self.summary(), indent=2) + "\n")
            (tmp / "report.md").write_text(report_markdown(self))
            names += ["summary.json", "report.md"]
        return [Path(out_dir) / name for name in names]


def _complex_list(values) -> list:
    return [[float(np.real(v)), float(np.imag(v))] for v in values]


def run_case(design, scenario: Scenario) -> CaseResult:
    """Simulate one scenario with the design's regulator (nominal model) on the scenario's plant."""
    reg = Regulator(design)
    result = simulate(scenario.true_plant(), reg, horizon=scenario.horizon, dt=scenario.dt,
                      control_every=scenario.control_every, q0=scenario.q0, v0=scenario.v0, Fd0=scenario.Fd0,
                      xi0=scenario.xi0, disturbance=np.array(scenario.disturbance) if any(scenario.disturbance) else None,
                      state_bound=scenario.state_bound)
    return CaseResult(scenario, result, summarize(result, scenario.q0))


def paper_comparison(design) -> dict:
    """The printed P_ε, Z_ε against (13)/(14) in the plausible state orders and sign conventions."""
    model = design.model
    n = model.dof
    orders = {"(e1, e2, v1, v2, F1, F2)": np.arange(3 * n),
              "(e1, v1, F1, e2, v2, F2)": np.array([0, 2, 4, 1, 3, 5])}
    out = {"printed_gamma_star": paper_values.GAMMA_STAR, "ours_gamma_star": None,
           "printed_min_eig_P": float(np.linalg.eigvalsh(paper_values.P_EPS)[0]),
           "printed_min_eig_Z": float(np.linalg.eigvalsh(paper_values.Z_EPS)[0]),
           "ours_min_eig_P": float(np.linalg.eigvalsh(design.P)[0]),
           "ours_min_eig_Z": float(np.linalg.eigvalsh(design.Z)[0]),
           "lower_bound_min_eig_P_from_eps": None, "residuals": []}
    for order_name, order in orders.items():
        # printed matrix entry (i, j) is state order[i], order[j] in our ordering
        perm = np.zeros((3 * n, 3 * n))
        perm[order, np.arange(3 * n)] = 1.0
        for sign_name, sign in (("e = q − q_d", 1.0), ("x1 = q_d − q (paper's (30))", -1.0)):
            S = np.diag([sign] * n + [1.0] * 2 * n)
            T = S @ perm
            P = T @ paper_values.P_EPS @ T.T
            Z = T @ paper_values.Z_EPS @ T.T
            r13, r14 = residuals_of(P, Z, model, design.gamma, design.eps)
            out["residuals"].append({"order": order_name, "sign": sign_name, "residual_13": r13, "residual_14": r14})
    out["min_residual_13"] = min(r["residual_13"] for r in out["residuals"])
    out["min_residual_14"] = min(r["residual_14"] for r in out["residuals"])
    out["ours_residual_13"] = design.residual_P
    out["ours_residual_14"] = design.residual_Z
    return out


def reproduce(out_dir=None, *, horizon: float = 20.0, dt: float = 1e-3, variation: str = "+5%", seed: int = 0,
              l2_horizon: float = 60.0, progress: Progress | None = None) -> StudyResult:
    """Run the paper's study (see the module docstring); write the files if out_dir is given.

    Parameters
    ----------
    out_dir : path, optional
        Where to write figure1.png, case1/2.npz/.csv, summary.json and report.md.
    horizon, dt : float
        Simulated time and plant step [s] of the two cases (20 s and 1 ms by default).
    variation : {"+5%", "-5%", "random"}
        The parameter variation of case 2 (the paper does not give its sign).
    seed : int
        Seed of a random variation and of the L2 experiment's noise.
    l2_horizon : float
        Length [s] of each L2-gain experiment run.
    """
    progress = progress or Progress(6, enabled=False)
    base1 = replace(paper_case(1), horizon=horizon, dt=dt)
    base2 = replace(paper_case(2), horizon=horizon, dt=dt, variation=variation, seed=seed)
    plant, q_d = base1.plant, base1.q_d

    progress.step("γ-iteration at ρ = 1.45, ε = 0.8")
    search = gamma_iteration(plant, q_d, base1.rho, base1.eps, base1.v_bar)
    progress.step("design at γ = 350")
    design = synthesize(plant, q_d, base1.rho, base1.gamma, base1.eps, base1.v_bar)
    progress.step("simulating cases 1 and 2")
    cases = [run_case(design, base1), run_case(design, base2)]
    progress.step("L2-gain experiment")
    l2 = l2_summary(design, horizon=l2_horizon, dt=dt, seed=seed)
    progress.step("comparison with the printed values")
    paper = paper_comparison(design)
    paper["ours_gamma_star"] = search.gamma_star
    sensitivity = []
    for v_bar in (0.0, 0.01, 0.05, 0.2, 1.0):
        try:
            g = gamma_iteration(plant, q_d, base1.rho, base1.eps, v_bar).gamma_star
        except InfeasibleProblemError:
            g = None
        sensitivity.append({"v_bar": v_bar, "gamma_star": g})
    study = StudyResult(search, design, cases, l2, paper, sensitivity)
    if out_dir is not None:
        progress.step("writing files")
        study.write(out_dir)
    return study


def l2_summary(design, *, horizon: float, dt: float, seed: int) -> dict:
    """The linear H∞ norms and the nonlinear experiment from the equilibrium (formulation §9)."""
    n = design.model.dof
    synth = l2gain.hinf_norm(l2gain.linear_closed_loop(design))
    true_peak = l2gain.peak_of_true_loop(design)
    experiments = l2gain.empirical_l2(design, horizon=horizon, dt=dt, seed=seed, peak=true_peak)
    longer = l2gain.empirical_l2(design, horizon=4 * horizon, dt=dt, seed=seed, peak=true_peak)
    worst = max(experiments, key=lambda e: e.ratio)
    w2 = {e.horizon: e.ratio for e in experiments + longer if e.name == "pulse w2"}
    return {
        "gamma": design.gamma,
        "hinf_norm_synthesis_model": synth.value,
        "hinf_norm_synthesis_model_frequency": synth.frequency,
        "hinf_norm_true_linearization_w0_w1": true_peak.value,
        "hinf_norm_true_linearization_w0_w1_frequency": true_peak.frequency,
        "hinf_norm_true_linearization_w2": "infinite: n closed-loop poles at s = 0 integrate w2 (F − σ1 e is conserved)",
        "initial_condition": "x = 0, ξ = 0 (q = q_d): the L2 gain of (3)",
        "amplitude": 0.05,
        "experiments": [{"name": e.name, "ratio": e.ratio, "energy_w": e.energy_w, "energy_z": e.energy_z,
                         "horizon": e.horizon} for e in experiments + longer],
        "worst_ratio": worst.ratio,
        "worst_experiment": worst.name,
        "w2_pulse_ratio_by_horizon": {f"{k:g} s": v for k, v in sorted(w2.items())},
        "below_gamma": bool(worst.ratio < design.gamma),
        "n_joints": n,
    }


# ------------------------------------------------------------------------------------- report

def _mat(M) -> str:
    return "\n".join("    " + " ".join(f"{v:9.4g}" for v in row) for row in np.asarray(M))


def _eigs(values) -> str:
    return ", ".join(f"{v.real:.4g}{v.imag:+.4g}j" if abs(v.imag) > 1e-12 else f"{v.real:.4g}" for v in values)


def _regulation_sentence(study: StudyResult) -> str:
    parts = []
    for c in study.cases:
        sm = c.summary
        settled = [t for t in sm["settling_time_2pct"] if t is not None]
        state = ("settles (2 % band) by " + f"{max(settled):.1f} s" if len(settled) == len(sm["settling_time_2pct"])
                 else "has not settled within " + f"{c.scenario.horizon:g} s")
        parts.append(f"{c.scenario.name} {state}, ending with max abs(q − q_d) = {sm['max_abs_final_error']:.3g} rad "
                     f"and Fd = ({sm['final_Fd'][0]:.3g}, {sm['final_Fd'][1]:.3g}) N m")
    peak_u = max(max(c.summary["peak_abs_u"]) for c in study.cases)
    return ("; ".join(parts) + f". At γ = {study.design.gamma:g} the controller is nearly passive (peak abs(u) = "
            f"{peak_u:.3g} N m on top of G(q_d)), so convergence is slow and lightly damped; when the joints stop the Dahl state "
            "freezes, and a constant w2 keeps driving Fd, so in case 2 the position drifts over long horizons "
            "(formulation §8). Nothing was tuned to look like the paper's Figure 1.")


def report_markdown(study: StudyResult) -> str:
    d, s, p, l2 = study.design, study.search, study.paper, study.l2
    lines = ["# nlhinf — the paper's study, reproduced honestly", ""]
    lines += ["## Synthesis", "",
              f"- ρ = {d.rho:g}, ε = {d.eps:g}, v̄ = {d.v_bar} rad/s (synthesis leak Λ = σ1 v̄ FC⁻¹, formulation §5), "
              f"q_d = {list(d.q_d)} rad.",
              f"- γ* = **{s.gamma_star:.6g}** (bisection bracket [{s.gamma_lower:.6g}, {s.gamma_star:.6g}], "
              f"{s.iterations} steps; below γ* condition {s.failed_condition} fails). The paper prints γ* ≃ 100.",
              f"- Design at γ = {d.gamma:g}: residual of (13) {d.residual_P:.2e}, of (14) {d.residual_Z:.2e} (relative to ‖Q‖).",
              "", "P_ε (state order e1, e2, v1, v2, F1, F2):", "", "```", _mat(d.P), "```", "", "Z_ε:", "", "```", _mat(d.Z), "```", "",
              f"Closed-loop eigenvalues, synthesis model (leaky Dahl): {_eigs(d.closed_loop_eigenvalues)}", "",
              f"Closed-loop eigenvalues, true plant's linearization (no leak): {_eigs(d.closed_loop_eigenvalues_literal)}", "",
              "γ* depends on the leak v̄ that makes the problem well posed (v̄ = 0 is the literal paper: infeasible):", "",
              "| v̄ [rad/s] | γ* |", "|---|---|"]
    for row in study.leak_sensitivity:
        g = row["gamma_star"]
        lines.append(f"| {row['v_bar']:g} | " + ("∞ (infeasible, formulation §4)" if g is None else f"{g:.5g}") + " |")
    lines += ["", "## Simulations (C++ core, RK4, dt = %g s, zero-order-held control)" % study.cases[0].scenario.dt, "",
              "| | " + " | ".join(c.scenario.name for c in study.cases) + " |", "|---|" + "---|" * len(study.cases)]

    def row(label, fn):
        lines.append(f"| {label} | " + " | ".join(fn(c.summary, c) for c in study.cases) + " |")

    vec = lambda v: "(" + ", ".join(f"{x:.4g}" for x in v) + ")"  # noqa: E731
    row("disturbance w (each component)", lambda sm, c: f"{c.scenario.disturbance[0]:g}")
    row("plant parameters", lambda sm, c: "nominal" if c.scenario.variation == "none" else c.scenario.variation)
    row("final error q − q_d [rad]", lambda sm, c: vec(sm["final_error"]))
    row("settling time (2 % band)", lambda sm, c: ", ".join(sm["settling_text"]))
    row("overshoot [%]", lambda sm, c: vec(sm["overshoot_pct"]))
    row("peak abs(u) [N m]", lambda sm, c: vec(sm["peak_abs_u"]))
    row("peak abs(τ) [N m]", lambda sm, c: vec(sm["peak_abs_tau"]))
    row("final Fd [N m]", lambda sm, c: vec(sm["final_Fd"]))
    row("final F̂ [N m]", lambda sm, c: vec(sm["final_F_hat"]))
    row("√(∫abs(z)²/∫abs(w)²)", lambda sm, c: "— (w = 0)" if sm["energy_ratio"] is None else f"{sm['energy_ratio']:.4g}")
    lines += ["", "The energy ratio of these runs starts from q(0) = 0, not from the equilibrium q = q_d: it includes "
              "the initial-condition response and is **not** the L2 gain of (3).", "", "![Figure 1](figure1.png)", ""]
    lines += ["## L2 gain from the equilibrium (formulation §9)", "",
              f"- H∞ norm of the linearized closed loop w → z, synthesis model: {l2['hinf_norm_synthesis_model']:.4g} "
              f"(at ω = {l2['hinf_norm_synthesis_model_frequency']:.3g} rad/s) < γ = {d.gamma:g}.",
              f"- True linearization (no leak), from (w0, w1): {l2['hinf_norm_true_linearization_w0_w1']:.4g} "
              f"(at ω = {l2['hinf_norm_true_linearization_w0_w1_frequency']:.3g} rad/s); from w2: "
              f"{l2['hinf_norm_true_linearization_w2']}.",
              f"- Nonlinear C++ loop from x = 0, ξ = 0, amplitude {l2['amplitude']:g}:", "",
              "| disturbance | horizon [s] | √(∫abs(z)²/∫abs(w)²) |", "|---|---|---|"]
    for e in l2["experiments"]:
        lines.append(f"| {e['name']} | {e['horizon']:g} | {e['ratio']:.4g} |")
    lines += ["", f"Worst ratio {l2['worst_ratio']:.4g} ({l2['worst_experiment']}) against γ = {d.gamma:g}. "
              "The ratio for a w2 pulse grows with the horizon "
              + ", ".join(f"{v:.3g} at {k}" for k, v in l2["w2_pulse_ratio_by_horizon"].items())
              + ": a finite-energy w2 leaves the Dahl state shifted at rest, so z does not return to 0 "
              "(the conserved quantity F − σ1 e of formulation §4). The bound γ holds over these runs with a wide "
              "margin, but it cannot hold for all T for w2 on the true plant: the guarantee is the synthesis model's.", ""]
    lines += ["## Against the paper's printed values", "",
              f"- γ*: printed ≃ {p['printed_gamma_star']:g}; ours {p['ours_gamma_star']:.5g} (with v̄ = {d.v_bar}).",
              f"- Smallest eigenvalue: printed P_ε {p['printed_min_eig_P']:.3g}, Z_ε {p['printed_min_eig_Z']:.3g}; "
              f"ours P_ε {p['ours_min_eig_P']:.4g}, Z_ε {p['ours_min_eig_Z']:.4g}.",
              "- Residuals of the printed matrices in (13)/(14) (ours: "
              f"{p['ours_residual_13']:.1e} / {p['ours_residual_14']:.1e}):", "",
              "| state order | sign of e | residual (13) | residual (14) |", "|---|---|---|---|"]
    for r in p["residuals"]:
        lines.append(f"| {r['order']} | {r['sign']} | {r['residual_13']:.3g} | {r['residual_14']:.3g} |")
    lines += ["", "## What reproduces and what does not", "",
              "- **Does not reproduce: the printed P_ε and Z_ε.** In no plausible state order or sign convention do "
              f"they solve (13)/(14): the smallest residual is {p['min_residual_13']:.2g} for (13) and "
              f"{p['min_residual_14']:.2g} for (14), against ~1e-15 for ours. With ε = 0.8 a solution of (13) needs "
              "enough definiteness that the printed smallest eigenvalue (≈ 9e-4) rules it out, and the printed "
              "block pattern (zeros coupling positions and velocities of different joints) is incompatible with a "
              "measured position (formulation §6).",
              "- **Does not reproduce as stated: the synthesis itself.** The literal linearization has n "
              "uncontrollable modes at s = 0 (F − σ1(q − q_d) is conserved whatever u does), so (13) has no "
              "stabilizing solution for any γ and γ* = ∞ (formulation §4). We synthesize on the describing-function "
              f"model with leak v̄ = {d.v_bar} rad/s (§5); γ* then depends on v̄ (table above).",
              f"- **Comparable: γ* ≈ {s.gamma_star:.3g}** with the default v̄, the same order as the paper's ≃ 100; "
              "this is a consequence of our choice of v̄, not a confirmation.",
              "- **The regulation, qualitatively.** " + _regulation_sentence(study), ""]
    return "\n".join(lines)
