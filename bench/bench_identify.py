"""Issue 21's targets for nlhinf identify on the package's own synthetic logs (not a timed test).

Panda and UR5, 20 s at 1 kHz, LuGre truth, 1e-4 rad encoder noise, 0.2 N m torque noise, time-
stamp jitter ±0.1 ms, torque offsets ±0.3 N m, the true inertias the URDF's scaled per body
(so the URDF is a wrong prior). Reports: base parameters within 2 % (relative error of each, and
how many are within), FC and fv (= σ2) within 5 %, held-out rms / noise floor per joint (≤ 1.2),
and the wall time of identify (≤ 60 s on 2 cores).

    PYTHONPATH=python python bench/bench_identify.py [ur5|panda ...]
"""

from __future__ import annotations

import sys
import time

import numpy as np

import nlhinf
from nlhinf.identify import synthetic_log
from nlhinf.identify.pipeline import identify
from nlhinf.identify.rigid_body import UrdfRegressor


def case(name: str) -> None:
    n = 6 if name == "ur5" else 7
    rng = np.random.default_rng(7)
    scale = tuple(1.0 + 0.15 * rng.uniform(-1, 1, n))
    true_arm = nlhinf.UrdfArm.example(name, inertia_scale=scale)
    fc = np.linspace(4.0, 1.0, n)
    friction = nlhinf.LuGreFriction(
        sigma0=[1e5] * n, sigma1=[316.0] * n, sigma2=list(np.linspace(2.0, 0.5, n)), fc=list(fc), fs=list(1.2 * fc), vs=[0.01] * n
    )
    s = synthetic_log(true_arm, friction, duration=20.0, seed=11)
    prior = nlhinf.UrdfArm.example(name)
    t0 = time.perf_counter()
    r = identify(s.log, prior, friction=("coulomb-viscous", "lugre"), inertia=True)
    seconds = time.perf_counter() - t0
    beta_true = r.base.of(UrdfRegressor(true_arm).nominal())
    beta, half = r.base_estimate("lugre")
    rel = np.abs(beta - beta_true) / np.abs(beta_true)
    big = np.abs(beta_true) > 1e-3 * np.max(np.abs(beta_true))
    f = r.models["lugre"].friction
    fc_err = np.abs(f.values[:, 3] / fc - 1)
    fv_err = np.abs(f.values[:, 2] / np.array(friction.sigma2) - 1)
    ratio = r.models["lugre"].rms_held / s.tau_noise
    print(f"## {name}: {n} joints, {s.log.samples} samples; identify took {seconds:.1f} s; condition {r.condition:.3g}")
    print(f"base parameters: {r.base.count}; within 2 %: {int(np.sum(rel <= 0.02))}; median rel. error {np.median(rel):.3g}; "
          f"max over the {int(big.sum())} not tiny (|β| > 1e-3 max): {np.max(rel[big]):.3g}; within their 95 % interval: "
          f"{int(np.sum(np.abs(beta - beta_true) <= half))}")
    print("FC rel. error per joint: " + ", ".join(f"{x:.3g}" for x in fc_err))
    print("fv (σ2) rel. error per joint: " + ", ".join(f"{x:.3g}" for x in fv_err))
    print("held-out rms / noise floor (lugre): " + ", ".join(f"{x:.3g}" for x in ratio))
    print("held-out rms / noise floor (coulomb-viscous): " + ", ".join(f"{x:.3g}" for x in r.models["coulomb-viscous"].rms_held / s.tau_noise))
    print(f"warnings: {len(r.warnings)}")


if __name__ == "__main__":
    for name in sys.argv[1:] or ("ur5", "panda"):
        case(name)
