"""The ``nlhinf`` command: reproduce the paper's study, synthesize a design, simulate a scenario.

A thin layer over the Python API (nlhinf.study, nlhinf.synthesis, nlhinf.scenario).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from ._files import staged_output, write_text_atomic
from .errors import ParameterError, SynthesisError
from .progress import Progress
from .study.scenario import ScenarioError


def _reproduce(args) -> int:
    from .study.paper import reproduce

    with Progress(6) as progress:
        study = reproduce(args.out, horizon=args.horizon, dt=args.dt, variation=args.variation, seed=args.seed,
                          progress=progress)
    s = study.summary()
    print(f"γ* = {s['gamma_star']:.6g} (paper: ≃ 100)   design γ = {s['design']['gamma']:g}, ε = {s['design']['eps']:g}, "
          f"ρ = {s['design']['rho']:g}, v̄ = {s['design']['v_bar']}")
    print(f"residuals (13) {s['design']['residual_13']:.1e}  (14) {s['design']['residual_14']:.1e};  printed P/Z: "
          f"(13) {s['paper_comparison']['min_residual_13']:.3g}  (14) {s['paper_comparison']['min_residual_14']:.3g} "
          "(do not reproduce)")
    print(f"{'case':<14}{'max|q-q_d| end':>16}{'settled (2%)':>16}{'peak|u|':>10}{'peak|tau|':>11}{'energy ratio':>14}")
    for name, c in s["cases"].items():
        settled = "yes" if all(t is not None for t in c["settling_time_2pct"]) else "no"
        ratio = c["energy_ratio"]
        print(f"{name:<14}{c['max_abs_final_error']:>16.4g}{settled:>16}{max(c['peak_abs_u']):>10.4g}"
              f"{max(c['peak_abs_tau']):>11.4g}{'— (w = 0)' if ratio is None else f'{ratio:.4g}':>14}")
    l2 = s["l2_gain"]
    print(f"L2 from equilibrium: worst ratio {l2['worst_ratio']:.4g} ({l2['worst_experiment']}) vs γ = {l2['gamma']:g}; "
          f"linear H∞ norm (synthesis model) {l2['hinf_norm_synthesis_model']:.4g}")
    print(f"wrote {args.out}/figure1.png, report.md, summary.json, case1/2.npz/.csv")
    return 0


def _design_from_args(args):
    from .design.problem import Problem
    from .models.plant import Plant
    from .study.scenario import load_scenario

    plant = load_scenario(args.plant).plant if args.plant else Plant()
    problem = Problem(plant, args.q_d, rho=args.rho, eps=args.eps, v_bar=args.v_bar)
    design = problem.synthesize(args.gamma)
    search = None
    if not args.no_gamma_star:
        with Progress(1) as progress:
            progress.step("γ-iteration")
            search = problem.gamma_iteration(rtol=args.rtol)
    return design, search


def _synthesize(args) -> int:
    design, search = _design_from_args(args)
    if args.format == "txt":  # 72 numbers, P then Z row by row: read by bench/closed_loop_example
        text = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in np.vstack([design.P, design.Z])) + "\n"
    else:
        text = json.dumps({
            "gamma": design.gamma, "eps": design.eps, "rho": design.rho, "v_bar": design.v_bar, "q_d": list(design.q_d),
            "gamma_star": None if search is None else search.gamma_star,
            "state_labels": list(design.model.state_labels),
            "P": design.P.tolist(), "Z": design.Z.tolist(),
            "residual_13": design.residual_P, "residual_14": design.residual_Z,
            "state_feedback_gain": design.state_feedback_gain.tolist(), "observer_gain": design.observer_gain.tolist(),
        }, indent=2) + "\n"
    if args.out:
        write_text_atomic(args.out, text)
    else:
        sys.stdout.write(text)
    return 0


def _simulate(args) -> int:
    from dataclasses import replace

    from .study.paper import run_case
    from .study.scenario import load_scenario, paper_case

    scenario = load_scenario(args.scenario) if args.scenario else paper_case(args.case)
    overrides = {k: v for k, v in (("horizon", args.horizon), ("dt", args.dt)) if v is not None}
    if overrides:
        scenario = replace(scenario, **overrides)
    with Progress(2) as progress:
        progress.step("design" if scenario.controller == "hinf" else "controller")
        controller = scenario.make_controller()
        progress.step(f"simulating {scenario.horizon:g} s")
        case = run_case(scenario, controller)
    out = Path(args.out)
    r = case.result
    with staged_output(out) as tmp:
        r.to_npz(tmp / "trajectory.npz")
        r.to_csv(tmp / "trajectory.csv")
        (tmp / "summary.json").write_text(json.dumps({"scenario": scenario.name, **case.summary}, indent=2) + "\n")
        if args.plot:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            axes = r.plot()
            axes[0].figure.tight_layout()
            axes[0].figure.savefig(tmp / "trajectory.png", dpi=110)
            plt.close(axes[0].figure)
    print(f"{scenario.name}: max|q - q_d| at {scenario.horizon:g} s = {case.summary['max_abs_final_error']:.4g} rad; "
          f"settling {', '.join(case.summary['settling_text'])}; wrote {out}/")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="nlhinf", description=__doc__.splitlines()[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("reproduce", help="the paper's study: γ*, design at γ = 350, cases 1 and 2, Figure 1, report",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter,
                       description="Run the γ-iteration at ρ = 1.45, ε = 0.8, design at γ = 350, simulate the "
                                   "paper's two cases in C++, the L2-gain experiment, and write figure1.png, "
                                   "case1/2.npz/.csv, summary.json and report.md.")
    p.add_argument("--out", default="results/paper", help="output folder")
    p.add_argument("--horizon", type=float, default=20.0, help="simulated time of each case [s]")
    p.add_argument("--dt", type=float, default=1e-3, help="plant step [s]")
    p.add_argument("--variation", choices=["+5%", "-5%", "random"], default="+5%",
                   help="parameter variation of case 2 (the paper gives no sign)")
    p.add_argument("--seed", type=int, default=0, help="seed of a random variation and of the L2 noise")
    p.set_defaults(func=_reproduce)

    p = sub.add_parser("synthesize", help="a design (P, Z) for given ρ, γ, ε, v̄, q_d as JSON (or txt)",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter,
                       description="Solve (13)-(14) at one γ, check C1/C2, and also find γ* by bisection.")
    p.add_argument("--rho", type=float, default=1.45, help="position weight ρ > 0")
    p.add_argument("--gamma", type=float, default=350.0, help="attenuation level γ > γ*")
    p.add_argument("--eps", type=float, default=0.8, help="ε ≥ 0 of (13)-(14)")
    p.add_argument("--v-bar", type=float, default=0.05, help="joint speed of the Dahl synthesis leak [rad/s], ≥ 0")
    p.add_argument("--q-d", type=float, nargs=2, default=[0.1, 0.3], metavar=("Q1", "Q2"), help="target [rad]")
    p.add_argument("--plant", metavar="TOML", help="take [robot] and [friction] from this scenario file")
    p.add_argument("--rtol", type=float, default=1e-4, help="relative tolerance of γ*")
    p.add_argument("--no-gamma-star", action="store_true", help="skip the γ-iteration")
    p.add_argument("--format", choices=["json", "txt"], default="json",
                   help="txt: the 72 numbers of P and Z for bench/closed_loop_example")
    p.add_argument("--out", metavar="FILE", help="write here instead of standard output")
    p.set_defaults(func=_synthesize)

    p = sub.add_parser("simulate", help="run a scenario from a TOML file (default: the paper's case)",
                       formatter_class=argparse.ArgumentDefaultsHelpFormatter,
                       description="Design at the scenario's [design] values and simulate it in C++. Keys: see "
                                   "nlhinf.study.scenario (tables robot, friction, controller, design, target, "
                                   "initial, disturbance, variation, simulation).")
    p.add_argument("scenario", nargs="?", help="scenario TOML file")
    p.add_argument("--case", type=int, choices=[1, 2], default=1, help="built-in paper case when no file is given")
    p.add_argument("--horizon", type=float, help="override the horizon [s]")
    p.add_argument("--dt", type=float, help="override the plant step [s]")
    p.add_argument("--out", default="results/simulate", help="output folder")
    p.add_argument("--plot", action="store_true", help="also write trajectory.png")
    p.set_defaults(func=_simulate)

    from .commands import compare, tune

    tune.add_parser(sub)
    compare.add_parser(sub)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ScenarioError, ParameterError, SynthesisError) as exc:
        print(f"nlhinf {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
