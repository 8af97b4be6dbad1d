"""What ``nlhinf identify --out DIR`` writes, all or nothing (nlhinf._files.staged_output):

- ``report.md``: per joint residual rms on the fit and held-out parts for every model, the
  parameter table with 95 % intervals, the warnings (parameters the log does not pin down);
- ``parameters.json``: the same numbers;
- ``torque.png``: measured vs predicted torque per joint (the best model and the rigid body alone);
- ``campaign.toml`` (when a dynamic friction model, LuGre or Dahl, was fitted: a campaign runs
  nlhinf plants): a campaign file (docs/campaign.md) of the identified plant whose
  ``[uncertain]`` table holds the 95 % intervals of what was identified;
- ``identified.urdf`` (URDF arm with ``--inertia``): see :mod:`.urdf_out`.
"""

from __future__ import annotations

import json
import math

import numpy as np

from ..models.arm import TwoLinkArm
from .friction_fit import Z95

REPORT_FILES = ("report.md", "parameters.json", "torque.png")
#: Every file an identification may write (what --out is checked against before the work).
ALL_FILES = REPORT_FILES + ("campaign.toml", "identified.urdf")
#: The plant models a campaign can run (nlhinf plants: Dahl or LuGre friction).
CAMPAIGN_MODELS = ("lugre", "dahl")


def output_names(result) -> tuple[str, ...]:
    """The files written for ``result``: the report's, the campaign file when a model a campaign
    can run was fitted, the URDF for a URDF arm's inertias."""
    names: tuple[str, ...] = REPORT_FILES
    if any(k in result.models for k in CAMPAIGN_MODELS):
        names += ("campaign.toml",)
    if result.inertia and not isinstance(result.arm, TwoLinkArm):
        names += ("identified.urdf",)
    return names


def _parameter_rows(result):
    """(model, parameter, value, low, high) of every fitted parameter."""
    rows = []
    joints = result.arm.joint_names
    for m in result.models.values():
        for name, x, s in zip(m.columns, m.linear.x, m.linear.std):
            rows.append((m.name, name, float(x), float(x - Z95 * s), float(x + Z95 * s)))
        if m.friction is not None:
            f = m.friction
            for j, joint in enumerate(joints):
                for p, pname in enumerate(f.names):
                    rows.append(
                        (m.name, f"{pname}[{joint}]", float(f.values[j, p]), float(f.low[j, p]), float(f.high[j, p]))
                    )
    return rows


def summary(result) -> dict:
    """The numbers of the report as a JSON-ready dict (non-finite numbers as null)."""

    def num(x):
        return float(x) if math.isfinite(x) else None

    return {
        "arm": repr(result.arm),
        "joints": list(result.arm.joint_names),
        "samples": int(result.data.t.size),
        "fit_samples": int(result.split),
        "step": result.data.step,
        "cutoff_hz": result.data.cutoff,
        "condition_number": num(result.condition),
        "inertia": result.inertia,
        "best_model": result.best,
        "rms": {
            k: {"fit": [num(x) for x in m.rms_fit], "held_out": [num(x) for x in m.rms_held]}
            for k, m in result.models.items()
        },
        "parameters": [
            {"model": mo, "name": n, "value": num(v), "low95": num(lo), "high95": num(hi)}
            for mo, n, v, lo, hi in _parameter_rows(result)
        ],
        "warnings": list(result.warnings),
        "consistent_inertia": None
        if result.consistent is None
        else {
            "method": result.consistent.method,
            "theta": [num(x) for x in result.consistent.theta],
            "base": [num(x) for x in result.consistent.beta],
            "deviation_sigmas": [num(x) for x in result.consistent.deviation],
            "rms_fit": [num(x) for x in result.consistent_rms[0]],
            "rms_held_out": [num(x) for x in result.consistent_rms[1]],
        },
    }


