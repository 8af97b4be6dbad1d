"""The paper's simulation study end to end (formulation §8–§9): γ-iteration, the design at
γ = 350, cases 1 and 2 in C++, Figure 1, the L2-gain experiment and an honest report."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .._files import staged_output
from ..analysis import l2gain
from ..analysis.metrics import summarize
from ..control.hinf import HinfRegulator
from ..design.hinf import Design, GammaSearch, gamma_iteration, residuals_of, synthesize
from ..errors import InfeasibleProblemError
from ..progress import Progress
from ..sim.result import SimulationResult
from ..sim.simulate import simulate
from . import paper_values
from .report import report_markdown
from .scenario import Scenario, paper_case


@dataclass
class CaseResult:
    """One simulated case: the scenario, the run and its summary numbers."""

    scenario: Scenario
    result: SimulationResult
    summary: dict


@dataclass
class StudyResult:
    """Everything :func:`reproduce` computed; ``write(out_dir)`` saves it."""

    search: GammaSearch
    design: Design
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
            "design": {
                "gamma": d.gamma,
                "eps": d.eps,
                "rho": d.rho,
                "v_bar": d.v_bar,
                "q_d": list(d.q_d),
                "P": d.P.tolist(),
                "Z": d.Z.tolist(),
                "residual_13": d.residual_P,
                "residual_14": d.residual_Z,
                "closed_loop_eigenvalues_synthesis_model": _complex_list(d.closed_loop_eigenvalues),
                "closed_loop_eigenvalues_true_plant": _complex_list(d.closed_loop_eigenvalues_literal),
            },
            "cases": {
                c.scenario.name: {
                    **c.summary,
                    "variation": c.scenario.variation,
                    "disturbance": list(c.scenario.disturbance),
                    "horizon": c.scenario.horizon,
                    "dt": c.scenario.dt,
                }
                for c in self.cases
            },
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
            axes[0, j].set_title(
                case.scenario.name
                + (
                    " — no disturbance, nominal"
                    if j == 0
                    else f" — w = {case.scenario.disturbance[0]:g}, {case.scenario.variation} parameters"
                ),
                fontsize=10,
            )
        fig.suptitle(
            f"Nonlinear H∞ regulator, γ = {self.design.gamma:g}, ε = {self.design.eps:g}, "
            f"ρ = {self.design.rho:g} (γ* = {self.search.gamma_star:.4g})",
            fontsize=11,
        )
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


def run_case(scenario: Scenario, controller=None) -> CaseResult:
    """Simulate one scenario with its controller (nominal model; or the given one) on the
    scenario's true plant."""
    controller = scenario.make_controller() if controller is None else controller
    result = simulate(
        scenario.true_plant(),
        controller,
        horizon=scenario.horizon,
        dt=scenario.dt,
        control_every=scenario.control_every,
        q0=scenario.q0,
        v0=scenario.v0,
        s0=scenario.s0,
        controller_state0=scenario.xi0,
        disturbance=np.array(scenario.disturbance) if any(scenario.disturbance) else None,
        state_bound=scenario.state_bound,
        implementation=scenario.implementation,
    )
    return CaseResult(scenario, result, summarize(result, scenario.q0, rho=scenario.rho))


def paper_comparison(design) -> dict:
    """The printed P_ε, Z_ε against (13)/(14) in the plausible state orders and sign conventions."""
    model = design.model
    n = model.dof
    orders = {"(e1, e2, v1, v2, F1, F2)": np.arange(3 * n), "(e1, v1, F1, e2, v2, F2)": np.array([0, 2, 4, 1, 3, 5])}
    out: dict[str, Any] = {
        "printed_gamma_star": paper_values.GAMMA_STAR,
        "ours_gamma_star": None,
        "printed_min_eig_P": float(np.linalg.eigvalsh(paper_values.P_EPS)[0]),
        "printed_min_eig_Z": float(np.linalg.eigvalsh(paper_values.Z_EPS)[0]),
        "ours_min_eig_P": float(np.linalg.eigvalsh(design.P)[0]),
        "ours_min_eig_Z": float(np.linalg.eigvalsh(design.Z)[0]),
        "lower_bound_min_eig_P_from_eps": None,
        "residuals": [],
    }
    for order_name, order in orders.items():
        # printed matrix entry (i, j) is state order[i], order[j] in our ordering
        perm = np.zeros((3 * n, 3 * n))
        perm[order, np.arange(3 * n)] = 1.0
        for sign_name, sign in (("e = q − q_d", 1.0), ("x1 = q_d − q (paper's (30))", -1.0)):
            S = np.diag([sign] * n + [1.0] * 2 * n)
            T = S @ perm
            P = T @ paper_values.P_EPS @ T.T
            Z = T @ paper_values.Z_EPS @ T.T
            r13, r14 = residuals_of(P, Z, model, design.gamma)
            out["residuals"].append({"order": order_name, "sign": sign_name, "residual_13": r13, "residual_14": r14})
    out["min_residual_13"] = min(r["residual_13"] for r in out["residuals"])
    out["min_residual_14"] = min(r["residual_14"] for r in out["residuals"])
    out["ours_residual_13"] = design.residual_P
    out["ours_residual_14"] = design.residual_Z
    return out


def reproduce(
    out_dir=None,
    *,
    horizon: float = 20.0,
    dt: float = 1e-3,
    variation: str = "+5%",
    seed: int = 0,
    l2_horizon: float = 60.0,
    progress: Progress | None = None,
) -> StudyResult:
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
    problem = base1.problem()

    progress.step("γ-iteration at ρ = 1.45, ε = 0.8")
    search = gamma_iteration(problem)
    progress.step("design at γ = 350")
    design = synthesize(problem, base1.gamma)
    progress.step("simulating cases 1 and 2")
    regulator = HinfRegulator(design)
    cases = [run_case(base1, regulator), run_case(base2, regulator)]
    progress.step("L2-gain experiment")
    l2 = l2_summary(design, horizon=l2_horizon, dt=dt, seed=seed)
    progress.step("comparison with the printed values")
    paper = paper_comparison(design)
    paper["ours_gamma_star"] = search.gamma_star
    sensitivity = []
    for v_bar in (0.0, 0.01, 0.05, 0.2, 1.0):
        try:
            g = gamma_iteration(replace(problem, v_bar=v_bar)).gamma_star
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
        "hinf_norm_true_linearization_w2": (
            "infinite: n closed-loop poles at s = 0 integrate w2 (F − σ1 e is conserved)"
        ),
        "initial_condition": "x = 0, ξ = 0 (q = q_d): the L2 gain of (3)",
        "amplitude": 0.05,
        "experiments": [
            {"name": e.name, "ratio": e.ratio, "energy_w": e.energy_w, "energy_z": e.energy_z, "horizon": e.horizon}
            for e in experiments + longer
        ],
        "worst_ratio": worst.ratio,
        "worst_experiment": worst.name,
        "w2_pulse_ratio_by_horizon": {f"{k:g} s": v for k, v in sorted(w2.items())},
        "below_gamma": bool(worst.ratio < design.gamma),
        "n_joints": n,
    }
