"""``nlhinf compare``: the paper's design, the tuned H∞ design and the tuned baselines on the
paper's cases, a Monte Carlo, the L2 gain from equilibrium and sensor noise (nlhinf.study.compare);
writes comparison.md, comparison.json, cases.png and monte_carlo.png, all or nothing."""

from __future__ import annotations

import argparse

from .._files import OutputError, check_output_dir
from ..errors import ParameterError
from ..progress import Progress


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "compare",
        help="the H∞ designs against tuned PID, PD + gravity and friction observer, honestly",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Run the paper's design, the tuned H-infinity designs (paper's weights; weighted with integral "
        "action) and the tuned baselines on case 1, "
        "case 2 (+5 %% and -5 %%), a seeded Monte Carlo of plants with every coefficient random in "
        "+-20 %%, the L2 gain from equilibrium and sensor noise. The tuned parameters come from the "
        "committed nlhinf/tuning/tuned_default.json (written by nlhinf tune --out) unless --tuned or "
        "--retune is given.",
    )
    p.add_argument("--out", default="results/compare", help="output folder")
    p.add_argument("--force", action="store_true", help="replace files of the same name in --out (otherwise refused)")
    p.add_argument(
        "--tuned", metavar="FILE", help="tuned designs written by nlhinf tune --out (default: the committed ones)"
    )
    p.add_argument("--retune", action="store_true", help="tune the five families now with the default spec (slow)")
    p.add_argument("--budget", type=int, help="tuning budget with --retune (default: the spec's)")
    p.add_argument("--mc", type=int, default=200, help="Monte Carlo plants")
    p.add_argument("--mc-fraction", type=float, default=0.2, help="Monte Carlo coefficient spread (0.2: +-20 %%)")
    p.add_argument("--seed", type=int, default=0, help="first Monte Carlo seed; seed of the L2 and sensor noise")
    p.add_argument("--horizon", type=float, default=20.0, help="length of the case runs [s]")
    p.add_argument("--mc-horizon", type=float, default=10.0, help="length of the Monte Carlo runs [s]")
    p.add_argument("--l2-horizon", type=float, default=30.0, help="length of the L2 runs [s]")
    p.add_argument("--dt", type=float, default=1e-3, help="plant step [s]")
    p.add_argument(
        "--spec",
        metavar="FILE",
        help="compare on this spec's arm instead (any URDF arm, e.g. docs/robots/ur5_spec.toml): every family tuned "
        "to it (or read from --tuned), its move, sensor noise, --mc plants of +-(--mc-fraction) and the sampled-data "
        "margins; writes comparison.md, comparison.json and move.png",
    )
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    if args.spec is not None:
        return _run_spec(args)
    from ..study.compare import FILES, OURS, STAGES, compare

    if args.tuned and args.retune:
        raise ParameterError("--tuned", args.tuned, "give either --tuned FILE or --retune, not both")
    check_output_dir(args.out, FILES, replace=args.force)  # refused now, not after the runs
    with Progress(STAGES) as progress:
        try:
            result = compare(
                None,
                tuned=args.tuned,
                retune=args.retune,
                budget=args.budget,
                mc=args.mc,
                mc_fraction=args.mc_fraction,
                seed=args.seed,
                horizon=args.horizon,
                mc_horizon=args.mc_horizon,
                l2_horizon=args.l2_horizon,
                dt=args.dt,
                progress=progress,
            )
            progress.step("writing files")
            result.write(args.out, replace=args.force)
        except OutputError:
            raise
        except OSError as exc:
            raise ParameterError("--out", args.out, f"cannot write the results ({exc.strerror or exc})") from None
    from ..study.compare_report import conclusions, sampled_text

    width = max(len("settling time"), *(len(c.label) for c in result.contenders)) + 1
    print(
        f"{'settling time':<{width}}{'case 1':>12}{'case 2 +5%':>12}{'case 2 -5%':>12}"
        f"{'MC at rest':>11}{'L2 worst':>10}{'noise rms u':>12}"
    )
    for c in result.contenders:
        row = [result.cases[name][c.key]["settling_time"] for name in result.cases]
        cells = "".join(f"{(f'{v:.3g} s') if v != float('inf') else 'no settle':>12}" for v in row)
        print(
            f"{c.label:<{width}}{cells}{result.monte_carlo[c.key]['at_rest_fraction']:>11.3f}"
            f"{result.l2[c.key]['worst']:>10.4g}{result.noise[c.key]:>12.3g}"
        )
    for line in sampled_text(result):
        print(line)
    for line in conclusions(result):
        print("- " + line)
    if any(c.key == OURS for c in result.contenders):
        targets = result.targets()
        missed = [t for t in targets if not t["met"]]
        print(
            f"issue #10's targets for {next(c.label for c in result.contenders if c.key == OURS)}: "
            f"{len(targets) - len(missed)} of {len(targets)} met"
            + (
                ""
                if not missed
                else "; missed: "
                + "; ".join(f"{t['target']} ({t['value']:.3g} against {t['limit']:.3g})" for t in missed)
            )
        )
    print(f"wrote {args.out}/: {', '.join(FILES)}")
    return 0


def _run_spec(args) -> int:
    """``--spec FILE``: nlhinf.study.spec_compare on that spec's arm."""
    from ..study.spec_compare import FILES, compare_spec
    from ..tuning.spec import load_spec

    if args.retune and args.tuned:
        raise ParameterError("--tuned", args.tuned, "give either --tuned FILE or --retune, not both")
    if args.mc < 0:
        raise ParameterError("--mc", args.mc, "must be >= 0")
    if not 0 <= args.mc_fraction < 1:
        raise ParameterError("--mc-fraction", args.mc_fraction, "must be in [0, 1)")
    spec = load_spec(args.spec)
    check_output_dir(args.out, FILES, replace=args.force)
    budget = spec.budget if args.budget is None else args.budget
    with Progress(0 if args.tuned else budget * len(spec.families)) as progress:

        def report(done, _total, text):
            progress.count = done - 1  # step() counts one more: evaluations done so far, over all families
            progress.step(text)

        result = compare_spec(
            spec,
            args.tuned,
            budget=args.budget,
            mc=args.mc,
            mc_fraction=args.mc_fraction,
            seed=args.seed,
            progress=report,
        )
        try:
            result.write(args.out, replace=args.force)
        except OutputError:
            raise
        except OSError as exc:
            raise ParameterError("--out", args.out, f"cannot write the results ({exc.strerror or exc})") from None
    print(result.table())
    return 0
