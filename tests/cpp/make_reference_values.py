"""Writes reference_values.hpp: worked values of the independent numpy oracle
(tests/oracle/reference.py) for the C++ tests, so that the C++ tests alone check the core
against an independent computation. It imports the oracle only, never nlhinf.

    python tests/cpp/make_reference_values.py tests/cpp/reference_values.hpp
"""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from oracle import reference as ref  # noqa: E402

PAPER_ARM = dict(m11=8.77, m12=0.76, m22=0.62, b=0.51, g1=74.48, g2=6.174)
PAPER_FRICTION = dict(fv=(1.0, 1.2), sigma1=(1.0, 1.0), fc=(5.0, 1.0))


def plant(arm=PAPER_ARM, friction=PAPER_FRICTION):
    return SimpleNamespace(arm=SimpleNamespace(**arm), friction=SimpleNamespace(dof=2, **friction))


def arr(a) -> str:
    return "{" + ", ".join(repr(float(v)) for v in np.ravel(a)) + "}"


def spd(seed, scale):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(6, 6))
    return scale * (A @ A.T / 6 + np.eye(6))


def plant_cases():
    rng = np.random.default_rng(1)
    out = []
    for k, (arm, fr) in enumerate(
        [
            (PAPER_ARM, PAPER_FRICTION),
            (
                dict(m11=3.0, m12=0.5, m22=1.0, b=0.4, g1=10.0, g2=3.0),
                dict(fv=(0.2, 0.0), sigma1=(3.0, 0.5), fc=(2.0, 0.7)),
            ),
        ]
    ):
        for j in range(3):
            q_d, x, tau, w = (
                rng.uniform(-1, 1, 2),
                rng.uniform(-2, 2, 6),
                rng.uniform(-20, 20, 2),
                rng.uniform(-1, 1, 6),
            )
            p = plant(arm, fr)
            rhs = ref.plant_rhs(p, q_d, x, tau, w)
            step = ref.rk4_step(lambda s, p=p, q_d=q_d, tau=tau, w=w: ref.plant_rhs(p, q_d, s, tau, w), x, 1e-3)
            out.append(
                f'  {{"plant {k}.{j}", {arr(list(arm.values()))}, {arr(fr["fv"])}, {arr(fr["sigma1"])}, '
                f"{arr(fr['fc'])}, {arr(q_d)}, {arr(x)}, {arr(tau)}, {arr(w)}, 1e-3, {arr(rhs)}, {arr(step)}}}"
            )
    return out


def hinf_cases():
    out = []
    p = plant()
    rng = np.random.default_rng(2)
    for k, gamma in enumerate((1.05, 2.0, 350.0)):  # γ near 1: the γ⁻² terms are of order one
        P, Z = spd(10 + k, 3.0), spd(20 + k, 2.0)
        q_d = np.array([0.1, 0.3])
        xi = rng.uniform(-0.5, 0.5, 6)
        y = q_d + rng.uniform(-0.3, 0.3, 2)
        rhs = ref.regulator_rhs(p, q_d, P, Z, gamma, xi, y)
        u = ref.regulator_control(p, q_d, P, xi)
        tau = ref.gravity(p.arm, q_d) + u
        xi_next = ref.rk4_step(
            lambda s, q_d=q_d, P=P, Z=Z, gamma=gamma, y=y: ref.regulator_rhs(p, q_d, P, Z, gamma, s, y), xi, 2e-3
        )
        out.append(
            f'  {{"hinf gamma={gamma}", {arr(P)}, {arr(Z)}, {gamma!r}, {arr(q_d)}, {arr(xi)}, {arr(y)}, 2e-3, '
            f"{arr(rhs)}, {arr(u)}, {arr(tau)}, {arr(xi_next)}}}"
        )
    return out