def report_text(result) -> str:
    joints = result.arm.joint_names
    lines = [
        "# Identification report",
        "",
        f"Arm: {result.arm!r}; {result.data.t.size} samples at {1 / result.data.step:.4g} Hz "
        "after the filter's edge trims, "
        f"the first {result.split} fitted, the rest held out. Derivatives: zero-phase Butterworth at "
        f"{result.data.cutoff:g} Hz. Condition number of the scaled regressor: {result.condition:.3g}.",
        f"Inertial parameters: {'identified (base parameters)' if result.inertia else 'the arm model as given'}.",
        f"Best model on the held-out part: **{result.best}**.",
        "",
        "## Residual torque rms per joint [N m]",
        "",
        "| model | " + " | ".join(f"{j} fit / held-out" for j in joints) + " |",
        "|---|" + "---|" * len(joints),
    ]
    for k, m in result.models.items():
        label = "rigid body alone" if k == "rigid" else f"rigid body + {k}"
        lines.append(f"| {label} | " + " | ".join(f"{a:.4g} / {b:.4g}" for a, b in zip(m.rms_fit, m.rms_held)) + " |")
    lines += [
        "",
        "The intervals below are Jacobian-based 95 % intervals (white-noise assumption: on a real arm's",
        "log, whose residual is coloured by unmodelled dynamics, they are optimistic).",
        "",
        "## Parameters",
        "",
        "| model | parameter | value | 95 % interval |",
        "|---|---|---|---|",
    ]
    lines += [f"| {mo} | {n} | {v:.6g} | [{lo:.6g}, {hi:.6g}] |" for mo, n, v, lo, hi in _parameter_rows(result)]
    if result.consistent is not None:
        from .urdf_out import body_of

        fit_rms, held_rms = result.consistent_rms
        lines += [
            "",
            "## Physically consistent inertias (written to identified.urdf)",
            "",
            f"From the {result.best} model's base parameters by nlhinf.identify.inertia: "
            + (
                "the least change of the URDF's bodies with exactly those base parameters (every body of it is "
                "physical)."
                if result.consistent.method == "least change"
                else "a penalized fit toward the URDF over the log-Cholesky parametrization of each body's "
                "pseudo-inertia (the least change was not physical)."
            ),
            "Largest move of a base parameter: "
            f"{np.max(np.abs(result.consistent.deviation)):.3g} of its standard deviations.",
            "Residual rms with them (fit / held-out) [N m]: "
            + ", ".join(f"{a:.4g} / {b:.4g}" for a, b in zip(fit_rms, held_rms))
            + ".",
            "",
            "| body of joint | mass [kg] | centre of mass [m] | principal inertias at it [kg m²] |",
            "|---|---|---|---|",
        ]
        for j, joint in enumerate(joints):
            m, c, inertia = body_of(result.consistent.theta[10 * j : 10 * j + 10])
            ev = np.linalg.eigvalsh(inertia)
            lines.append(
                f"| {joint} | {m:.5g} | {', '.join(f'{x:.4g}' for x in c)} | {', '.join(f'{x:.4g}' for x in ev)} |"
            )
    lines += ["", "## Warnings", ""]
    lines += [f"- {w}" for w in result.warnings] or ["- none"]
    return "\n".join(lines) + "\n"


