"""The comparison's report (comparison.md) and figures (cases.png, monte_carlo.png).

The conclusions are computed from the numbers, never written in advance: each sentence states
who is best on a measure and, for the H∞ designs, where they lose and to whom.
"""

from __future__ import annotations

import math

import numpy as np

from ..analysis.metrics import tail_decay_rate
from .contenders import OURS, SAMPLED_MAX_DELAY, SAMPLED_T_MAX, hinf_keys, short_name

_REQ_TEXT = {
    "settling_time": "settling time",
    "overshoot": "overshoot",
    "peak_torque": "peak torque",
    "final_error": "final error",
    "stable": "stability",
    "build": "no design",
}


def _s(v, unit="s", digits=3) -> str:
    if v is None or not math.isfinite(v):
        return "not settled" if unit == "s" else "∞"
    return f"{v:.{digits}g}{(' ' + unit) if unit else ''}"


def _mrad(v) -> str:
    return "∞" if v is None or not math.isfinite(v) else f"{1e3 * v:.3g}"


def _label(result, key) -> str:
    return next(c.label for c in result.contenders if c.key == key)


def _best(values: dict, lower=True):
    finite = {k: v for k, v in values.items() if v is not None and math.isfinite(v)}
    if not finite:
        return None
    return (min if lower else max)(finite, key=lambda k: finite[k])


def conclusions(result) -> list[str]:
    """Plain sentences from the numbers: who is best on each measure, and where the tuned
    weighted H∞ design (ours) loses, to whom and by how much."""
    keys = [c.key for c in result.contenders]
    ours = OURS if OURS in keys else None
    measures = _measures(result, keys)
    best, wins, losses = _best_on_each(result, measures, keys, ours)
    out = [_spec_sentence(result), *best, *_cautions(result, measures)]
    baselines = [k for k in keys if k not in hinf_keys()]
    if ours is not None and baselines:
        out.append(_against_baselines(result, measures, baselines, ours))
    if ours is not None:
        label = _label(result, ours)
        out.append(
            f"Where {label} loses (another contender is better): " + ("; ".join(losses) if losses else "nowhere") + "."
        )
        out.append(f"Where {label} is best: " + ("; ".join(wins) if wins else "nowhere") + ".")
    return out


def _spec_sentence(result) -> str:
    """Who meets the spec, and who misses it on which binding requirement."""
    meets = [c.label for c in result.contenders if c.verdict.get("meets_spec")]
    misses = [
        f"{c.label} (binding: {_REQ_TEXT.get(c.verdict.get('binding'), c.verdict.get('binding'))})"
        for c in result.contenders
        if not c.verdict.get("meets_spec")
    ]
    return (
        "Meet the spec: "
        + (", ".join(meets) if meets else "none")
        + ". Miss it: "
        + (", ".join(misses) if misses else "none")
        + "."
    )


def _measures(result, keys: list) -> list[tuple[str, dict, bool, str]]:
    """The ranked measures: (name, contender key -> value, lower is better, unit)."""
    measures = []
    for case, rows in result.cases.items():
        measures.append((f"settling in {case}", {k: rows[k]["settling_time"] for k in keys}, True, "s"))
        measures.append((f"overshoot in {case}", {k: rows[k]["overshoot_pct"] for k in keys}, True, "%"))
        measures.append((f"final error to q_d − w0 in {case}", {k: rows[k]["final_error"] for k in keys}, True, "rad"))
        measures.append((f"IAE in {case}", {k: rows[k]["iae"] for k in keys}, True, "rad s"))
    mc = result.monte_carlo
    measures.append(("Monte Carlo bounded fraction", {k: mc[k]["bounded_fraction"] for k in keys}, False, ""))
    measures.append(("Monte Carlo at-rest fraction", {k: mc[k]["at_rest_fraction"] for k in keys}, False, ""))
    measures.append(("Monte Carlo median settling", {k: mc[k]["settling_median"] for k in keys}, True, "s"))
    measures.append(("Monte Carlo 95th-percentile settling", {k: mc[k]["settling_p95"] for k in keys}, True, "s"))
    measures.append(("Monte Carlo 95th-percentile overshoot", {k: mc[k]["overshoot_p95"] for k in keys}, True, "%"))
    measures.append(
        ("Monte Carlo 95th-percentile final error", {k: mc[k]["final_error_p95"] for k in keys}, True, "rad")
    )
    measures.append(("Monte Carlo worst IAE", {k: float(np.max(mc[k]["runs"]["iae"])) for k in keys}, True, "rad s"))
    measures.append(("worst L2 ratio from equilibrium", {k: result.l2[k]["worst"] for k in keys}, True, ""))
    measures.append(("rms torque from sensor noise", {k: result.noise[k] for k in keys}, True, "N m"))
    if result.sampled:
        sd = result.sampled  # a loop stable up to the search's end counts as stable there (ranked, not inf)
        measures.append(
            (
                "largest stable period with one extra sample of delay",
                {k: min(sd[k]["largest_stable_period_delayed"], SAMPLED_T_MAX) for k in keys},
                False,
                "ms",
            )
        )
        measures.append(("delay margin", {k: float(sd[k]["delay_margin"]) for k in keys}, False, "samples"))
    if result.cost:  # the run times are too load-dependent to rank (they stay in the table); design time is not
        measures.append(("design time", {k: result.cost[k]["design_seconds"] for k in keys}, True, "s"))
        measures.append(("controller states", {k: result.cost[k]["states"] for k in keys}, True, ""))
    return measures


