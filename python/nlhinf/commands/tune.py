"""``nlhinf tune [SPEC]``: design every controller family to a spec with the same optimizer and
budget (nlhinf.tuning), print the margins and the binding requirement, optionally write the
tuned designs as JSON (read by ``nlhinf compare --tuned``)."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys

from .._files import OutputError, check_output_file, check_output_target, write_text_atomic
from ..errors import ParameterError
from ..progress import Progress


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "tune",
        help="design controllers to a spec (same optimizer, budget and spec for every family)",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Search each family's gains (baselines) or weights (H-infinity) by differential evolution "
        "for the spec's requirements on the nonlinear closed loop over all of its plants and cases; "
        "print each family's margins and binding requirement. Without SPEC: the built-in default "
        "spec (nlhinf/tuning/default_spec.toml; --print-spec shows it).",
    )
    p.add_argument("spec", nargs="?", metavar="SPEC", help="spec TOML file (default: the built-in spec)")
    p.add_argument(
        "--family",
        action="append",
        metavar="NAME",
        help="tune only this family (repeatable; default: the spec's [tuner] families)",
    )
    p.add_argument("--budget", type=int, help="closed-loop evaluations per family (default: the spec's)")
    p.add_argument("--seed", type=int, help="optimizer seed (default: the spec's)")
    p.add_argument("--out", metavar="FILE", help="write the tuned designs here as JSON")
    p.add_argument("--force", action="store_true", help="replace the --out file if it exists (otherwise refused)")
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="N",
        help="tune the families side by side on N worker processes (with fewer families than N: each "
        "generation's candidates in parallel); the results do not depend on N",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="tune the families on the Dask scheduler at ADDRESS (tcp://host:8786) instead; --workers: workers "
        "to wait for",
    )
    p.add_argument("--print-spec", action="store_true", help="print the spec as TOML and exit")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..tuning import default_spec, get_family, load_spec, spec_to_toml, tune_families
    from ..tuning.record import tuned_record

    spec = load_spec(args.spec) if args.spec else default_spec()
    if args.print_spec:
        sys.stdout.write(spec_to_toml(spec))
        return 0
    if args.out is not None:  # refused now, not after the minutes of tuning ("" too)
        check_output_file(args.out)
        check_output_target(args.out, replace=args.force)
    families = [get_family(f).name for f in (args.family or spec.families)]
    budget = spec.budget if args.budget is None else args.budget
    if args.workers < 1:
        raise ParameterError("--workers", args.workers, "must be >= 1")
    with _executor(args) as executor, Progress(budget * len(families)) as progress:

        def report(done, total, text):
            progress.count = done - 1  # step() counts one more: evaluations done so far, over all families
            progress.step(text)

        results = tune_families(
            spec,
            families,
            budget=args.budget,
            seed=args.seed,
            workers=args.workers,
            executor=executor,
            progress=report,
        )
    for r in results:
        print(r.summary())
        print(f"  {r.evaluations} evaluations in {r.seconds:.1f} s; gains: {_gains_text(r.gains)}")
    if args.out is not None:
        command = (
            "nlhinf tune"
            + (f" {args.spec}" if args.spec else "")
            + "".join(f" --family {f}" for f in args.family or ())
            + (f" --budget {args.budget}" if args.budget else "")
            + (f" --seed {args.seed}" if args.seed is not None else "")
            + f" --out {args.out}"
        )
        try:
            write_text_atomic(args.out, json.dumps(tuned_record(results, command), indent=2) + "\n", args.force)
        except OutputError:
            raise
        except OSError as exc:
            raise ParameterError("--out", args.out, f"cannot write the tuned designs ({exc.strerror or exc})") from None
        print(f"wrote {args.out}")
    return 0


@contextlib.contextmanager
def _executor(args):
    """The Dask client of --scheduler (the campaign's connection rules and messages), or None."""
    if args.scheduler is None:
        yield None
        return
    from ..study.campaign.runner import dask_client

    with dask_client(args.scheduler, args.workers if args.workers > 1 else None) as client:
        yield client


def _gains_text(gains: dict) -> str:
    def fmt(v):
        if isinstance(v, list):
            return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    return ", ".join(f"{k}={fmt(v)}" for k, v in gains.items())
