"""How long designing to the default spec takes (issue #10): ``nlhinf tune`` family by family.

    PYTHONPATH=python .venv/bin/python bench/bench_tune.py [--budget N] [--family NAME ...]

For each family: wall time, process CPU time, evaluations, time per evaluation, and the result
(meets the spec, binding requirement), with the machine's CPU count and load average before and
after (the 2-minute target of the default spec is for an otherwise idle 2-core machine; under
load the wall time grows while the CPU time does not). It also times one evaluation (10 runs of
6 s + the noise run) by itself. Prints a Markdown table; nothing is written.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from nlhinf.tuning import default_spec, tune
from nlhinf.tuning.families import DesignContext, get_family
from nlhinf.tuning.tune import _RunSet


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", type=int, help="evaluations per family (default: the spec's)")
    parser.add_argument("--family", action="append", help="only these families (repeatable)")
    args = parser.parse_args()
    spec = default_spec()
    families = args.family or list(spec.families)
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"load average {os.getloadavg()[0]:.2f} before"
    )
    runs = _RunSet(spec)
    ctx = DesignContext(spec.plant, tuple(spec.q_d))
    pid = get_family("pid").make({"omega": 20.0, "zeta": 0.9, "alpha_ratio": 0.05, "tf": 0.02}, ctx)
    for _ in range(2):
        runs.evaluate(pid, {})
    reps = 10
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(reps):
        runs.evaluate(pid, {})
    print(
        f"one PID evaluation ({len(runs)} runs of {spec.horizon:g} s + noise run): "
        f"{(time.perf_counter() - t0) / reps * 1e3:.1f} ms wall, {(time.process_time() - c0) / reps * 1e3:.1f} ms CPU"
    )
    print()
    print("| family | evaluations | wall [s] | CPU [s] | wall per evaluation [ms] | meets spec | binding |")
    print("|---|---|---|---|---|---|---|")
    total_wall = total_cpu = 0.0
    for name in families:
        t0, c0 = time.perf_counter(), time.process_time()
        r = tune(None, spec, name, budget=args.budget)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        total_wall += wall
        total_cpu += cpu
        print(
            f"| {name} | {r.evaluations} | {wall:.1f} | {cpu:.1f} | {wall / r.evaluations * 1e3:.0f} | "
            f"{'yes' if r.meets_spec else 'no'} | {r.binding} |"
        )
    print(f"| all | | {total_wall:.1f} | {total_cpu:.1f} | | | |")
    print(f"\nload average after: {os.getloadavg()[0]:.2f}; numpy {np.__version__}")


if __name__ == "__main__":
    main()
