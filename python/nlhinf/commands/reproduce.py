"""``nlhinf reproduce``: the paper's study (nlhinf.study.paper) and its files, all or nothing."""

from __future__ import annotations

import argparse

from .. import _validate as check
from .._files import check_output_dir, staged_output
from ..errors import ParameterError
from ..progress import Progress
from .arguments import FORCE_HELP, OptionNames, integer, number, path, say, wrote

#: Length [s] of the L2-gain experiment's runs (the longer ones run 4 times this).
L2_HORIZON = 60.0

FILES = ("figure1.png", "case1.npz", "case1.csv", "case2.npz", "case2.csv", "summary.json", "report.md")


def add_parser(subparsers, parents=()) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "reproduce",
        help="the paper's study: γ*, design at γ = 350, cases 1 and 2, Figure 1, report",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        parents=parents,
        description="Run the γ-iteration at ρ = 1.45, ε = 0.8, design at γ = 350, simulate the "
        "paper's two cases in C++, the L2-gain experiment, and write figure1.png, "
        "case1/2.npz/.csv, summary.json and report.md.",
    )
    p.add_argument("--out", type=path, default="results/paper", help="output folder")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--horizon", type=number, default=20.0, help="simulated time of each case [s]")
    p.add_argument("--dt", type=number, default=1e-3, help="plant step [s]")
    p.add_argument(
        "--variation",
        choices=["+5%", "-5%", "random"],
        default="+5%",
        help="parameter variation of case 2 (the paper gives no sign)",
    )
    p.add_argument("--seed", type=integer, default=0, help="seed (>= 0) of a random variation and of the L2 noise")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..models.plant import Plant
    from ..sim.disturbance import steps_for
    from ..study.paper import reproduce

    # the values are checked before the minutes of work, as the API would check them later
    check.integer(args.seed, "seed", minimum=0)
    steps_for(args.horizon, args.dt)
    try:
        steps_for(4 * L2_HORIZON, args.dt)
    except ParameterError as exc:
        raise ParameterError(
            "dt", args.dt, f"the L2-gain experiment runs {4 * L2_HORIZON:g} s at this step: {exc.rule}"
        ) from None
    if args.variation == "random":
        Plant().varied("random", seed=args.seed)
    replaced = check_output_dir(args.out, FILES, replace=args.force)
    with Progress(6) as progress:
        study = reproduce(
            None,
            horizon=args.horizon,
            dt=args.dt,
            variation=args.variation,
            seed=args.seed,
            l2_horizon=L2_HORIZON,
            progress=progress,
        )
        progress.step("writing files")
        with staged_output(args.out, names=FILES, replace=args.force) as tmp:
            study.write(tmp)
    s = study.summary()
    say(
        f"γ* = {s['gamma_star']:.6g} (paper: ≃ 100)   design γ = {s['design']['gamma']:g}, ε = {s['design']['eps']:g}, "
        f"ρ = {s['design']['rho']:g}, v̄ = {s['design']['v_bar']}"
    )
    say(
        f"residuals (13) {s['design']['residual_13']:.1e}  (14) {s['design']['residual_14']:.1e};  printed P/Z: "
        f"(13) {s['paper_comparison']['min_residual_13']:.3g}  (14) {s['paper_comparison']['min_residual_14']:.3g} "
        "(do not reproduce)"
    )
    say(f"{'case':<14}{'max|q-q_d| end':>16}{'settled (2%)':>16}{'peak|u|':>10}{'peak|tau|':>11}{'energy ratio':>14}")
    for name, c in s["cases"].items():
        settled = "yes" if all(t is not None for t in c["settling_time_2pct"]) else "no"
        ratio = c["energy_ratio"]
        say(
            f"{name:<14}{c['max_abs_final_error']:>16.4g}{settled:>16}{max(c['peak_abs_u']):>10.4g}"
            f"{max(c['peak_abs_tau']):>11.4g}{'— (w = 0)' if ratio is None else f'{ratio:.4g}':>14}"
        )
    l2 = s["l2_gain"]
    say(
        f"L2 from equilibrium: worst ratio {l2['worst_ratio']:.4g} ({l2['worst_experiment']}) vs γ = {l2['gamma']:g}; "
        f"linear H∞ norm (synthesis model) {l2['hinf_norm_synthesis_model']:.4g}"
    )
    say(wrote(args.out, FILES, replaced))
    return 0


OPTION_NAMES = OptionNames({"horizon": "--horizon", "dt": "--dt", "seed": "--seed", "variation": "--variation"})
