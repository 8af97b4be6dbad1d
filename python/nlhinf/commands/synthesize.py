"""``nlhinf synthesize``: one design (P, Z) and γ*, as JSON or the txt of bench/closed_loop_example."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .._files import check_output_file, check_output_target, write_text_atomic
from ..progress import Progress
from .arguments import OptionNames, number, path


def add_parser(subparsers, parents=()) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "synthesize",
        help="a design (P, Z) for given ρ, γ, ε, v̄, q_d as JSON (or txt)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        parents=parents,
        description="Solve (13)-(14) at one γ, check C1/C2, and also find γ* by bisection.",
    )
    p.add_argument("--rho", type=number, default=1.45, help="position weight ρ > 0")
    p.add_argument("--gamma", type=number, default=350.0, help="attenuation level γ > γ*")
    p.add_argument("--eps", type=number, default=0.8, help="ε ≥ 0 of (13)-(14)")
    p.add_argument("--v-bar", type=number, default=0.05, help="joint speed of the Dahl synthesis leak [rad/s], ≥ 0")
    p.add_argument(
        "--q-d",
        type=number,
        nargs="+",
        default=None,
        metavar="Q",
        help="target [rad], one per joint (default: the --plant file's [target] q_d, else 0.1 0.3)",
    )
    p.add_argument("--plant", type=path, metavar="TOML", help="take [robot] and [friction] from this scenario file")
    p.add_argument("--rtol", type=number, default=1e-4, help="relative tolerance of γ*")
    p.add_argument("--no-gamma-star", action="store_true", help="skip the γ-iteration")
    p.add_argument(
        "--format",
        choices=["json", "txt"],
        default="json",
        help="txt: the 72 numbers of P and Z for bench/closed_loop_example",
    )
    p.add_argument("--out", type=path, metavar="FILE", help="write here instead of standard output")
    p.add_argument("--force", action="store_true", help="replace the --out file if it exists (otherwise refused)")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..design.problem import Problem
    from ..models.plant import PAPER_Q_DESIRED, Plant
    from ..study.scenario import load_scenario

    if args.out is not None:
        check_output_file(args.out)
        check_output_target(args.out, replace=args.force)
    scenario = load_scenario(args.plant) if args.plant else None
    plant = scenario.plant if scenario else Plant()
    # the target: --q-d, else the scenario file's [target] q_d, else the paper's
    q_d = args.q_d if args.q_d is not None else (scenario.q_d if scenario else PAPER_Q_DESIRED)
    problem = Problem(plant, q_d, rho=args.rho, eps=args.eps, v_bar=args.v_bar)
    design = problem.synthesize(args.gamma)
    search = None
    if not args.no_gamma_star:
        with Progress(1) as progress:
            progress.step("γ-iteration")
            search = problem.gamma_iteration(rtol=args.rtol)
    if args.format == "txt":  # 72 numbers, P then Z row by row: read by bench/closed_loop_example
        text = "\n".join(" ".join(f"{v:.17g}" for v in row) for row in np.vstack([design.P, design.Z])) + "\n"
    else:
        text = (
            json.dumps(
                {
                    "gamma": design.gamma,
                    "eps": design.eps,
                    "rho": design.rho,
                    "v_bar": design.v_bar,
                    "q_d": list(design.q_d),
                    "gamma_star": None if search is None else search.gamma_star,
                    "state_labels": list(design.model.state_labels),
                    "P": design.P.tolist(),
                    "Z": design.Z.tolist(),
                    "residual_13": design.residual_P,
                    "residual_14": design.residual_Z,
                    "state_feedback_gain": design.state_feedback_gain.tolist(),
                    "observer_gain": design.observer_gain.tolist(),
                },
                indent=2,
                allow_nan=False,
            )
            + "\n"
        )
    if args.out is not None:
        write_text_atomic(args.out, text, replace=args.force)
    else:
        sys.stdout.write(text)
        sys.stdout.flush()
    return 0


OPTION_NAMES = OptionNames(
    {"rho": "--rho", "gamma": "--gamma", "eps": "--eps", "v_bar": "--v-bar", "q_d": "--q-d", "rtol": "--rtol"}
)