def _best_on_each(result, measures: list, keys: list, ours) -> tuple[list, list, list]:
    """(one sentence a measure: who is best and the H∞ designs' values; the measures ours is best
    on; where ours loses, against whom and by how much)."""
    out: list[str] = []
    wins: list[str] = []
    losses: list[str] = []
    for name, values, lower, unit in measures:
        best = _best(values, lower)
        if best is None:
            out.append(f"{name}: no contender has a finite value.")
            continue
        tied = [k for k in keys if values.get(k) == values[best]]
        if len(tied) == len(keys):
            out.append(f"{name}: all contenders equal ({_fmt(values[best], unit)}).")
            continue
        who = ", ".join(_label(result, k) for k in tied)
        text = f"Best {name}: {who} ({_fmt(values[best], unit)})."
        others = [k for k in hinf_keys() if k in values and k not in tied]
        if others:
            text += " H∞ designs: " + "; ".join(f"{_label(result, k)} {_fmt(values[k], unit)}" for k in others) + "."
        out.append(text)
        if ours is None:
            continue
        if ours in tied:
            wins.append(name + (" (tied)" if len(tied) > 1 else ""))
        else:
            losses.append(
                f"{name}: {_fmt(values[ours], unit)} against {_fmt(values[best], unit)} "
                f"({_label(result, best)}){_ratio(values[ours], values[best], lower, unit)}"
            )
    return out, wins, losses


def _cautions(result, measures: list) -> list[str]:
    """Where the best on the L2 ratio or the noise torque is a contender that hardly acts (does not settle case 1)."""
    out = []
    case1 = result.cases.get("case 1", {})
    for name in ("worst L2 ratio from equilibrium", "rms torque from sensor noise"):
        values = next(v for n, v, _, _ in measures if n == name)
        best = _best(values)
        if best is not None and best in case1 and not math.isfinite(case1[best]["settling_time"]):
            out.append(
                f"Caution on {name}: {_label(result, best)} is best there because it hardly acts (peak abs(τ) "
                f"{case1[best]['peak_tau']:.3g} N m in case 1, mostly G(q_d)) — it does not settle case 1 at all."
            )
    return out


def _against_baselines(result, measures: list, baselines: list, ours: str) -> str:
    """Ours against the best tuned baseline on each measure: where better, where worse."""
    better, worse = [], []
    for name, values, lower, unit in measures:
        v = values.get(ours)
        finite = [values[k] for k in baselines if values.get(k) is not None and math.isfinite(values[k])]
        if v is None or not finite:
            continue
        best_b = min(finite) if lower else max(finite)
        if (v < best_b) if lower else (v > best_b):
            better.append(f"{name} ({_fmt(v, unit)} against {_fmt(best_b, unit)})")
        elif v != best_b:
            worse.append(f"{name} ({_fmt(v, unit)} against {_fmt(best_b, unit)})")
    return (
        f"Against the best tuned baseline on each measure, {_label(result, ours)} is better on: "
        + ("; ".join(better) if better else "nothing")
        + "; worse on: "
        + ("; ".join(worse) if worse else "nothing")
        + "."
    )


