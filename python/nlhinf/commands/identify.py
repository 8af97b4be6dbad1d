"""``nlhinf identify LOG --robot ROBOT --out DIR``: friction (and with --inertia the inertial base
parameters) from a joint log (nlhinf.identify); writes report.md, parameters.json, torque.png,
campaign.toml (and identified.urdf), all or nothing."""

from __future__ import annotations

import argparse

#: The API's argument names as this command's options, for messages.
OPTIONS = {"cutoff": "--cutoff", "holdout": "--holdout", "robot": "--robot", "path": "--robot", "log": "LOG"}


def add_parser(subparsers) -> argparse.ArgumentParser:
    from ..identify.pipeline import FRICTION_MODELS

    p = subparsers.add_parser(
        "identify",
        help="friction and inertial parameters from a robot's joint log, with intervals and a campaign file",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Read a CSV or Parquet joint log (columns t, q_<joint>, optional dq_<joint>, tau_<joint>), "
        "differentiate it by a zero-phase filter, fit the rigid body alone and with each friction model on the "
        "first part and validate on the held-out rest; write a report, the parameters with 95 %% intervals, "
        "a torque plot, a campaign file over those intervals and (URDF arm with --inertia) the identified URDF.",
    )
    p.add_argument("log", help="joint log: CSV or Parquet")
    p.add_argument("--robot", default="two-link", help="two-link, ur5, panda, a URDF path or example-robot-data:<name>")
    p.add_argument(
        "--friction",
        action="append",
        choices=FRICTION_MODELS,
        help="friction model to fit (repeatable; default: all; coulomb-viscous is always fitted)",
    )
    p.add_argument("--inertia", action="store_true", help="also identify the rigid body's base parameters")
    p.add_argument("--cutoff", type=float, default=5.0, help="cut-off of the derivative filter [Hz]")
    p.add_argument("--holdout", type=float, default=0.3, help="fraction of the log held out for validation")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--force", action="store_true", help="replace files of the same name in --out")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from .._files import check_output_dir, staged_output
    from ..errors import ParameterError
    from ..identify import outputs
    from ..identify.pipeline import FRICTION_MODELS, identify
    from ..progress import Progress

    check_output_dir(args.out, outputs.ALL_FILES, replace=args.force)
    with Progress(2) as progress:
        progress.step("identifying")
        try:
            result = identify(
                args.log,
                args.robot,
                friction=tuple(args.friction or FRICTION_MODELS),
                inertia=args.inertia,
                cutoff=args.cutoff,
                holdout=args.holdout,
            )
        except ParameterError as exc:  # name the option the user typed
            if exc.name in OPTIONS:
                raise type(exc)(OPTIONS[exc.name], exc.value, exc.rule) from None
            raise
        progress.step("writing files")
        names = outputs.output_names(result)
        replaced = check_output_dir(args.out, names, replace=args.force)
        with staged_output(args.out, names=names, replace=args.force) as tmp:
            outputs.write(result, tmp)
    for name, m in result.models.items():
        print(f"{name:<16} held-out rms per joint [N m]: " + ", ".join(f"{x:.4g}" for x in m.rms_held))
    print(f"best: {result.best}; {len(result.warnings)} warnings (see report.md)")
    print(f"wrote {args.out}/: {', '.join(names)}" + (f" (replaced {', '.join(replaced)})" if replaced else ""))
    if "campaign.toml" not in names:
        print("no campaign.toml: a campaign runs a dynamic friction model (fit lugre or dahl with --friction)")
    return 0
