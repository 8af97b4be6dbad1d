"""``nlhinf simulate``: a scenario file (or a paper case) run in C++, its trajectory and summary, all or nothing."""

from __future__ import annotations

import argparse
import json
from dataclasses import replace

from .._files import check_output_dir, staged_output
from ..errors import ParameterError
from ..progress import Progress
from .arguments import FORCE_HELP, OptionNames, Refused, integer, number, path, say, short_repr, wrote

FILES = ("trajectory.npz", "trajectory.csv", "summary.json")


def add_parser(subparsers, parents=()) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "simulate",
        help="run a scenario from a TOML file (default: the paper's case)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        parents=parents,
        description="Design at the scenario's [design] values and simulate it in C++. Keys: see "
        "nlhinf.study.scenario (tables robot, friction, controller, design, target, "
        "initial, disturbance, variation, simulation).",
    )
    p.add_argument("scenario", nargs="?", type=path, help="scenario TOML file")
    p.add_argument("--case", type=integer, choices=[1, 2], default=1, help="built-in paper case when no file is given")
    p.add_argument("--horizon", type=number, help="override the horizon [s]")
    p.add_argument("--dt", type=number, help="override the plant step [s]")
    p.add_argument("--out", type=path, default="results/simulate", help="output folder")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    p.add_argument("--plot", action="store_true", help="also write trajectory.png")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..sim.disturbance import steps_for
    from ..study.paper import run_case
    from ..study.scenario import load_scenario, paper_case

    scenario = load_scenario(args.scenario) if args.scenario else paper_case(args.case)
    overrides = {k: v for k, v in (("horizon", args.horizon), ("dt", args.dt)) if v is not None}
    if overrides:
        scenario = replace(scenario, **overrides)
        try:
            steps_for(scenario.horizon, scenario.dt)
        except ParameterError as exc:  # name the option given (for horizon/dt rules: the one given)
            culprit = exc.name if exc.name in overrides else next(iter(overrides))
            raise Refused(
                f"nlhinf {args.command}", f"--{culprit} {short_repr(overrides[culprit])}: {exc.rule}"
            ) from None
    names = FILES + (("trajectory.png",) if args.plot else ())
    replaced = check_output_dir(args.out, names, replace=args.force)
    with Progress(2) as progress:
        progress.step("design" if scenario.controller == "hinf" else "controller")
        controller = scenario.make_controller()
        progress.step(f"simulating {scenario.horizon:g} s")
        case = run_case(scenario, controller)
    r = case.result
    with staged_output(args.out, names=names, replace=args.force) as tmp:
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
    say(
        f"{scenario.name}: max|q - q_d| at {scenario.horizon:g} s = {case.summary['max_abs_final_error']:.4g} rad; "
        f"settling {', '.join(case.summary['settling_text'])}"
    )
    say(wrote(args.out, names, replaced))
    return 0


# simulate(...)'s arguments as the scenario file's keys (study.paper.run_case passes them)
OPTION_NAMES = OptionNames(
    {
        "q0": "[initial] q",
        "v0": "[initial] v",
        "s0": "[initial] s",
        "controller_state0": "[initial] xi",
        "horizon": "[simulation] horizon",
        "dt": "[simulation] dt",
        "control_every": "[simulation] control_every",
        "state_bound": "[simulation] state_bound",
    }
)
