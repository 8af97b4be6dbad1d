"""Benchmark of robustness campaigns (issue #12): throughput through Dask against the batch, and memory.

1. Throughput: a campaign of the paper's H∞ regulator (γ = 350, ε = 0.8, ρ = 1.45, v̄ = 0.05),
   every plant coefficient uniform in ±5 %, w = 0.1 on every channel (the paper's case 2), 20 s
   at dt = 1 ms, through an embedded 2-worker LocalCluster (metrics only, Parquet written on
   arrival), against ``nlhinf.simulate_batch(threads=2)`` on exactly the same runs (the same
   sampled plants, in the same chunks, built before the clock starts: the batch alone, no
   metrics, no files). Order: batch, campaign, batch; the ratio uses the mean of the two batch
   times. Target: campaign ≥ 85 % of the batch's runs/s.
2. Memory: peak RSS of this process (the client and the scheduler) plus every worker and nanny
   process, sampled every 0.1 s over a whole campaign of 1e5 runs including its summary.
   Target ≤ 1 GiB. 1e5 runs of 20 s would take about half an hour on 2 cores, so this one uses
   a 2 s horizon (``--memory-horizon``); the chunk size comes from the same memory budget per
   chunk, so the samples a worker holds per chunk are the same size as at 20 s.

Run from the repository root (the in-place build of the Development section)::

    PYTHONPATH=python .venv/bin/python bench/bench_campaign.py            # about 5 min on 2 idle cores
    PYTHONPATH=python .venv/bin/python bench/bench_campaign.py --quick    # a smoke run

It prints a Markdown section for bench/RESULTS.md. The machine's load is measured and printed:
other processes' CPU use lowers both figures alike but makes the ratio noisy.
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import shutil
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import psutil

import nlhinf
from nlhinf.analysis.campaign import ConstantDisturbance, Uncertain, run_campaign
from nlhinf.analysis.campaign.engine import controller_for, run_inputs, run_values
from nlhinf.analysis.campaign.spec import _plan
from nlhinf.analysis.campaign.uncertainty import run_seed


def paper_campaign(runs: int, horizon: float) -> nlhinf.Campaign:
    return nlhinf.Campaign(
        name=f"paper regulator, ±5 %, w = 0.1, {runs} runs of {horizon:g} s",
        runs=runs,
        seed=2026,
        parameters={"*": Uncertain.percent(5)},
        disturbances=tuple(ConstantDisturbance(channel=ch, amplitude=(0.1, 0.1)) for ch in ("w0", "w1", "w2")),
        scenario=nlhinf.Scenario(horizon=horizon),
        failure={"final_error": 0.01},
    )


class Sampler:
    """Peak RSS of this process and its descendants, and the CPU time of everything else."""

    def __init__(self, interval: float = 0.1):
        self.interval = interval
        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def tree(self):
        me = psutil.Process()
        return [me] + me.children(recursive=True)

    def rss(self) -> int:
        total = 0
        for p in self.tree():
            try:
                total += p.memory_info().rss
            except psutil.Error:
                pass
        return total

    def _run(self):
        while not self._stop.is_set():
            self.peak = max(self.peak, self.rss())
            time.sleep(self.interval)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, self.rss())
        return False


class CpuShare:
    """Cores used by other processes than this one and its descendants while a block runs."""

    def __init__(self, sampler: Sampler):
        self.sampler = sampler

    def _ours(self) -> float:
        total = 0.0
        for p in self.sampler.tree():
            try:
                t = p.cpu_times()
                total += t.user + t.system
            except psutil.Error:
                pass
        return total

    def __enter__(self):
        t = psutil.cpu_times()
        self.busy0 = t.user + t.system + getattr(t, "nice", 0.0)
        self.ours0 = self._ours()
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        t = psutil.cpu_times()
        busy = t.user + t.system + getattr(t, "nice", 0.0) - self.busy0
        # children that ended during the block are missed by _ours(): a lower bound on ours
        ours = self._ours() - self.ours0
        self.seconds = time.perf_counter() - self.t0
        self.others = max(0.0, (busy - ours) / self.seconds)
        return False


def batch_inputs(plan, chunk_runs: int):
    """The campaign's runs as simulate_batch arguments, chunk by chunk, built before timing."""
    ctrl = controller_for(plan)
    chunks = []
    for start in range(0, plan.runs, chunk_runs):
        plants, q0, c0, ws = [], [], [], []
        twin = ctrl.copy()
        for i in range(start, min(plan.runs, start + chunk_runs)):
            values, rng = run_values(plan, run_seed(plan.seed, i))
            plant, q, v, s, w = run_inputs(plan, values, rng)
            plants.append(plant)
            q0.append(q)
            twin.reset(plan.q_d + (q - plan.q_d) + w[: plan.dof])  # y(0) as the simulator forms it
            c0.append(twin.state)
            ws.append(w)
        chunks.append((plants, np.array(q0), np.array(c0), ws[0]))  # the same constant w for every run
    return ctrl, chunks


