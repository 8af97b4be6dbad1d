"""``nlhinf excite --robot ROBOT --out DIR``: the exciting trajectory to run on a robot before
``nlhinf identify`` (nlhinf.identify.excitation), optimized from the robot's URDF; writes
trajectory.csv (t, q_<joint>, dq_<joint>, ddq_<joint>) and excitation.md (the Cramér–Rao bound of
each base parameter for the log it will give), all or nothing."""

from __future__ import annotations

import argparse
import sys

import numpy as np

#: The API's argument names as this command's options, for messages.
OPTIONS = {
    "robot": "--robot",
    "path": "--robot",
    "duration": "--duration",
    "rate": "--rate",
    "tau_noise": "--tau-noise",
    "harmonics": "--harmonics",
    "base_frequency": "--base-frequency",
    "acceleration": "--acceleration",
    "speed_fraction": "--speed-fraction",
    "reach_fraction": "--reach-fraction",
    "holdout": "--holdout",
}
#: The settings passed through to exciting_trajectory (its defaults are the options' defaults).
SETTINGS = (
    ("duration", float, "length of the log [s], a whole number of periods"),
    ("rate", float, "sampling rate of the log and of trajectory.csv [Hz]"),
    ("tau_noise", float, "expected torque noise standard deviation [N m]"),
    ("harmonics", int, "harmonics of the Fourier series"),
    ("base_frequency", float, "base frequency of the series [Hz]"),
    ("acceleration", float, "largest joint acceleration [rad/s²]"),
    ("speed_fraction", float, "fraction of each velocity limit used"),
    ("reach_fraction", float, "fraction of each position range used"),
)
FILES = ("trajectory.csv", "excitation.md")
#: Relative 95 % half-width above which the report says a parameter is not pinned down.
PINNED = 0.02


def add_parser(subparsers) -> argparse.ArgumentParser:
    import inspect

    from ..identify.excitation import exciting_trajectory
    from ..identify.pipeline import HOLDOUT

    default = {k: v.default for k, v in inspect.signature(exciting_trajectory).parameters.items()}
    p = subparsers.add_parser(
        "excite",
        help="the exciting trajectory to log on a robot for nlhinf identify, optimized from its URDF",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
        description="Choose a periodic Fourier trajectory per joint, within the URDF's position and velocity "
        "limits and a stated acceleration, that minimizes the widest relative Cramér-Rao interval of the "
        "rigid body's base parameters for the log it gives (identify's fit: offsets, Coulomb and viscous "
        "friction included); write it sampled at --rate and a report of the intervals to expect.",
    )
    p.add_argument("--robot", default="two-link", help="two-link, ur5, panda, a URDF path or example-robot-data:<name>")
    for key, kind, text in SETTINGS:
        p.add_argument(OPTIONS[key], type=kind, default=default[key], help=text)
    p.add_argument("--holdout", type=float, default=HOLDOUT, help="fraction identify will hold out for validation")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--force", action="store_true", help="replace files of the same name in --out")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from .._files import check_output_dir, staged_output
    from ..errors import ParameterError
    from ..identify.excitation import exciting_trajectory
    from ..identify.pipeline import resolve_robot
    from ..progress import Progress

    check_output_dir(args.out, FILES, replace=args.force)
    with Progress(2) as progress:
        progress.step("optimizing the trajectory")
        try:
            arm = resolve_robot(args.robot)
            settings = {key: getattr(args, key) for key, _, _ in SETTINGS}
            result = exciting_trajectory(arm, holdout=args.holdout, **settings)
        except ParameterError as exc:  # name the option the user typed
            if exc.name in OPTIONS:
                raise type(exc)(OPTIONS[exc.name], exc.value, exc.rule) from None
            raise
        progress.step("writing files")
        tau, effort = torque_peaks(result, arm)
        replaced = check_output_dir(args.out, FILES, replace=args.force)
        with staged_output(args.out, names=FILES, replace=args.force) as tmp:
            (tmp / "trajectory.csv").write_text(trajectory_csv(result, arm, args.duration, args.rate), encoding="utf-8")
            (tmp / "excitation.md").write_text(report(result, arm, args, tau, effort), encoding="utf-8")
    rel = result.relative[~np.isnan(result.relative)]
    if over := [j for j, x, limit in zip(arm.joint_names, tau, effort) if x > limit]:
        print(
            f"warning: the rigid-body torque exceeds the URDF's effort limit on {', '.join(over)}; "
            "lower --acceleration or --speed-fraction",
            file=sys.stderr,
        )
    print(
        f"{int(np.sum(rel <= PINNED))} of {rel.size} base parameters to ±{100 * PINNED:g} % at the best "
        f"(widest {100 * rel.max():.3g} %; a random trajectory's {100 * np.nanmax(result.initial_relative):.3g} %)"
    )
    print(f"wrote {args.out}/: {', '.join(FILES)}" + (f" (replaced {', '.join(replaced)})" if replaced else ""))
    return 0