def loop_cases():
    out = []
    true_arm = {k: v * 1.05 for k, v in PAPER_ARM.items()}
    for k, (gamma, every, w) in enumerate(((50.0, 1, np.zeros(6)), (3.0, 2, np.full(6, 0.1)))):
        P, Z = spd(30 + k, 3.0), spd(40 + k, 2.0)
        q_d = np.array([0.1, 0.3])
        x0 = np.concatenate([-q_d, [0.2, -0.1], [0.05, 0.0]])
        steps = 40
        controller = ref.HinfController(plant(), q_d, P, Z, gamma)
        r = ref.simulate(plant(true_arm), controller, x0, 1e-3, steps, control_every=every, disturbance=w)
        out.append(
            f'  {{"loop {k}", {arr(list(true_arm.values()))}, {arr(P)}, {arr(Z)}, {gamma!r}, {arr(q_d)}, '
            f"{arr(x0)}, {arr(w)}, 1e-3, {steps}, {every}, {arr(r['x'][-1])}, {arr(r['c'][-1])}, {arr(r['tau'][-1])}}}"
        )
    return out


def lugre_cases():
    out = []
    rng = np.random.default_rng(3)
    for k, (sigma0, sigma1) in enumerate(((1e5, 316.0), (1e3, 10.0), (20.0, 0.0))):
        fr = dict(
            sigma0=(sigma0, sigma0 / 2),
            sigma1=(sigma1, sigma1),
            sigma2=(1.0, 1.2),
            fc=(5.0, 1.0),
            fs=(6.0, 1.5),
            vs=(0.01, 0.05),
        )
        p = SimpleNamespace(arm=SimpleNamespace(**PAPER_ARM), friction=SimpleNamespace(dof=2, **fr))
        q_d, tau = np.array([0.1, 0.3]), rng.uniform(-20, 20, 2)
        x = np.concatenate([rng.uniform(-0.5, 0.5, 2), rng.uniform(-1, 1, 2), rng.uniform(-5e-5, 5e-5, 2)])
        w = rng.uniform(-0.1, 0.1, 6)
        assert ref.is_lugre(p.friction)
        rhs = ref.plant_rhs(p, q_d, x, tau, w)
        step = ref.plant_step(p, q_d, x, tau, w, 1e-3)
        out.append(
            f'  {{"lugre {k}", {arr(fr["sigma0"])}, {arr(fr["sigma1"])}, {arr(fr["sigma2"])}, {arr(fr["fc"])}, '
            f"{arr(fr['fs'])}, {arr(fr['vs'])}, {arr(q_d)}, {arr(x)}, {arr(tau)}, {arr(w)}, 1e-3, "
            f"{arr(rhs)}, {arr(step)}}}"
        )
    return out


def main():
    out = []
    print = out.append  # noqa: A001 - the header is collected, then written whole
    print("""// Generated by tests/cpp/make_reference_values.py from the numpy oracle (tests/oracle/reference.py):
// worked values of an independent implementation for the C++ tests. Do not edit; regenerate.
#pragma once

#include <vector>

namespace reference {

struct PlantCase {
  const char* name;
  double arm[6], fv[2], sigma1[2], fc[2], q_d[2], x[6], tau[2], w[6], dt, rhs[6], step[6];
};
struct LuGreCase {
  const char* name;
  double sigma0[2], sigma1[2], sigma2[2], fc[2], fs[2], vs[2], q_d[2], x[6], tau[2], w[6], dt, rhs[6], step[6];
};
struct HinfCase {  // the paper's plant as the nominal model
  const char* name;
  double P[36], Z[36], gamma, q_d[2], xi[6], y[2], dt, rhs[6], u[2], tau[2], xi_next[6];
};
struct LoopCase {  // true plant: arm coefficients given, the paper's friction; nominal model: the paper's
  const char* name;
  double arm[6], P[36], Z[36], gamma, q_d[2], x0[6], w[6], dt;
  long steps;
  int control_every;
  double x_end[6], xi_end[6], tau_end[2];
};
""")
    for name, kind, rows in (
        ("plant_cases", "PlantCase", plant_cases()),
        ("lugre_cases", "LuGreCase", lugre_cases()),
        ("hinf_cases", "HinfCase", hinf_cases()),
        ("loop_cases", "LoopCase", loop_cases()),
    ):
        print(f"inline const std::vector<{kind}> {name} = {{\n" + ",\n".join(rows) + "\n};\n")
    print("}  // namespace reference")
    Path(sys.argv[1]).write_text("\n".join(out) + "\n")


if __name__ == "__main__":
    main()