def plot(result, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    d = result.data
    n = result.arm.dof
    fig, axes = plt.subplots(n, 1, figsize=(9, 2.0 * n + 0.5), sharex=True, squeeze=False)
    best = result.models[result.best]
    rigid = result.models["rigid"]
    for j, ax in enumerate(axes[:, 0]):
        ax.plot(d.t, d.tau[:, j], lw=0.5, color="0.6", label="measured")
        ax.plot(d.t, rigid.predicted[:, j], lw=0.8, color="tab:orange", label="rigid body alone")
        ax.plot(d.t, best.predicted[:, j], lw=0.8, color="tab:blue", label=f"rigid body + {result.best}")
        ax.axvline(d.t[result.split], color="k", lw=0.8, ls="--")
        ax.set_ylabel(f"τ {result.arm.joint_names[j]} [N m]", fontsize=8)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[0, 0].set_title("measured vs predicted torque (dashed: start of the held-out part)", fontsize=9)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _vec(values) -> str:
    return "[" + ", ".join(repr(float(x)) for x in values) + "]"


def campaign_text(result) -> str:
    """A campaign file of the identified plant (the best dynamic model, LuGre or Dahl), its
    ``[uncertain]`` table the 95 % intervals of the friction parameters (and, for the 2-DOF arm
    with ``inertia``, of its coefficients). The controller is a placeholder PD + gravity at the
    log's mean position: replace ``[controller]``/``[design]`` with the design to prove."""
    from ..models.friction import DahlFriction, LuGreFriction
    from ..models.plant import Plant
    from ..study.urdf_scenario import robot_toml

    fitted = [k for k in CAMPAIGN_MODELS if k in result.models]
    if not fitted:
        raise ValueError("a campaign file needs a dynamic friction model (lugre or dahl) among the fitted ones")
    model = min(fitted, key=lambda k: float(np.sum(result.models[k].rms_held ** 2)))
    f = result.models[model].friction
    arm = result.arm
    uncertain = []
    if isinstance(arm, TwoLinkArm) and result.inertia:
        values, half = result.base_estimate(model)
        coeffs = {k: float(v) for k, v in zip(result.regressor.names, values)}
        arm = TwoLinkArm(**coeffs)
        for name, v, h in zip(result.regressor.names, values, half):
            uncertain.append(f'"arm.{name}" = {{ range = [{float(v - h)!r}, {float(v + h)!r}] }}')
    params = {name: f.values[:, p] for p, name in enumerate(f.names)}
    friction = (LuGreFriction if model == "lugre" else DahlFriction)(**{k: tuple(v) for k, v in params.items()})
    for p, name in enumerate(f.names):
        for j in range(arm.dof):
            lo, hi = float(f.low[j, p]), float(f.high[j, p])
            if name in ("fv", "sigma2"):
                lo = max(lo, 0.0)
            elif name == "fs":
                lo = max(lo, float(f.high[j, f.names.index("fc")]))  # FS ≥ FC over the whole box
                hi = max(hi, lo)
            elif name == "fc" and "fs" in f.names:
                hi = min(hi, float(f.low[j, f.names.index("fs")]))
                lo = min(lo, hi)
            else:
                lo = max(lo, 1e-9)
            uncertain.append(f'"friction.{name}[{j}]" = {{ range = [{lo!r}, {hi!r}] }}')
    plant = Plant(arm, friction)
    q_d = result.data.q.mean(axis=0)
    M = arm.mass(q_d)
    kp = np.diag(M) * (2 * np.pi * 2.0) ** 2
    kd = np.diag(M) * 2 * (2 * np.pi * 2.0)
    if isinstance(arm, TwoLinkArm):
        robot = ["[robot]"] + [f"{k} = {getattr(arm, k)!r}" for k in result.regressor.names]
    else:
        robot = robot_toml(plant)
    lines = [
        "# Written by nlhinf identify: the identified plant, its friction model's 95 % intervals in [uncertain].",
        "# The controller is a placeholder (PD + gravity at the log's mean position): put your design here.",
        "[campaign]",
        'name = "identified plant over its 95 % parameter intervals"',
        "runs = 200",
        "seed = 1",
        "",
        *robot,
        "",
        "[friction]",
        f'model = "{model}"',
        *[f"{k} = {_vec(v)}" for k, v in params.items()],
        "",
        "[controller]",
        'type = "pd_gravity"',
        f"kp = {_vec(kp)}",
        f"kd = {_vec(kd)}",
        "",
        "[target]",
        f"q_d = {_vec(q_d)}",
        "",
        "[initial]",
        f"q = {_vec(q_d)}",
        "",
        "[uncertain]",
        *uncertain,
        "",
        "[failure]",
        "final_error = 0.05",
    ]
    return "\n".join(lines) + "\n"


def write(result, folder) -> None:
    """Write every output into ``folder`` (a staging folder: see nlhinf._files.staged_output)."""
    from pathlib import Path

    folder = Path(folder)
    (folder / "report.md").write_text(report_text(result), encoding="utf-8")
    (folder / "parameters.json").write_text(
        json.dumps(summary(result), indent=2, allow_nan=False) + "\n", encoding="utf-8"
    )
    plot(result, folder / "torque.png")
    names = output_names(result)
    if "campaign.toml" in names:
        (folder / "campaign.toml").write_text(campaign_text(result), encoding="utf-8")
    if "identified.urdf" in names:
        from .urdf_out import identified_urdf

        (folder / "identified.urdf").write_text(identified_urdf(result), encoding="utf-8")