def trajectory_csv(result, arm, duration: float, rate: float) -> str:
    """The trajectory sampled at ``rate`` for ``duration`` seconds, one row per sample."""
    t = np.arange(int(round(duration * rate)) + 1) / rate
    q, dq, ddq = result.trajectory(t)
    names = [f"{kind}_{j}" for kind in ("q", "dq", "ddq") for j in arm.joint_names]
    rows = np.column_stack([t, q, dq, ddq])
    lines = [",".join(["t", *names])] + [",".join(f"{x:.9g}" for x in row) for row in rows]
    return "\n".join(lines) + "\n"


def report(result, arm, args, tau, effort) -> str:
    """excitation.md: the settings, the trajectory's peaks (``tau``, ``effort``: torque_peaks) and
    the bound per base parameter."""
    tr = result.trajectory
    q, dq, ddq = tr(np.linspace(0.0, tr.period, 4000, endpoint=False))
    start, end = result.fit_window
    lines = [
        f"# Exciting trajectory for {args.robot}",
        "",
        f"A Fourier series of {args.harmonics} harmonics of {args.base_frequency:g} Hz per joint (period "
        f"{tr.period:g} s), for a {args.duration:g} s log at {args.rate:g} Hz; identify's fit will use "
        f"{start:g}–{end:g} s (the filter's edge trims and the held-out {args.holdout:g} removed).",
        "",
        "| joint | q min [rad] | q max [rad] | peak q̇ [rad/s] | peak q̈ [rad/s²] | peak rigid-body τ [N m] | τ limit |",
        "|---|---|---|---|---|---|---|",
    ]
    for j, name in enumerate(arm.joint_names):
        lines.append(
            f"| {name} | {q[:, j].min():.4g} | {q[:, j].max():.4g} | {np.abs(dq[:, j]).max():.4g} | "
            f"{np.abs(ddq[:, j]).max():.4g} | {tau[j]:.4g} | {effort[j]:.4g} |"
        )
    lines += [
        "",
        f"Cramér–Rao 95 % half-width of each base parameter with {args.tau_noise:g} N m of white torque noise",
        "(no unbiased fit of this log has a narrower interval), relative to its value in the URDF;",
        f"'≈ 0' where the URDF gives it as about zero. Above ±{100 * PINNED:g} %: not pinned down.",
        "",
        "| base parameter | URDF value | half-width | relative | random start |",
        "|---|---|---|---|---|",
    ]
    for name, prior, half, rel, rel0 in zip(
        result.names, result.prior, result.half_width, result.relative, result.initial_relative
    ):
        shown = "≈ 0" if np.isnan(rel) else f"{100 * rel:.3g} %" + (" (not pinned)" if rel > PINNED else "")
        start_shown = "≈ 0" if np.isnan(rel0) else f"{100 * rel0:.3g} %"
        lines.append(f"| {name} | {prior:.5g} | {half:.3g} | {shown} | {start_shown} |")
    return "\n".join(lines) + "\n"


def torque_peaks(result, arm):
    """Peak |τ| per joint of the rigid body along one period, by the URDF's own inverse dynamics
    (friction adds to it), and the URDF's effort limits (inf where it gives none)."""
    tr = result.trajectory
    q, dq, ddq = tr(np.linspace(0.0, tr.period, 400, endpoint=False))
    tau = np.array([arm.mass(x) @ a + arm.bias(x, v) for x, v, a in zip(q, dq, ddq)])
    effort = np.asarray(getattr(arm, "effort_limit", np.full(arm.dof, np.inf)), dtype=float)
    return np.max(np.abs(tau), axis=0), effort
