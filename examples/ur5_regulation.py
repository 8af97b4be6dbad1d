"""The UR5 (6 joints, example-robot-data's URDF) regulated from its zero configuration to a
target q_d by the nonlinear H∞ output feedback, with Dahl friction on every joint.

    python examples/ur5_regulation.py [--out docs/ur5_regulation.png] [--design-out ur5_design.txt]

Needs nlhinf's URDF part (``bash scripts/bootstrap.sh urdf``) and example-robot-data. Writes the
figure (joint positions against q_d, friction states with the observer's estimates, torques) and
prints the design and the run's numbers. --design-out writes the design for the C++ 1 kHz loop
(build/cpp/bench/bench_urdf --realtime --design FILE).
"""

from __future__ import annotations

import argparse

import numpy as np

import nlhinf

Q_D = (0.4, -0.6, 0.8, -0.5, 0.4, 0.3)  # [rad], shoulder_pan … wrist_3
FRICTION = nlhinf.DahlFriction(
    fv=[2.0, 2.0, 1.5, 0.5, 0.5, 0.5],  # N m s/rad
    sigma1=[50.0, 50.0, 50.0, 20.0, 20.0, 20.0],  # N m/rad
    fc=[5.0, 5.0, 3.0, 1.0, 1.0, 1.0],
)  # N m


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/ur5_regulation.png", help="the figure (PNG)")
    parser.add_argument("--design-out", help="write n, γ, q_d, P, Z for build/cpp/bench/bench_urdf --realtime")
    parser.add_argument("--horizon", type=float, default=20.0)
    args = parser.parse_args(argv)

    arm = nlhinf.UrdfArm.example("ur5")  # effort limits 150/28 N m from the URDF
    plant = nlhinf.Plant(arm, FRICTION)
    problem = nlhinf.Problem(plant, Q_D, rho=200.0, eps=0.8, v_bar=0.5)
    search = problem.gamma_iteration()
    gamma = round(1.5 * search.gamma_star)
    design = problem.synthesize(gamma)
    print(
        f"γ* = {search.gamma_star:.4g}; design at γ = {gamma}: residuals (13) {design.residual_P:.1e}, "
        f"(14) {design.residual_Z:.1e}; slowest closed-loop eigenvalue {design.closed_loop_eigenvalues.real.max():.3g}"
    )
    run = nlhinf.simulate(plant, nlhinf.HinfRegulator(design), horizon=args.horizon, dt=1e-3)  # from q = 0
    err = np.abs(run.e)
    for t in (1.0, 2.0, 5.0, args.horizon):
        print(f"t = {t:4g} s: max |q - q_d| = {err[int(round(t / 1e-3))].max():.4f} rad")
    print("peak |τ| [N m]:", np.round(np.abs(run.tau).max(axis=0), 1).tolist(), "(limits", plant.torque_limit, ")")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    run.plot(axes=axes)
    for ax in axes:
        ax.legend(fontsize=6, loc="upper right", ncol=2)
    axes[0].set_title(
        f"UR5 from q = 0 to q_d, Dahl friction on every joint; H∞ output feedback, γ = {gamma}, ρ = 200, v̄ = 0.5",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")

    if args.design_out:
        n = plant.dof
        numbers = [n, gamma, *Q_D, *design.P.ravel(), *design.Z.ravel()]
        with open(args.design_out, "w") as fh:
            fh.write(" ".join(f"{v:.17g}" for v in numbers) + "\n")
        print(f"wrote {args.design_out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
