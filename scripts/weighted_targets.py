"""Measure a weighted design against issue #10's targets on the paper's arm (|τ_i| ≤ 40 N m).

    PYTHONPATH=python python scripts/weighted_targets.py ['{"i": 20.0}']    (params as JSON, optional)

Case 1: q(0) = 0, q_d = (0.1, 0.3), no disturbance, nominal plant: 2 % settling, overshoot, final
error. Case 2: w = 0.1 on every component, +5 % (and −5 %) plant: |q − q_d + w0| at 20 s. Monte
Carlo: 200 plants ±20 % (seeds 0…199), case-1 conditions: divergence, final error, settling and
overshoot. The design is nlhinf.weighted_regulator (initial estimate at the measurement).
"""

import json
import sys

import numpy as np

import nlhinf
from nlhinf.analysis.metrics import overshoot, settling_time

QD = np.array([0.1, 0.3])
PLANT = nlhinf.Plant(torque_limit=40.0)


def main(params=None, runs=200):
    reg = nlhinf.weighted_regulator(PLANT, QD, params)
    d = reg.design
    print(f"gamma = {d.gamma:.6g}, |λ|max of the regulator · 1 ms = {d.regulator_speed * 1e-3:.3f}")
    for ie in ("measurement", "zero"):
        for fc in (False, True):
            r = nlhinf.HinfRegulator(d, initial_estimate=ie, friction_compensation=fc)
            c1 = nlhinf.simulate(PLANT, r, horizon=20.0)
            c2 = [nlhinf.simulate(PLANT.varied(v), r, horizon=20.0, disturbance=np.full(6, 0.1)) for v in ("+5%", "-5%")]
            print(f"initial_estimate={ie:11s} friction_compensation={fc!s:5s}: case 1 settling "
                  f"{settling_time(c1.t, c1.q, QD, np.zeros(2))} s, overshoot "
                  f"{np.round(overshoot(c1.q, QD, np.zeros(2)), 2).tolist()} %, final |e| {np.abs(c1.e[-1]).max():.2e}, "
                  f"time at the limit {np.sum(np.any(np.abs(c1.tau) >= 40.0, axis=1)) * 1e-3:.3f} s; case 2 "
                  f"|q − q_d + w0| (+5 %, −5 %) = {[float(f'{np.abs(c.e[-1] + 0.1).max():.3e}') for c in c2]}")
    plants = [PLANT.varied("random", seed=s, fraction=0.2) for s in range(runs)]
    b = nlhinf.simulate_batch(plants, reg, horizon=20.0)
    ts, ov = [], []
    for k in range(runs):
        if b.diverged[k]:
            continue
        q = b.x[k, :, :2] + QD
        s = settling_time(b.t, q, QD, np.zeros(2))
        ts.append(max(np.inf if x is None else x for x in s))
        ov.append(max(overshoot(q, QD, np.zeros(2))))
    fin = np.abs(b.x[:, -1, :2]).max(axis=1)
    print(f"Monte Carlo {runs} plants ±20 %: diverged {int(np.sum(b.diverged))}, max final |e| {np.nanmax(fin):.2e}, "
          f"settling median {np.median(ts):.3f} s / max {np.max(ts):.3f} s ({int(np.sum(np.array(ts) <= 1.5))} ≤ 1.5 s), "
          f"overshoot median {np.median(ov):.2f} % / max {np.max(ov):.2f} % ({int(np.sum(np.array(ov) <= 10))} ≤ 10 %)")


if __name__ == "__main__":
    main(json.loads(sys.argv[1]) if len(sys.argv) > 1 else None)
