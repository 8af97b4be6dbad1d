"""Issue 21's targets for nlhinf identify on the package's own synthetic logs (not a timed test).

Panda and UR5, 20 s at 1 kHz, along a random Fourier trajectory and along the exciting
trajectory optimized from the URDF (nlhinf.identify.exciting_trajectory), LuGre truth, 1e-4 rad
encoder noise, 0.2 N m torque noise, time-stamp jitter ±0.1 ms, torque offsets ±0.3 N m, the
true inertias the URDF's scaled per body (so the URDF is a wrong prior). Reports: base
parameters within 2 % (relative error of each, and how many are within), FC and fv (= σ2) within
5 %, held-out rms / noise floor per joint (≤ 1.2), and the wall time of identify (≤ 60 s on 2
cores).

    OPENBLAS_NUM_THREADS=2 PYTHONPATH=python python bench/bench_identify.py [ur5|panda ...]

(BLAS threads = cores: on a shared machine more threads than cores make the small matrix
products of the fits many times slower.) The load average is printed with the time.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

import nlhinf
from nlhinf.identify import exciting_trajectory, synthetic_log
from nlhinf.identify.pipeline import identify
from nlhinf.identify.rigid_body import UrdfRegressor


def case(name: str, optimized: bool) -> None:
    n = 6 if name == "ur5" else 7
    rng = np.random.default_rng(7)
    scale = tuple(1.0 + 0.15 * rng.uniform(-1, 1, n))
    true_arm = nlhinf.UrdfArm.example(name, inertia_scale=scale)
    fc = np.linspace(4.0, 1.0, n)
    friction = nlhinf.LuGreFriction(
        sigma0=[1e5] * n,
        sigma1=[316.0] * n,
        sigma2=list(np.linspace(2.0, 0.5, n)),
        fc=list(fc),
        fs=list(1.2 * fc),
        vs=[0.01] * n,
    )
    prior = nlhinf.UrdfArm.example(name)
    trajectory = None
    if optimized:  # from the prior (the URDF the user has), as on a real robot
        c0 = time.process_time()
        e = exciting_trajectory(
            prior,
            duration=20.0,
            tau_noise=0.2,
            harmonics=6,
            base_frequency=0.2,
            acceleration=15.0,
            restarts=4,
            iterations=40,
        )
        trajectory = e.trajectory
        rel = e.relative[~np.isnan(e.relative)]
        print(
            f"## {name}, optimized exciting trajectory ({time.process_time() - c0:.0f} s CPU): Cramér–Rao 95 % "
            f"half-width ≤ 2 % for {int(np.sum(rel <= 0.02))} of {rel.size} base parameters (widest "
            f"{100 * rel.max():.3g} %; the random start's widest {100 * np.nanmax(e.initial_relative):.3g} %)"
        )
    s = synthetic_log(true_arm, friction, duration=20.0, seed=11, trajectory=trajectory)
    t0, c0 = time.perf_counter(), time.process_time()
    r = identify(s.log, prior, friction=("coulomb-viscous", "lugre"), inertia=True)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    beta_true = r.base.of(UrdfRegressor(true_arm).nominal())
    beta, half = r.base_estimate("lugre")
    # relative errors only where β is not ~0 (a base parameter that is zero in the URDF, e.g. a
    # product of inertia, has no relative error); well identified: 95 % half-width ≤ 2 % of |β|
    big = np.abs(beta_true) > 1e-3 * np.max(np.abs(beta_true))
    rel = np.where(big, np.abs(beta - beta_true) / np.where(big, np.abs(beta_true), 1.0), np.nan)
    well = big & (half <= 0.02 * np.abs(beta_true))
    f = r.models["lugre"].friction
    fc_err = np.abs(f.values[:, 3] / fc - 1)
    fv_err = np.abs(f.values[:, 2] / np.array(friction.sigma2) - 1)
    ratio = r.models["lugre"].rms_held / s.tau_noise
    load = os.getloadavg()[0]
    print(
        f"## {name} ({'optimized' if optimized else 'random'} trajectory): {n} joints, {s.log.samples} samples; "
        f"identify took {seconds:.1f} s wall, {cpu:.1f} s CPU "
        f"(load average {load:.1f}); "
        f"condition {r.condition:.3g}"
    )
    z = np.abs(beta - beta_true) / (half / 1.96)
    print(
        f"base parameters: {r.base.count}; within their 95 % interval: {int(np.sum(z <= 1.96))}, "
        f"max |error|/σ {z.max():.3g}; not ~0: {int(big.sum())}, of which within 2 %: {int(np.sum(rel[big] <= 0.02))}; "
        f"well identified (95 % interval ≤ 2 %): {int(well.sum())}, "
        f"of which within 2 %: {int(np.sum(rel[well] <= 0.02))}"
    )
    c = r.consistent
    print(
        f"physically consistent fit: largest move {np.max(np.abs(c.deviation)):.3g} σ; held-out rms / floor with it: "
        + ", ".join(f"{x:.3g}" for x in r.consistent_rms[1] / s.tau_noise)
    )
    print("FC rel. error per joint: " + ", ".join(f"{x:.3g}" for x in fc_err))
    print("fv (σ2) rel. error per joint: " + ", ".join(f"{x:.3g}" for x in fv_err))
    print("held-out rms / noise floor (lugre): " + ", ".join(f"{x:.3g}" for x in ratio))
    print(
        "held-out rms / noise floor (coulomb-viscous): "
        + ", ".join(f"{x:.3g}" for x in r.models["coulomb-viscous"].rms_held / s.tau_noise)
    )
    print(f"warnings: {len(r.warnings)}", flush=True)


if __name__ == "__main__":
    for name in sys.argv[1:] or ("ur5", "panda"):
        for optimized in (False, True):
            case(name, optimized)
