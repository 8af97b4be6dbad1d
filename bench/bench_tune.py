"""How long designing to a spec takes (issues #10, #22): ``nlhinf tune`` family by family.

    PYTHONPATH=python .venv/bin/python bench/bench_tune.py [SPEC] [--budget N] [--family NAME ...]
                                                           [--workers W] [--parts]

SPEC: a spec file (default: the default spec). For each family: evaluations, wall time, the CPU
time of the process that searched it (its C++ threads included), CPU per evaluation, and the
result (meets the spec, binding requirement), with the machine's CPU count and load average
before and after (the targets are for an otherwise idle machine; under load the wall time
grows while the CPU time barely does). ``--workers W`` > 1 runs the families side by side on W
processes (:func:`nlhinf.tuning.tune_families`; each family's CPU is measured in its worker);
the total wall time is then the one to compare with serial. ``--parts`` also splits one
search's CPU per evaluation into its parts (build, simulation, metrics, period margin, rest).
Prints Markdown tables; nothing is written.
"""

from __future__ import annotations

import argparse
import collections
import importlib
import os
import platform
import time

import numpy as np

from nlhinf.tuning import default_spec, load_spec, tune, tune_families
from nlhinf.tuning.families import Family


def parts(spec, name: str, budget: int | None) -> str:
    """CPU per evaluation of one serial search, split by wrapping what an evaluation calls."""
    module = importlib.import_module("nlhinf.tuning.tune")
    spent: dict[str, float] = collections.defaultdict(float)

    def timed(fn, key):
        def wrapper(*args, **kwargs):
            c0 = time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[key] += time.process_time() - c0

        return wrapper

    saved = {k: getattr(module, k) for k in ("simulate_batch", "response_metrics", "stable_period_ratio")}
    make = Family.make
    try:
        for attr, key in (
            ("simulate_batch", "simulation"),
            ("response_metrics", "metrics"),
            ("stable_period_ratio", "period margin"),
        ):
            setattr(module, attr, timed(saved[attr], key))
        Family.make = timed(make, "build")  # type: ignore[method-assign]
        c0 = time.process_time()
        r = tune(None, spec, name, budget=budget)
        total = time.process_time() - c0
    finally:
        for k, v in saved.items():
            setattr(module, k, v)
        Family.make = make  # type: ignore[method-assign]
    per = {k: spent[k] / r.evaluations * 1e3 for k in ("build", "simulation", "metrics", "period margin")}
    rest = total / r.evaluations * 1e3 - sum(per.values())
    cells = " | ".join(f"{v:.1f}" for v in per.values())
    return f"| {name} | {total / r.evaluations * 1e3:.1f} | {cells} | {rest:.1f} |"


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("spec", nargs="?", help="a spec file (default: the default spec)")
    parser.add_argument("--budget", type=int, help="evaluations per family (default: the spec's)")
    parser.add_argument("--family", action="append", help="only these families (repeatable)")
    parser.add_argument("--workers", type=int, default=1, help="families side by side on this many processes")
    parser.add_argument("--parts", action="store_true", help="also split the CPU per evaluation into its parts")
    args = parser.parse_args()
    spec = load_spec(args.spec) if args.spec else default_spec()
    families = args.family or list(spec.families)
    print(
        f"spec: {spec.name}; machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"load average {os.getloadavg()[0]:.2f} before; workers {args.workers}"
    )
    print()
    print("| family | evaluations | wall [s] | CPU [s] | CPU per evaluation [ms] | meets spec | binding |")
    print("|---|---|---|---|---|---|---|")
    t0, c0 = time.perf_counter(), time.process_time()
    results = tune_families(spec, families, budget=args.budget, workers=args.workers)
    wall = time.perf_counter() - t0
    for r in results:
        print(
            f"| {r.family.name} | {r.evaluations} | {r.seconds:.1f} | {r.cpu_seconds:.1f} | "
            f"{r.cpu_seconds / r.evaluations * 1e3:.1f} | {'yes' if r.meets_spec else 'no'} | {r.binding} |"
        )
    cpu = sum(r.cpu_seconds for r in results) if args.workers > 1 else time.process_time() - c0
    print(f"| all | {sum(r.evaluations for r in results)} | {wall:.1f} | {cpu:.1f} | | | |")
    print(f"\nload average after: {os.getloadavg()[0]:.2f}; numpy {np.__version__}")
    if args.parts:
        print("\n| family | CPU per evaluation [ms] | build | simulation | metrics | period margin | rest |")
        print("|---|---|---|---|---|---|---|")
        for name in families:
            print(parts(spec, name, args.budget), flush=True)


if __name__ == "__main__":
    main()