#: An angle below this is rounding, not an error: a ratio to it says nothing (the states are ~0.1 rad,
#: double precision resolves ~1e-17 rad, and no sensor resolves a nanoradian).
NUMERICAL_ZERO_RAD = 1e-9


def _ratio(ours, best, lower, unit="") -> str:
    if ours is None or best is None or not (math.isfinite(ours) and math.isfinite(best)) or ours == 0:
        return ""
    if unit == "rad" and abs(best) < NUMERICAL_ZERO_RAD:
        return ", which is at numerical zero (below 1 nrad): no meaningful ratio"
    if best == 0:
        return ""
    r = ours / best if lower else best / ours
    return f", {r:.3g}×"


def _fmt(v, unit) -> str:
    if unit == "ms" and v is not None and math.isfinite(v):  # a period [s]
        return f"{1e3 * v:.3g} ms"
    if v is None or not math.isfinite(v):
        return "∞ / not reached"
    if unit == "samples":
        return f"{v:.0f} samples"
    if unit == "rad":
        return f"{1e3 * v:.3g} mrad"
    if unit == "":
        return f"{v:.4g}"
    return f"{v:.3g} {unit}"


def markdown(result) -> str:
    """comparison.md."""
    lines = _intro_markdown(result) + _contenders_markdown(result)
    lines += ["", *targets_markdown(result)]
    lines += _cases_markdown(result) + _monte_carlo_markdown(result) + _l2_and_noise_markdown(result)
    lines += sampled_markdown(result)
    lines += implemented_markdown(result)
    lines += _cost_markdown(result)
    lines += ["", "## Conclusions", ""] + [f"- {t}" for t in conclusions(result)]
    lines += [
        "",
        "Figures: `cases.png` (trajectories overlaid per case), `monte_carlo.png` (distributions per "
        "controller). Numbers: `comparison.json`.",
        "",
    ]
    return "\n".join(lines)


def _intro_markdown(result) -> list[str]:
    """The title, the plant and where the tuned designs come from."""
    s = result.settings
    prov = result.provenance
    lines = ["# nlhinf compare — the H∞ designs against tuned baselines (issue #10)", ""]
    lines += [
        f"Plant: the paper's arm with Dahl friction, actuator limit {s['torque_limit']} N m; step q0 = {s['q0']} → "
        f"q_d = {s['q_d']} rad; plant step {s['dt']:g} s, controller every step. Metrics against the reachable "
        "target q_d − w0: with the constant sensor bias w0 no output feedback gets closer to q_d (the floor, "
        "0.1 rad in case 2). Settling: 2 % of the commanded step.",
        "",
    ]
    if prov.get("tuned", "").startswith("on the fly"):
        lines.append(
            f"Tuned designs: tuned on the fly (`nlhinf compare --retune`), budget {prov['budget']}, "
            f"seed {prov['seed']}."
        )
    else:
        lines.append(
            f"Tuned designs: read from `{prov['tuned']}`, produced by `{prov.get('produced_by')}` on "
            f"{prov.get('date_utc')} (budget {prov.get('budget')} closed-loop evaluations per family, seed "
            f"{prov.get('seed')}, same optimizer and spec for every family). Re-tune with `nlhinf tune --out FILE` "
            "and compare with `nlhinf compare --tuned FILE`, or `nlhinf compare --retune`."
        )
    return lines


def _contenders_markdown(result) -> list[str]:
    """The contenders' table: origin, parameters and their verdict on the tuning spec."""
    lines = ["", "## Contenders", "", "| contender | origin | parameters / gains | tuning spec |", "|---|---|---|---|"]
    for c in result.contenders:
        v = c.verdict
        spec_txt = (
            "meets it" if v.get("meets_spec") else "misses it"
        ) + f"; binding: {_REQ_TEXT.get(v.get('binding'), v.get('binding'))}"
        lines.append(f"| {c.label} | {c.origin} | {_gains(c.gains)} | {spec_txt} |")
    return lines


