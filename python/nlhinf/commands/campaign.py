"""``nlhinf campaign``: a robustness campaign from a TOML file, on an embedded or existing Dask cluster."""

from __future__ import annotations

import argparse
import math
import signal
import sys


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "campaign",
        help="a robustness campaign: Monte Carlo over uncertain parameters on Dask, summary, worst case",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Run the campaign of a TOML file (see nlhinf.study.campaign.spec): one Parquet file per "
        "finished chunk in DIR/chunks, then summary.md/.json and figures. Without --scheduler an embedded "
        "Dask LocalCluster runs the chunks (one worker process per core); --resume finishes a campaign "
        "that was stopped, computing only the missing chunks.",
    )
    p.add_argument("spec", help="campaign TOML file")
    p.add_argument(
        "--out", required=True, metavar="DIR", help="output folder (new or empty; with --resume: the campaign's folder)"
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="address of an existing Dask scheduler (tcp://host:8786)")
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="workers of the embedded cluster (default: one per core), or workers to wait for with --scheduler",
    )
    p.add_argument("--resume", action="store_true", help="finish the campaign in DIR (same campaign file)")
    p.add_argument("--chunk-runs", type=int, metavar="N", help="runs per chunk (default: the file's, or automatic)")
    p.add_argument("--no-worst-case", action="store_true", help="skip the [worst_case] search")
    p.add_argument(
        "--timeout",
        type=float,
        default=30.0,
        metavar="SECONDS",
        help="with --scheduler: how long to wait for the scheduler and its workers (a closed port fails at once)",
    )
    p.set_defaults(func=run)
    return p


def _terminated(signum, frame):
    from .._files import Terminated

    raise Terminated(signum)


def run(args) -> int:
    from .._files import Terminated, read_text
    from ..errors import CampaignError, ParameterError
    from ..study.campaign.runner import CampaignRunError
    from ..study.campaign.spec import load_campaign, run_campaign

    if not (args.timeout > 0 and math.isfinite(args.timeout)):
        raise ParameterError("--timeout", args.timeout, "must be a finite number of seconds > 0")
    campaign = load_campaign(args.spec)  # CampaignError (a FileError): exit 2, nothing written
    text = read_text(args.spec, "campaign file", CampaignError)
    previous = signal.getsignal(signal.SIGTERM)
    if previous == signal.SIG_DFL:  # SIGTERM as an exception, so the cluster is closed and we say so
        signal.signal(signal.SIGTERM, _terminated)
    try:
        result = run_campaign(
            campaign,
            args.out,
            scheduler=args.scheduler,
            workers=args.workers,
            resume=args.resume,
            chunk_runs=args.chunk_runs,
            worst_case=not args.no_worst_case,
            source_text=text,
            connect_timeout=args.timeout,
        )
    except CampaignRunError as exc:
        print(f"nlhinf campaign: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # the output folder cannot be written (permissions, disk full)
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"nlhinf campaign: error: cannot write{where}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    except (KeyboardInterrupt, Terminated) as exc:
        what = "terminated (SIGTERM)" if isinstance(exc, Terminated) else "interrupted"
        print(
            f"nlhinf campaign: {what}; the finished chunks are in {args.out}/chunks: finish with --resume",
            file=sys.stderr,
        )
        return 143 if isinstance(exc, Terminated) else 130
    finally:
        if previous == signal.SIG_DFL:
            signal.signal(signal.SIGTERM, previous)
    s = result.summary
    assert s is not None  # run_campaign summarizes by default
    f = s["failure"]
    line = f"{s['campaign']}: {s['runs']} runs, {s['diverged_runs']} diverged"
    if f["probability"] is not None:
        lo, hi = f["ci95"]
        line += f", failure probability {f['probability']:.4g} (95 % CI [{lo:.4g}, {hi:.4g}])"
    if s.get("worst_case"):
        wc = s["worst_case"]
        line += f"; worst case {wc['metric']} = {'diverged' if wc['diverged'] else wc['value']}"
    print(line + f"; wrote {args.out}/summary.md")
    return 0
