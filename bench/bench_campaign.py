"""Benchmark of robustness campaigns (issues #12, #23): CPU per run against the batch, throughput, memory.

0. CPU per run (issue #23, class 9), for two kinds of disturbance: the paper's constant
   w = 0.1 on every channel, and time-varying ones (a step and a sinusoid on w1, band-limited
   noise on w0, every knob sampled). A campaign's CPU per run is compared with
   ``simulate_batch``'s on exactly the same runs (plants, initial states, controller states and
   disturbance tables built by the campaign's own functions before the clock starts). Two
   ratios, both simulate_batch CPU / campaign CPU: (a) a worker's: ``monte_carlo_chunk``
   (inputs, batch, metrics, envelope) against ``simulate_batch(threads=1)`` on each chunk, back
   to back, by ``time.process_time``; (b) the whole campaign through the embedded 2-worker
   cluster (CPU of this process and every worker, nanny and scheduler: Dask and Parquet
   included) against ``simulate_batch(threads=2)``. Each is repeated (``--repeat``), alternating
   batch and campaign, and the median is reported. Target ≥ 90 % in both kinds.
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
    PYTHONPATH=python .venv/bin/python bench/bench_campaign.py --only cpu # part 0 alone, a few minutes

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
from nlhinf.study.campaign import (
    ConstantDisturbance,
    NoiseDisturbance,
    SinusoidDisturbance,
    StepDisturbance,
    Uncertain,
    run_campaign,
)
from nlhinf.study.campaign.engine import (
    batch_disturbances,
    chunk_inputs,
    chunk_values,
    controller_for,
    controller_states0,
    monte_carlo_chunk,
)
from nlhinf.study.campaign.planning import plan_campaign
from nlhinf.study.campaign.uncertainty import run_seed

#: The disturbances of part 0: the paper's constant one, and time-varying ones with every knob sampled.
DISTURBANCES = {
    "constant": tuple(ConstantDisturbance(channel=ch, amplitude=(0.1, 0.1)) for ch in ("w0", "w1", "w2")),
    "steps, sinusoids, noise": (
        StepDisturbance(channel="w1", amplitude=(-0.5, 0.5), at=(2.0, 10.0)),
        SinusoidDisturbance(channel="w1", amplitude=(0.0, 0.2), frequency=(0.2, 5.0)),
        NoiseDisturbance(channel="w0", amplitude=(0.0, 1e-4), band=(1.0, 50.0)),
    ),
}


def paper_campaign(runs: int, horizon: float, kind: str = "constant") -> nlhinf.Campaign:
    return nlhinf.Campaign(
        name=f"paper regulator, ±5 %, {kind} disturbances, {runs} runs of {horizon:g} s",
        runs=runs,
        seed=2026,
        parameters={"*": Uncertain.percent(5)},
        disturbances=DISTURBANCES[kind],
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
        self.ours = self._ours() - self.ours0
        self.seconds = time.perf_counter() - self.t0
        self.others = max(0.0, (busy - self.ours) / self.seconds)
        return False


def batch_inputs(plan, chunk_runs: int):
    """The campaign's runs as simulate_batch arguments, chunk by chunk, built before timing by the
    campaign's own functions: (plants, keyword arguments) per chunk."""
    ctrl = controller_for(plan)
    chunks = []
    for start in range(0, plan.runs, chunk_runs):
        seeds = [run_seed(plan.seed, i) for i in range(start, min(plan.runs, start + chunk_runs))]
        plants, refused, (q0, v0, s0), w = chunk_inputs(plan, *chunk_values(plan, seeds))
        assert not any(refused)
        kwargs = dict(
            q0=q0,
            v0=v0,
            s0=s0,
            controller_state0=controller_states0(plan, ctrl, q0, w),
            disturbances=batch_disturbances(w),
            state_bound=plan.state_bound,
        )
        chunks.append((plants, kwargs))
    return ctrl, chunks


def batch_chunk(plan, ctrl, chunk, threads: int) -> None:
    plants, kwargs = chunk
    r = nlhinf.simulate_batch(plants, ctrl, horizon=plan.horizon, dt=plan.dt, threads=threads, **kwargs)
    assert not r.diverged.any()