def _cases_markdown(result) -> list[str]:
    """One table per case."""
    s = result.settings
    lines = [
        "",
        f"## Cases ({s['horizon']:g} s; at rest: bounded and max abs(v) over the last 10 % at most "
        f"{s['rest_speed']:g} rad/s)",
        "",
    ]
    for case, rows in result.cases.items():
        lines += [
            f"### {case}",
            "",
            "| contender | settling | overshoot [%] | IAE [rad s] | final error to q_d − w0 [mrad] "
            "| final q − q_d [rad] (floor) | peak abs(τ) [N m] | at rest |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for c in result.contenders:
            r = rows[c.key]
            lines.append(
                f"| {c.label} | {_s(r['settling_time'])} | {_num(r['overshoot_pct'])} | {_num(r['iae'])} | "
                f"{_mrad(r['final_error'])} | {_floor_text(r)} | {_num(r['peak_tau'])} | "
                f"{'yes' if r['at_rest'] else ('no' if r['bounded'] else 'diverged')} |"
            )
        lines.append("")
    return lines


def _monte_carlo_markdown(result) -> list[str]:
    """The Monte Carlo's fractions and quantiles."""
    s = result.settings
    mc = result.monte_carlo
    lines = [
        f"## Monte Carlo: {s['mc']} plants, every coefficient ±{100 * s['mc_fraction']:g} %, case-1 step, "
        f"{s['mc_horizon']:g} s",
        "",
        f"(seeds {s['mc_seeds_used'][0]}…{s['mc_seeds_used'][1]}"
        + (f"; skipped, refused by the models: {s['mc_seeds_skipped']}" if s["mc_seeds_skipped"] else "")
        + ")",
        "",
        "Bounded: the run never left the state bound (it did not diverge). At rest: bounded and max abs(v) over "
        f"the last 10 % of the run at most {s['rest_speed']:g} rad/s (the spec's 'stable'). Settled: inside the 2 % "
        "band at the end.",
        "",
        "| contender | bounded | at rest | settled | settling median / p95 | overshoot median / p95 [%] | "
        "final error median / p95 [mrad] | max peak abs(τ) [N m] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in result.contenders:
        m = mc[c.key]
        lines.append(
            f"| {c.label} | {m['bounded_fraction']:.3f} | {m['at_rest_fraction']:.3f} | {m['settled_fraction']:.3f} | "
            f"{_s(m['settling_median'])} / {_s(m['settling_p95'])} | {_num(m['overshoot_median'])} / "
            f"{_num(m['overshoot_p95'])} | {_mrad(m['final_error_median'])} / {_mrad(m['final_error_p95'])} | "
            f"{_num(m['peak_tau_max'])} |"
        )
    return lines


def _l2_and_noise_markdown(result) -> list[str]:
    """The worst L2 ratio, the noise torque, and every L2 experiment."""
    s = result.settings
    lines = [
        "",
        "## L2 gain from equilibrium and sensor noise",
        "",
        f"Start at q = q_d with the controller at rest (ξ = 0; filter states at q_d); finite-energy disturbances of "
        f"amplitude {s['l2_amplitude']:g} over {s['l2_horizon']:g} s; ratio √(∫|z|²/∫|w|²) with the same "
        f"z = [u; ρ e], ρ = {s['rho']:g}, u = τ − G(q_d), for every controller (formulation §9). Sensor noise: "
        f"white, {s['noise_rms']:g} rad rms on y, {s['noise_horizon']:g} s from equilibrium on the nominal plant; "
        "rms of u (worst joint), as the spec's noise_torque. The actuator limit applies throughout.",
        "",
        "| contender | worst L2 ratio | worst experiment | rms u from sensor noise [N m] |",
        "|---|---|---|---|",
    ]
    for c in result.contenders:
        l2 = result.l2[c.key]
        lines.append(f"| {c.label} | {_num(l2['worst'])} | {l2['worst_experiment']} | {_num(result.noise[c.key])} |")
    experiments = list(result.l2[result.contenders[0].key]["experiments"])
    lines += [
        "",
        "Every L2 experiment (ratio √(∫|z|²/∫|w|²)):",
        "",
        "| experiment | " + " | ".join(short_name(c.key).replace("\n", " ") for c in result.contenders) + " |",
        "|---|" + "---|" * len(result.contenders),
    ]
    for e in experiments:
        lines.append(
            f"| {e} | " + " | ".join(_num(result.l2[c.key]["experiments"][e]) for c in result.contenders) + " |"
        )
    return lines


def _cost_markdown(result) -> list[str]:
    """The design and run times (machine- and load-dependent)."""
    s = result.settings
    if not result.cost:
        return []
    lines = [
        "",
        "## Computational cost",
        "",
        "Design: the wall time to build the controller from its parameters on the nominal plant (the H∞ "
        "designs solve a γ-iteration and two Riccati equations; the baselines compute gains). Run: the wall "
        f"time of one {s['horizon']:g} s case-1 closed loop in C++ at dt = {s['dt']:g} s (plant and "
        "controller, one thread, best of five); it is the same plant for everyone, so the differences are "
        "the controllers'. Machine- and load-dependent: compare the columns, not the absolute numbers.",
        "",
        f"| contender | controller states | design [s] | {s['horizon']:g} s run [ms] | per step [µs] |",
        "|---|---|---|---|---|",
    ]
    for c in result.contenders:
        k = result.cost[c.key]
        lines.append(
            f"| {c.label} | {k['states']} | {_num(k['design_seconds'])} | "
            f"{_num(1e3 * k['case_1_run_seconds'])} | {_num(k['microseconds_per_step'])} |"
        )
    return lines


def _period_text(v) -> str:
    """A largest stable period [s] as text (inf: stable up to the search's end)."""

    return f"≥ {1e3 * SAMPLED_T_MAX:g} ms" if v == math.inf else f"{1e3 * v:.3g} ms"


def _delay_text(d: int) -> str:
    """A delay margin [samples] as text (−1: unstable without delay; at the search's end: ≥)."""

    return "unstable" if d < 0 else (f"≥ {d}" if d >= SAMPLED_MAX_DELAY else str(d))


def sampled_markdown(result) -> list[str]:
    """The sampled-data margins section (formulation §11), from :attr:`ComparisonResult.sampled`."""
    if not result.sampled:
        return []
    T = next(iter(result.sampled.values()))["period"]
    period, delay = _period_text, _delay_text

    lines = [
        "",
        f"## Sampled-data margins at the design period T = {1e3 * T:g} ms (formulation §11)",
        "",
        "The loop as it runs, linearized at q_d: the nominal plant held by a zero-order hold and exactly "
        "discretized, the controller as its own one-step map (its integrator included), re-built for each period "
        "(a regulator built for its period at that period; one without a period stepped at it). Largest stable "
        "period: the loop is stable from small periods up to it, without and with one extra sample of delay. "
        "Delay margin: the extra samples of delay the loop at T tolerates. Peak gain (H∞ designs): the "
        "implemented loop's largest gain from the design's unit disturbances w to its weighted outputs z (the "
        "channels γ bounds), on the synthesis model; γ is the design's certificate for the continuous loop.",
        "",
        "| contender | spectral radius at T (one extra delay) | largest stable period | with one extra sample "
        "of delay | delay margin [samples] | peak gain on the weighted channels | γ | γ / peak gain |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c in result.contenders:
        m = result.sampled[c.key]
        peak, gamma = m["peak_gain"], m["gamma"]
        lines.append(
            f"| {c.label} | {m['spectral_radius']:.6f} ({m['spectral_radius_delayed']:.6f}) | "
            f"{period(m['largest_stable_period'])} | {period(m['largest_stable_period_delayed'])} | "
            f"{delay(m['delay_margin'])} | {_num(peak, 4) if peak is not None else '—'} | "
            f"{_num(gamma, 4) if gamma is not None else '—'} | "
            f"{_num(gamma / peak, 3) if gamma is not None and peak else '—'} |"
        )
    return lines


def sampled_text(result) -> list[str]:
    """The sampled-data margins as plain terminal lines (one per contender; see :func:`sampled_markdown`)."""
    if not result.sampled:
        return []
    T = next(iter(result.sampled.values()))["period"]
    width = max(len("sampled data"), *(len(c.label) for c in result.contenders)) + 1
    ms, delay = _period_text, _delay_text

    lines = [
        f"{'sampled data':<{width}}{'stable up to':>14}{'+1 delay':>12}{'delay margin':>14}{'peak gain':>11}"
        f"{'gamma':>11}   (at T = {1e3 * T:g} ms, formulation §11)"
    ]
    for c in result.contenders:
        m = result.sampled[c.key]
        peak = "-" if m["peak_gain"] is None else f"{m['peak_gain']:.4g}"
        gamma = "-" if m["gamma"] is None else f"{m['gamma']:.4g}"
        lines.append(
            f"{c.label:<{width}}{ms(m['largest_stable_period']):>14}{ms(m['largest_stable_period_delayed']):>12}"
            f"{delay(m['delay_margin']):>14}{peak:>11}{gamma:>11}"
        )
    return lines


def implemented_markdown(result) -> list[str]:
    """The "as implemented" section (issue #19): the realistic loop and the 20 N m actuator, and
    where the tuned weighted design loses there (to whom, by how much)."""
    rows = getattr(result, "implemented", None)
    if not rows:
        return []
    fx = result.settings.get("implemented", {})
    lines = [
        "",
        "## As implemented: delay, encoder, sensor noise; a 20 N m actuator",
        "",
        f"Case 1 (nominal plant, no disturbance) at dt = {fx.get('dt', 1e-3):g} s. **realistic**: "
        f"{fx.get('delay', 1)} sample of computation delay (the torque computed at a tick is applied from the next), "
        f"a {fx.get('counts_per_rev', 2**18)}-count/rev encoder (y = round(q·N/2π)·2π/N), "
        f"{fx.get('noise_rms', 1e-4):g} rad rms white sensor noise (seed {fx.get('seed', 0)}), the spec's actuator. "
        f"**20 N m actuator**: the true plant clips at {fx.get('low_actuator', 20.0):g} N m, the same designs "
        "(their own clip limits unchanged), ideal loop; then both. Torque rms: "
        + fx.get("torque_rms", "")
        + " (the chatter once settled).",
        "",
        "Settling here is the band's: the tail stays within the 2 % band. Under noise and quantization q never "
        "converges (it keeps moving by a few encoder counts), so the strict settling of the cases above would "
        'call every realistic run "not settled"; the residual column is that motion (half its peak-to-peak '
        "over the last 12.5 %; 0: q converges).",
        "",
        "| contender | " + " | ".join(f"{r}: settling / overshoot / τ rms / residual" for r in rows) + " |",
        "|---|" + "---|" * len(rows),
    ]
    for c in result.contenders:
        cells = []
        for r in rows.values():
            m = r.get(c.key)
            if m is None:
                cells.append("—")
            elif m["diverged"]:
                cells.append("diverged")
            else:
                cells.append(
                    f"{_s(m['settling_time'])} / {_num(m['overshoot_pct'])} % / {_num(m['torque_rms'])} N m / "
                    f"{_num(1e6 * m['residual'])} µrad"
                )
        lines.append(f"| {c.label} | " + " | ".join(cells) + " |")
    lines += ["", *[f"- {t}" for t in implemented_losses(result)]]
    return lines


def implemented_losses(result, key: str | None = None) -> list[str]:
    """Where contender ``key`` (default: ours, the tuned weighted design) loses in the "as
    implemented" rows: per row and measure, the contenders better than it and by how much."""
    key = OURS if key is None else key
    rows = getattr(result, "implemented", None) or {}
    out = []
    for row, by_key in rows.items():
        ours = by_key.get(key)
        if ours is None:
            continue
        for metric, what, unit in (
            ("settling_time", "settles faster", "s"),
            ("overshoot_pct", "overshoots less", "%"),
            ("torque_rms", "chatters less", "N m rms"),
        ):
            better = sorted(
                (m[metric], k) for k, m in by_key.items() if k != key and not m["diverged"] and m[metric] < ours[metric]
            )
            if not better:
                continue
            names = ", ".join(f"{_label(result, k)} ({_num(v)} {unit})" for v, k in better)
            out.append(f"{row}: {names} {what} than ours ({_num(ours[metric])} {unit}).")
    if not out and rows:
        out.append("No contender beats ours on settling, overshoot or torque chatter in these rows.")
    return out


def _target_value(t) -> str:
    v, unit = t["value"], t["unit"]
    if v is None or not math.isfinite(v):
        return "∞ / not reached"
    if unit == "rad":
        return f"{v:.3g} rad"
    if unit == "fraction":
        return f"{v:.3f}"
    return f"{v:.3g} {unit}"


def targets_markdown(result) -> list[str]:
    """The section stating, from the numbers, whether the tuned weighted H∞ design meets issue #10's targets."""
    if OURS not in {c.key for c in result.contenders}:
        return []
    targets = result.targets()
    label = _label(result, OURS)
    missed = [t for t in targets if not t["met"]]
    lines = [f"## Issue #10's targets: {label}", ""]
    if not missed:
        lines.append(f"**All {len(targets)} of issue #10's targets are met by {label}.**")
    else:
        lines.append(
            f"**{label} meets {len(targets) - len(missed)} of issue #10's {len(targets)} targets and misses "
            f"{len(missed)}:** " + "; ".join(_missed_text(t) for t in missed) + "."
        )
    lines += ["", "| target | limit | value | met |", "|---|---|---|---|"]
    for t in targets:
        limit = _target_value({"value": t["limit"], "unit": t["unit"]})
        lines.append(
            f"| {t['target']} | {'≤ ' if t['unit'] != 'fraction' else ''}{limit} | {_target_value(t)} | "
            f"{'yes' if t['met'] else '**no**'} |"
        )
    notes = [f"{t['target']}: {t['note']}" for t in targets if t["note"]]
    if notes:
        lines += [""] + [f"- {n}" for n in notes]
    why = _why_missed(result, missed)
    if why:
        lines += ["", "What the tuning spec asked for instead (every family was tuned to it, and only to it):", ""]
        lines += [f"- {w}" for w in why]
    return lines


def _missed_text(t) -> str:
    if t["unit"] == "fraction":
        return f"{t['target']} {t['value']:.3f} ({t['by']} runs not stable)"
    return (
        f"{t['target']} {_target_value(t)} against ≤ {_target_value({'value': t['limit'], 'unit': t['unit']})} "
        f"({t['by']:.3g}× the limit)"
    )


def _why_missed(result, missed) -> list[str]:
    """What the spec required where a target is missed (facts from the spec, not excuses)."""
    spec = result.settings.get("spec", {})
    req = spec.get("requirements", {})
    horizon = spec.get("simulation", {}).get("horizon")
    plants = spec.get("plants", {})
    out = []
    for t in missed:
        name = t["target"]
        if "final" in name:
            text = (
                f"{name}: the spec requires a final error ≤ {req.get('final_error', float('nan')):g} rad at "
                f"{horizon:g} s on every run, not {t['limit']:g} rad at 20 s; the tuner maximizes the smallest "
                "performance margin, so it had no reason to drive the error further down."
            )
            case = name.split(":")[0]
            run = result.trajectories.get(case, {}).get(OURS)
            rate = tail_decay_rate(run) if run is not None else None
            if rate is not None:
                text += (
                    f" Measured: the error decays like e^(−λt) with λ = {rate:.3g} 1/s from 5 s on (time constant "
                    f"{1 / rate:.3g} s) — a slow closed-loop mode."
                )
            out.append(text)
        elif "IAE" in name:
            out.append(
                f"{name}: the spec has no IAE requirement, and its plants are the nominal one and ±"
                f"{100 * plants.get('corners', 0):g} % corners, not ±{100 * result.settings['mc_fraction']:g} % "
                "random plants."
            )
        elif "stable" in name:
            out.append(
                f"{name}: the spec's plants are the nominal one and ±{100 * plants.get('corners', 0):g} % "
                f"corners; the Monte Carlo draws ±{100 * result.settings['mc_fraction']:g} %."
            )
        elif "settling" in name:
            out.append(f"{name}: the spec requires ≤ {req.get('settling_time', float('nan')):g} s.")
        elif "overshoot" in name:
            out.append(f"{name}: the spec requires ≤ {req.get('overshoot', float('nan')):g} %.")
    return out


def _floor_text(r) -> str:
    return ", ".join(f"{e:.4g}" for e in r["final_to_q_d"]) + " (" + ", ".join(f"{f:g}" for f in r["floor"]) + ")"


def _num(v, digits=3) -> str:
    return "∞" if v is None or not math.isfinite(v) else f"{v:.{digits}g}"


def _gains(g: dict) -> str:
    def f(v):
        if isinstance(v, list):
            return "(" + ", ".join(f"{x:.3g}" for x in v) + ")"
        if isinstance(v, float):
            return f"{v:.3g}"
        return str(v)

    return ", ".join(f"{k} = {f(v)}" for k, v in g.items())


# ------------------------------------------------------------------------------ figures


def cases_figure(result, t_max=None):
    """Trajectories overlaid per case: columns the cases; rows q1, q2 (with q_d − w0), τ1, τ2
    (the first t_max seconds when given)."""
    import matplotlib.pyplot as plt

    names = list(result.trajectories)
    fig, axes = plt.subplots(4, len(names), figsize=(5 * len(names), 10), sharex=True, squeeze=False)
    for j, case in enumerate(names):
        for k, c in enumerate(result.contenders):
            r = result.trajectories[case].get(c.key)
            if r is None:
                continue
            keep = slice(None) if t_max is None else r.t <= t_max
            for i in range(2):
                axes[i, j].plot(r.t[keep], r.q[keep, i], color=f"C{k}", lw=1.0, label=c.label)
                axes[2 + i, j].plot(r.t[keep], r.tau[keep, i], color=f"C{k}", lw=0.8, label=c.label)
        target = result.cases[case][result.contenders[0].key]
        for i in range(2):
            q_d = result.settings["q_d"][i]
            floor = target["floor"][i]
            axes[i, j].axhline(q_d, color="k", ls="--", lw=0.7)
            if floor:
                axes[i, j].axhline(q_d - floor, color="0.4", ls=":", lw=0.9)
            axes[i, j].set_ylabel(f"q{i + 1} [rad]")
            axes[2 + i, j].set_ylabel(f"τ{i + 1} [N m]")
        axes[0, j].set_title(
            case + (" (dashed q_d, dotted q_d − w0)" if any(target["floor"]) else " (dashed q_d)"), fontsize=10
        )
        axes[-1, j].set_xlabel("t [s]")
        for ax in axes[:, j]:
            ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.tight_layout()
    return fig


def monte_carlo_figure(result):
    """Distributions per controller over the Monte Carlo plants: settling, overshoot, final error, peak τ."""
    import matplotlib.pyplot as plt

    panels = (
        ("settling_time", "settling time [s] (not settled: at the top)", False),
        ("overshoot_pct", "overshoot [%]", False),
        ("final_error", "final error to q_d [rad] (below 1e-9 shown at 1e-9)", True),
        ("peak_tau", "peak abs(τ) [N m]", False),
    )
    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    labels = [short_name(c.key) for c in result.contenders]
    for ax, (key, title, log) in zip(axes.ravel(), panels):
        data = []
        for c in result.contenders:
            v = np.array(result.monte_carlo[c.key]["runs"][key], dtype=float)
            data.append(v)
        finite = np.concatenate([d[np.isfinite(d)] for d in data]) if data else np.array([1.0])
        top = float(np.max(finite)) * (3 if log else 1.1) if finite.size else 1.0
        shown = [np.where(np.isfinite(d), d, top) for d in data]
        if log:
            shown = [np.maximum(d, 1e-9) for d in shown]
        ax.boxplot(shown, showfliers=True)
        ax.set_xticks(range(1, len(labels) + 1), labels, fontsize=8)
        if log:
            ax.set_yscale("log")
        ax.set_title(title, fontsize=10)
        ax.grid(True, alpha=0.3)
        for i, d in enumerate(data):
            bad = int(np.sum(~np.isfinite(d)))
            if bad:
                ax.annotate(f"{bad} ∞", (i + 1, top), ha="center", va="bottom", fontsize=7, color="C3")
    mc = result.settings
    fig.suptitle(
        f"Monte Carlo: {mc['mc']} plants, every coefficient ±{100 * mc['mc_fraction']:g} %, "
        f"case-1 step, {mc['mc_horizon']:g} s",
        fontsize=11,
    )
    fig.tight_layout()
    return fig