def time_batch(plan, ctrl, chunks, threads: int) -> float:
    t0 = time.perf_counter()
    for plants, q0, c0, w in chunks:
        r = nlhinf.simulate_batch(
            plants, ctrl, horizon=plan.horizon, dt=plan.dt, q0=q0, controller_state0=c0, disturbances=w, threads=threads
        )
        assert not r.diverged.any()
        del r
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000, help="runs of the throughput campaign (20 s each)")
    ap.add_argument("--memory-runs", type=int, default=100_000, help="runs of the memory campaign")
    ap.add_argument("--memory-horizon", type=float, default=2.0, help="horizon [s] of the memory campaign")
    ap.add_argument("--quick", action="store_true", help="400 and 4000 runs: a smoke run")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    if args.quick:
        args.runs, args.memory_runs = 400, 4000
    from dask.distributed import Client, LocalCluster

    work = Path(tempfile.mkdtemp(prefix="nlhinf-bench-campaign-"))
    load0 = os.getloadavg()
    sampler = Sampler()
    with sampler:
        t0 = time.perf_counter()
        cluster = LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        )
        client = Client(cluster)
        client.run(lambda: __import__("nlhinf.analysis.campaign.engine"))  # workers import nlhinf before timing
        startup = time.perf_counter() - t0

        campaign = paper_campaign(args.runs, 20.0)
        plan = _plan(campaign, workers=args.workers)
        ctrl, chunks = batch_inputs(plan, plan.chunk_runs)
        with CpuShare(sampler) as b1:
            t_b1 = time_batch(plan, ctrl, chunks, threads=2)
        with CpuShare(sampler) as cc:
            t0 = time.perf_counter()
            result = run_campaign(campaign, work / "throughput", client=client, summarize=False, progress=False)
            t_c = time.perf_counter() - t0
        with CpuShare(sampler) as b2:
            t_b2 = time_batch(plan, ctrl, chunks, threads=2)
        t0 = time.perf_counter()
        from nlhinf.analysis.campaign.store import CampaignStore
        from nlhinf.analysis.campaign.summary import write_summary

        summary = write_summary(result.out, result.plan, CampaignStore(result.out, result.plan))
        t_summary = time.perf_counter() - t0
        peak_throughput = sampler.peak
        del chunks
        client.close()
        cluster.close()

    load_mid = os.getloadavg()
    batch_rate = args.runs / (0.5 * (t_b1 + t_b2))
    camp_rate = args.runs / t_c
    ratio = camp_rate / batch_rate
    gib = 2**30
    minutes = args.memory_runs / camp_rate / 60
    f = summary["failure"]
    print(
        f"""
## Campaigns (`bench/bench_campaign.py`, issue #12)

Measured on {time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}: {platform.processor() or platform.machine()}, \
{psutil.cpu_count()} cores; nlhinf {nlhinf.__version__}, numpy {np.__version__}, \
dask {__import__("dask").__version__}, pyarrow {__import__("pyarrow").__version__}.
Load average {load0[0]:.2f} before, {load_mid[0]:.2f} after; other processes used \
{b1.others:.2f} / {cc.others:.2f} / {b2.others:.2f} cores during batch / campaign / batch \
(the 2-core machine is shared: both figures drop alike, the ratio gets noisy).

Campaign: the paper's H∞ regulator (γ = 350), every coefficient uniform in ±5 %, w = 0.1 on every
channel, {args.runs} runs of 20 s at dt = 1 ms, {plan.chunks} chunks of {plan.chunk_runs} runs, on an
embedded LocalCluster of {args.workers} single-threaded worker processes (started in {startup:.1f} s,
not counted); the batch: `simulate_batch(threads=2)` on the same runs and chunks, plants built
before the clock starts, no metrics, no files.

| what | time | runs/s |
|---|---|---|
| simulate_batch(threads=2), before | {t_b1:.1f} s | {args.runs / t_b1:.1f} |
| campaign through Dask (metrics, Parquet on arrival) | {t_c:.1f} s | {camp_rate:.1f} |
| simulate_batch(threads=2), after | {t_b2:.1f} s | {args.runs / t_b2:.1f} |
| **campaign / batch** | | **{100 * ratio:.1f} %** (target ≥ 85 %: {"met" if ratio >= 0.85 else "NOT met"}) |
| summary (quantiles, 3 worst runs re-simulated, figures) | {t_summary:.1f} s | |

Failure probability (final |e| > 0.01 rad at 20 s): {f["failed"]}/{f["valid_runs"]} = {f["probability"]:.4g},
95 % CI [{f["ci95"][0]:.4g}, {f["ci95"][1]:.4g}]. Peak RSS (client + workers + nannies) during this part:
{peak_throughput / gib:.2f} GiB (the batch's inputs for all {args.runs} runs are held by this process here).
""",
        flush=True,
    )

    # memory: a whole campaign of memory_runs through the embedded cluster, summary included
    mem_campaign = paper_campaign(args.memory_runs, args.memory_horizon)
    mem = Sampler()
    with mem, CpuShare(mem) as cm:
        t0 = time.perf_counter()
        mres = run_campaign(mem_campaign, work / "memory", workers=args.workers, progress=False)
        t_mem = time.perf_counter() - t0
    load1 = os.getloadavg()

    print(f"""
Memory: {args.memory_runs} runs of {args.memory_horizon:g} s (not 20 s: ~{minutes:.0f} min at the rate above),
{mres.plan.chunks} chunks of {mres.plan.chunk_runs} (the same per-chunk memory budget), embedded cluster started
inside, summary included: {t_mem:.1f} s ({args.memory_runs / t_mem:.0f} runs/s), **peak RSS of client + workers +
nannies {mem.peak / gib:.2f} GiB** (target ≤ 1 GiB: {"met" if mem.peak <= gib else "NOT met"}); other processes used
{cm.others:.2f} cores meanwhile (load average {load1[0]:.2f} at the end).
""")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":  # the workers are spawned processes: they re-import this file
    main()
