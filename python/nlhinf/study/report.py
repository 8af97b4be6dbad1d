"""The study's report in Markdown: what reproduces and what does not, in plain words."""

from __future__ import annotations

import numpy as np


def _mat(M) -> str:
    return "\n".join("    " + " ".join(f"{v:9.4g}" for v in row) for row in np.asarray(M))


def _eigs(values) -> str:
    return ", ".join(f"{v.real:.4g}{v.imag:+.4g}j" if abs(v.imag) > 1e-12 else f"{v.real:.4g}" for v in values)


def _regulation_sentence(study) -> str:
    parts = []
    for c in study.cases:
        sm = c.summary
        settled = [t for t in sm["settling_time_2pct"] if t is not None]
        state = (
            "settles (2 % band) by " + f"{max(settled):.1f} s"
            if len(settled) == len(sm["settling_time_2pct"])
            else "has not settled within " + f"{c.scenario.horizon:g} s"
        )
        parts.append(
            f"{c.scenario.name} {state}, ending with max abs(q − q_d) = {sm['max_abs_final_error']:.3g} rad "
            f"and Fd = ({sm['final_Fd'][0]:.3g}, {sm['final_Fd'][1]:.3g}) N m"
        )
    peak_u = max(max(c.summary["peak_abs_u"]) for c in study.cases)
    return (
        "; ".join(parts) + f". At γ = {study.design.gamma:g} the controller is nearly passive (peak abs(u) = "
        f"{peak_u:.3g} N m on top of G(q_d)), so convergence is slow and lightly damped; when the joints stop "
        "the Dahl state freezes, and a constant w2 keeps driving Fd, so in case 2 the position drifts over long "
        "horizons (formulation §8). Nothing was tuned to look like the paper's Figure 1."
    )


def report_markdown(study) -> str:
    """The report of a :class:`~nlhinf.study.paper.StudyResult` (written as report.md)."""
    lines = ["# nlhinf — the paper's study, reproduced honestly", ""]
    for section in (_synthesis_section, _simulations_section, _l2_section, _paper_values_section, _verdict_section):
        lines += section(study)
    return "\n".join(lines)


def _synthesis_section(study) -> list[str]:
    """γ*, the design's P and Z, its eigenvalues and γ*(v̄)."""
    d, s = study.design, study.search
    lines = [
        "## Synthesis",
        "",
        f"- ρ = {d.rho:g}, ε = {d.eps:g}, v̄ = {d.v_bar} rad/s (synthesis leak Λ = σ1 v̄ FC⁻¹, formulation §5), "
        f"q_d = {list(d.q_d)} rad.",
        f"- γ* = **{s.gamma_star:.6g}** (bisection bracket [{s.gamma_lower:.6g}, {s.gamma_star:.6g}], "
        f"{s.iterations} steps; below γ* condition {s.failed_condition} fails). The paper prints γ* ≃ 100.",
        f"- Design at γ = {d.gamma:g}: residual of (13) {d.residual_P:.2e}, of (14) {d.residual_Z:.2e} "
        "(relative to ‖Q‖).",
        "",
        "P_ε (state order e1, e2, v1, v2, F1, F2):",
        "",
        "```",
        _mat(d.P),
        "```",
        "",
        "Z_ε:",
        "",
        "```",
        _mat(d.Z),
        "```",
        "",
        f"Closed-loop eigenvalues, synthesis model (leaky Dahl): {_eigs(d.closed_loop_eigenvalues)}",
        "",
        f"Closed-loop eigenvalues, true plant's linearization (no leak): {_eigs(d.closed_loop_eigenvalues_literal)}",
        "",
        "γ* depends on the leak v̄ that makes the problem well posed (v̄ = 0 is the literal paper: infeasible):",
        "",
        "| v̄ [rad/s] | γ* |",
        "|---|---|",
    ]
    for leak in study.leak_sensitivity:
        g = leak["gamma_star"]
        lines.append(f"| {leak['v_bar']:g} | " + ("∞ (infeasible, formulation §4)" if g is None else f"{g:.5g}") + " |")
    return lines


def _simulations_section(study) -> list[str]:
    """The paper's cases: one column a case, one row a measure, and Figure 1."""
    lines: list[str] = []
    lines += [
        "",
        f"## Simulations (C++ core, RK4, dt = {study.cases[0].scenario.dt:g} s, zero-order-held control)",
        "",
        "| | " + " | ".join(c.scenario.name for c in study.cases) + " |",
        "|---|" + "---|" * len(study.cases),
    ]

    def row(label, fn):
        lines.append(f"| {label} | " + " | ".join(fn(c.summary, c) for c in study.cases) + " |")

    vec = lambda v: "(" + ", ".join(f"{x:.4g}" for x in v) + ")"  # noqa: E731
    row("disturbance w (each component)", lambda sm, c: f"{c.scenario.disturbance[0]:g}")
    row("plant parameters", lambda sm, c: "nominal" if c.scenario.variation == "none" else c.scenario.variation)
    row("final error q − q_d [rad]", lambda sm, c: vec(sm["final_error"]))
    row("settling time (2 % band)", lambda sm, c: ", ".join(sm["settling_text"]))
    row("overshoot [%]", lambda sm, c: vec(sm["overshoot_pct"]))
    row("peak abs(u) [N m]", lambda sm, c: vec(sm["peak_abs_u"]))
    row("peak abs(τ) [N m]", lambda sm, c: vec(sm["peak_abs_tau"]))
    row("final Fd [N m]", lambda sm, c: vec(sm["final_Fd"]))
    row("final F̂ [N m]", lambda sm, c: vec(sm["final_F_hat"]))
    row(
        "√(∫abs(z)²/∫abs(w)²)", lambda sm, c: "— (w = 0)" if sm["energy_ratio"] is None else f"{sm['energy_ratio']:.4g}"
    )
    lines += [
        "",
        "The energy ratio of these runs starts from q(0) = 0, not from the equilibrium q = q_d: it includes "
        "the initial-condition response and is **not** the L2 gain of (3).",
        "",
        "![Figure 1](figure1.png)",
        "",
    ]
    return lines