def time_batch(plan, ctrl, chunks, threads: int) -> float:
    t0 = time.perf_counter()
    for chunk in chunks:
        batch_chunk(plan, ctrl, chunk, threads)
    return time.perf_counter() - t0


def worker_cpu(plan, ctrl, chunks) -> tuple[float, float]:
    """(batch, campaign) CPU seconds of one pass over the chunks in this process, one thread,
    chunk by chunk back to back."""
    batch = campaign = 0.0
    for k, chunk in enumerate(chunks):
        t0 = time.process_time()
        batch_chunk(plan, ctrl, chunk, threads=1)
        t1 = time.process_time()
        monte_carlo_chunk(plan, *plan.chunk_range(k), threads=1)
        t2 = time.process_time()
        batch += t1 - t0
        campaign += t2 - t1
    return batch, campaign


def cpu_part(args, client, sampler, work: Path) -> str:
    """Part 0: the Markdown lines of the CPU-per-run comparison for both kinds."""
    lines = [
        "| disturbances | worker: batch / monte_carlo_chunk CPU | campaign through Dask: batch / campaign CPU |",
        "|---|---|---|",
    ]
    for kind in DISTURBANCES:
        campaign = paper_campaign(args.cpu_runs, 20.0, kind)
        plan = plan_campaign(campaign, workers=args.workers)
        ctrl, chunks = batch_inputs(plan, plan.chunk_runs)
        worker, dask = [], []
        for rep in range(args.repeat):
            b, c = worker_cpu(plan, ctrl, chunks)
            worker.append(b / c)
            with CpuShare(sampler) as b1:
                t0 = time.process_time()
                time_batch(plan, ctrl, chunks, threads=2)
                batch = time.process_time() - t0  # every thread of this process: the batch's own
            with CpuShare(sampler) as cc:
                run_campaign(campaign, work / f"cpu-{rep}", client=client, summarize=False, progress=False)
            dask.append(batch / cc.ours)
            shutil.rmtree(work / f"cpu-{rep}", ignore_errors=True)
            print(
                f"# {kind}, pass {rep + 1}: worker {100 * worker[-1]:.1f} %, through Dask {100 * dask[-1]:.1f} % "
                f"(others used {b1.others:.2f} / {cc.others:.2f} cores)",
                flush=True,
            )
        wm, dm = float(np.median(worker)), float(np.median(dask))
        lines.append(
            f"| {kind} | **{100 * wm:.1f} %** ({', '.join(f'{100 * r:.1f}' for r in worker)}) "
            f"| **{100 * dm:.1f} %** ({', '.join(f'{100 * r:.1f}' for r in dask)}) |"
        )
    return (
        f"\nCPU per run (issue #23, target ≥ 90 %): {args.cpu_runs} runs of 20 s per kind, chunks of "
        f"{plan.chunk_runs}; {args.repeat} passes each, the median in bold (every pass in brackets).\n\n"
        + "\n".join(lines)
        + "\n"
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=10_000, help="runs of the throughput campaign (20 s each)")
    ap.add_argument("--memory-runs", type=int, default=100_000, help="runs of the memory campaign")
    ap.add_argument("--memory-horizon", type=float, default=2.0, help="horizon [s] of the memory campaign")
    ap.add_argument("--quick", action="store_true", help="400 and 4000 runs: a smoke run")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cpu-runs", type=int, default=64, help="runs per kind of the CPU-per-run part (20 s each)")
    ap.add_argument("--repeat", type=int, default=3, help="passes of the CPU-per-run part")
    ap.add_argument("--only", choices=["cpu", "all"], default="all", help="cpu: the CPU-per-run part alone")
    args = ap.parse_args()
    if args.quick:
        args.runs, args.memory_runs, args.cpu_runs, args.repeat = 400, 4000, 16, 1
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
        client.run(lambda: __import__("nlhinf.study.campaign.engine"))  # workers import nlhinf before timing
        startup = time.perf_counter() - t0
        print(cpu_part(args, client, sampler, work), flush=True)
        if args.only == "cpu":
            client.close()
            cluster.close()
            shutil.rmtree(work, ignore_errors=True)
            return

        campaign = paper_campaign(args.runs, 20.0)
        plan = plan_campaign(campaign, workers=args.workers)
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
        from nlhinf.study.campaign.store import CampaignStore
        from nlhinf.study.campaign.summary import write_summary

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