def _l2_section(study) -> list[str]:
    """The L2 gain from the equilibrium (formulation §9): linear norms and the nonlinear runs."""
    d, l2 = study.design, study.l2
    lines: list[str] = []
    lines += [
        "## L2 gain from the equilibrium (formulation §9)",
        "",
        f"- H∞ norm of the linearized closed loop w → z, synthesis model: {l2['hinf_norm_synthesis_model']:.4g} "
        f"(at ω = {l2['hinf_norm_synthesis_model_frequency']:.3g} rad/s) < γ = {d.gamma:g}.",
        f"- True linearization (no leak), from (w0, w1): {l2['hinf_norm_true_linearization_w0_w1']:.4g} "
        f"(at ω = {l2['hinf_norm_true_linearization_w0_w1_frequency']:.3g} rad/s); from w2: "
        f"{l2['hinf_norm_true_linearization_w2']}.",
        f"- Nonlinear C++ loop from x = 0, ξ = 0, amplitude {l2['amplitude']:g}:",
        "",
        "| disturbance | horizon [s] | √(∫abs(z)²/∫abs(w)²) |",
        "|---|---|---|",
    ]
    for e in l2["experiments"]:
        lines.append(f"| {e['name']} | {e['horizon']:g} | {e['ratio']:.4g} |")
    lines += [
        "",
        f"Worst ratio {l2['worst_ratio']:.4g} ({l2['worst_experiment']}) against γ = {d.gamma:g}. "
        "The ratio for a w2 pulse grows with the horizon "
        + ", ".join(f"{v:.3g} at {k}" for k, v in l2["w2_pulse_ratio_by_horizon"].items())
        + ": a finite-energy w2 leaves the Dahl state shifted at rest, so z does not return to 0 "
        "(the conserved quantity F − σ1 e of formulation §4). The bound γ holds over these runs with a wide "
        "margin, but it cannot hold for all T for w2 on the true plant: the guarantee is the synthesis model's.",
        "",
    ]
    return lines


def _paper_values_section(study) -> list[str]:
    """Our numbers next to the paper's printed ones."""
    d, p = study.design, study.paper
    lines: list[str] = []
    lines += [
        "## Against the paper's printed values",
        "",
        f"- γ*: printed ≃ {p['printed_gamma_star']:g}; ours {p['ours_gamma_star']:.5g} (with v̄ = {d.v_bar}).",
        f"- Smallest eigenvalue: printed P_ε {p['printed_min_eig_P']:.3g}, Z_ε {p['printed_min_eig_Z']:.3g}; "
        f"ours P_ε {p['ours_min_eig_P']:.4g}, Z_ε {p['ours_min_eig_Z']:.4g}.",
        "- Residuals of the printed matrices in (13)/(14) (ours: "
        f"{p['ours_residual_13']:.1e} / {p['ours_residual_14']:.1e}):",
        "",
        "| state order | sign of e | residual (13) | residual (14) |",
        "|---|---|---|---|",
    ]
    for r in p["residuals"]:
        lines.append(f"| {r['order']} | {r['sign']} | {r['residual_13']:.3g} | {r['residual_14']:.3g} |")
    return lines


def _verdict_section(study) -> list[str]:
    """What reproduces and what does not."""
    d, s, p = study.design, study.search, study.paper
    lines: list[str] = []
    lines += [
        "",
        "## What reproduces and what does not",
        "",
        "- **Does not reproduce: the printed P_ε and Z_ε.** In no plausible state order or sign convention do "
        f"they solve (13)/(14): the smallest residual is {p['min_residual_13']:.2g} for (13) and "
        f"{p['min_residual_14']:.2g} for (14), against ~1e-15 for ours. With ε = 0.8 a solution of (13) needs "
        "enough definiteness that the printed smallest eigenvalue (≈ 9e-4) rules it out, and the printed "
        "block pattern (zeros coupling positions and velocities of different joints) is incompatible with a "
        "measured position (formulation §6).",
        "- **Does not reproduce as stated: the synthesis itself.** The literal linearization has n "
        "uncontrollable modes at s = 0 (F − σ1(q − q_d) is conserved whatever u does), so (13) has no "
        "stabilizing solution for any γ and γ* = ∞ (formulation §4). We synthesize on the describing-function "
        f"model with leak v̄ = {d.v_bar} rad/s (§5); γ* then depends on v̄ (table above).",
        f"- **Comparable: γ* ≈ {s.gamma_star:.3g}** with the default v̄, the same order as the paper's ≃ 100; "
        "this is a consequence of our choice of v̄, not a confirmation.",
        "- **The regulation, qualitatively.** " + _regulation_sentence(study),
        "",
    ]
    return lines
