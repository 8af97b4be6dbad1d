"""Campaign declarations, sampling, disturbances, metrics and statistics — without a cluster.

Expected values come from hand derivations (boxes, closed forms of the Clopper–Pearson ends),
other libraries (scipy.stats distributions and binomial tails, numpy's FFT) or independent
computations from a full trajectory of nlhinf.simulate; tolerances are stated where used.
"""

from __future__ import annotations

import io
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import nlhinf
from conftest import HANG_GUARD
from nlhinf.study.campaign import (
    CampaignError,
    ConstantDisturbance,
    NoiseDisturbance,
    SinusoidDisturbance,
    StepDisturbance,
    Uncertain,
    campaign_from_dict,
    load_campaign,
    run_campaign,
)
from nlhinf.study.campaign.engine import evaluate, monte_carlo_chunk, run_inputs, run_values
from nlhinf.study.campaign.progress import CampaignProgress
from nlhinf.study.campaign.store import CampaignStore
from nlhinf.study.campaign.summary import build_summary, clopper_pearson, metric_stats
from nlhinf.study.campaign.uncertainty import Knob, run_seed

# ------------------------------------------------------------------------------------------ boxes


def _knobs(tables: dict) -> dict:
    plan = campaign_from_dict({"simulation": {"horizon": 1.0}, **tables}).plan()
    return {k.name: k for k in plan.knobs}


def test_percent_pattern_and_more_specific_names():
    knobs = _knobs(
        {
            "uncertain": {
                "*": "±5%",
                "friction.fc": {"pct": 10},
                "friction.fc[1]": {"range": [0.8, 1.2]},
                "arm": {"g1": "+-1%"},  # a dotted TOML key: arm.g1 = "+-1%"
            }
        }
    )
    nominal = nlhinf.Plant().coefficients()
    assert set(knobs) == set(nominal)  # "*" is every coefficient, no initial condition
    assert knobs["arm.m11"].lo == pytest.approx(8.77 * 0.95, rel=1e-15)
    assert knobs["arm.m11"].hi == pytest.approx(8.77 * 1.05, rel=1e-15)
    assert (knobs["arm.g1"].lo, knobs["arm.g1"].hi) == pytest.approx((74.48 * 0.99, 74.48 * 1.01), rel=1e-15)
    assert (knobs["friction.fc[0]"].lo, knobs["friction.fc[0]"].hi) == pytest.approx((4.5, 5.5), rel=1e-15)
    assert (knobs["friction.fc[1]"].lo, knobs["friction.fc[1]"].hi) == (0.8, 1.2)
    assert knobs["friction.fv[1]"].nominal == 1.2


def test_normal_without_box_is_truncated_at_three_sigma_and_initial_conditions():
    knobs = _knobs(
        {
            "initial": {"q": [0.05, 0.0]},
            "uncertain": {"arm.b": {"dist": "normal", "sigma_pct": 2}, "initial.q": {"range": [-0.1, 0.1]}},
        }
    )
    b = knobs["arm.b"]
    assert b.dist == "normal" and b.sigma == pytest.approx(0.0102, rel=1e-14)
    assert (b.lo, b.hi) == pytest.approx((0.51 - 3 * 0.0102, 0.51 + 3 * 0.0102), rel=1e-14)
    assert knobs["initial.q[0]"].nominal == 0.05 and (knobs["initial.q[1]"].lo, knobs["initial.q[1]"].hi) == (-0.1, 0.1)


def test_uncertain_python_constructors_match_the_toml_forms():
    for decl, table in (
        (Uncertain.percent(5), "±5%"),
        (Uncertain.between(0.1, 0.2), {"range": [0.1, 0.2]}),
        (Uncertain.normal(sigma=0.01, pct=3), {"dist": "normal", "sigma": 0.01, "pct": 3}),
    ):
        a = nlhinf.Campaign(parameters={"arm.g2": decl}).plan().knobs[0]
        b = _knobs({"uncertain": {"arm.g2": table}})["arm.g2"]
        assert a == b


# ---------------------------------------------------------------------------------------- sampling


def test_truncated_normal_samples_follow_scipy_truncnorm():
    knob = Knob("x", 1.0, 0.9, 1.3, dist="normal", mean=1.0, sigma=0.1)
    u = np.random.default_rng(5).random(4000)
    x = np.array([knob.value(float(v)) for v in u])
    a, b = (0.9 - 1.0) / 0.1, (1.3 - 1.0) / 0.1
    # the inverse CDF maps exact quantiles: compare with scipy's CDF at the sampled points (1e-12)
    np.testing.assert_allclose(stats.truncnorm.cdf(x, a, b, loc=1.0, scale=0.1), u, atol=1e-12)
    assert stats.kstest(x, stats.truncnorm(a, b, loc=1.0, scale=0.1).cdf).pvalue > 1e-3


def test_truncated_normal_far_in_the_upper_tail_stays_accurate():
    knob = Knob("x", 0.0, 8.0, 9.0, dist="normal", mean=0.0, sigma=1.0)  # Φ(8) = 1 - 6e-16
    x = np.array([knob.value(u) for u in (0.0, 0.25, 0.5, 0.999)])
    np.testing.assert_allclose(stats.truncnorm.cdf(x, 8.0, 9.0), [0.0, 0.25, 0.5, 0.999], atol=1e-9)


def test_loguniform_frequency_and_uniform_boxes():
    plan = nlhinf.Campaign(
        parameters={"arm.m11": Uncertain.percent(5)},
        disturbances=(SinusoidDisturbance(channel="w1", amplitude=(0.0, 1.0), frequency=(0.1, 10.0), joints=(0,)),),
        scenario=nlhinf.Scenario(horizon=1.0),
    ).plan()
    values = [run_values(plan, run_seed(3, i))[0] for i in range(3000)]
    f = np.array([v["disturbances.sinusoid0.frequency[0]"] for v in values])
    m = np.array([v["arm.m11"] for v in values])
    assert np.all((f >= 0.1) & (f <= 10.0)) and np.all((m >= 8.77 * 0.95) & (m <= 8.77 * 1.05))
    # log10 f is uniform on [-1, 1]
    assert stats.kstest(np.log10(f), stats.uniform(-1, 2).cdf).pvalue > 1e-3
    assert stats.kstest(m, stats.uniform(8.77 * 0.95, 8.77 * 0.1).cdf).pvalue > 1e-3


def test_run_seeds_are_distinct_and_a_run_depends_only_on_campaign_seed_and_index():
    seeds = {run_seed(11, i) for i in range(10000)}
    assert len(seeds) == 10000 and all(0 <= s < 2**63 for s in seeds)
    assert run_seed(11, 5) != run_seed(12, 5)
    plan = nlhinf.Campaign(runs=20, seed=11, parameters={"*": Uncertain.percent(5)}).plan()
    a = monte_carlo_chunk(plan, 0, 20)["columns"]
    b = monte_carlo_chunk(plan, 7, 9)["columns"]
    for name in plan.knob_names:
        assert np.array_equal(a[name][7:9], b[name])


# ------------------------------------------------------------------------------------- disturbances


def _disturbance_of(entry, horizon=2.0, dt=1e-3, seed=4):
    plan = nlhinf.Campaign(disturbances=(entry,), scenario=nlhinf.Scenario(horizon=horizon, dt=dt)).plan()
    values, rng = run_values(plan, seed)
    *_, w = run_inputs(plan, values, rng)
    return plan, values, w


def test_sinusoid_and_step_tables_are_the_formulas():
    _, v, w = _disturbance_of(SinusoidDisturbance(channel="w2", amplitude=(0.1, 0.3), frequency=(0.5, 5.0)))
    t = np.arange(2000) * 1e-3
    for j in range(2):
        a, f, phi = (v[f"disturbances.sinusoid0.{k}[{j}]"] for k in ("amplitude", "frequency", "phase"))
        np.testing.assert_allclose(w[:, 4 + j], a * np.sin(2 * np.pi * f * t + phi), rtol=0, atol=1e-15)
    assert not np.any(w[:, :4])
    _, v, w = _disturbance_of(StepDisturbance(channel="w1", amplitude=(-1.0, 1.0), at=(0.5, 1.5), joints=(1,)))
    t0, a = v["disturbances.step0.at[1]"], v["disturbances.step0.amplitude[1]"]
    assert np.all(w[t < t0, 3] == 0) and np.all(w[t >= t0, 3] == a) and not np.any(w[:, [0, 1, 2, 4, 5]])


def test_band_limited_noise_has_its_rms_and_no_energy_outside_the_band():
    plan, v, w = _disturbance_of(NoiseDisturbance(channel="w0", amplitude=(0.01, 0.02), band=(5.0, 20.0)), horizon=4.0)
    for j in range(2):
        x = w[:, j]
        assert math.sqrt(np.mean(x * x)) == pytest.approx(v[f"disturbances.noise0.amplitude[{j}]"], rel=1e-12)
        spectrum = np.abs(np.fft.rfft(x)) ** 2
        freqs = np.fft.rfftfreq(x.size, 1e-3)
        outside = (freqs < 5.0) | (freqs > 20.0)
        assert spectrum[outside].sum() <= 1e-20 * spectrum.sum()
    assert not np.allclose(w[:, 0], w[:, 1])  # independent realizations per joint


def test_constant_disturbances_stay_one_vector():
    _, v, w = _disturbance_of(ConstantDisturbance(channel="w1", amplitude=(0.1, 0.1)))
    assert w.shape == (6,) and np.array_equal(w, [0, 0, 0.1, 0.1, 0, 0])


# --------------------------------------------------------------------------------------- metrics


def test_run_metrics_agree_with_a_full_trajectory_of_simulate():
    campaign = nlhinf.Campaign(
        runs=3,
        seed=2,
        parameters={"*": Uncertain.percent(5), "initial.q": Uncertain.between(-0.05, 0.05)},
        disturbances=(ConstantDisturbance(channel="w1", amplitude=(0.0, 0.2)),),
        scenario=nlhinf.Scenario(horizon=3.0),
    )
    plan = campaign.plan()
    cols = monte_carlo_chunk(plan, 0, 3)["columns"]
    reg = nlhinf.HinfRegulator(nlhinf.Problem.paper().synthesize(350.0))
    dt = 1e-3
    for i in range(3):
        coeffs = {k: cols[k][i] for k in nlhinf.Plant().coefficients()}
        arm = nlhinf.TwoLinkArm(**{k[4:]: v for k, v in coeffs.items() if k.startswith("arm.")})
        fr = {n: tuple(coeffs[f"friction.{n}[{j}]"] for j in range(2)) for n in ("fv", "sigma1", "fc")}
        plant = nlhinf.Plant(arm, nlhinf.DahlFriction(**fr))
        q0 = np.array([cols["initial.q[0]"][i], cols["initial.q[1]"][i]])
        w = np.array(
            [0, 0, cols["disturbances.constant0.amplitude[0]"][i], cols["disturbances.constant0.amplitude[1]"][i], 0, 0]
        )
        r = nlhinf.simulate(plant, reg, horizon=3.0, dt=dt, q0=q0, disturbance=w)
        e = r.q - r.q_d
        iae = sum(sum(abs(e[k, j]) for k in range(len(e) - 1)) * dt for j in range(2))
        assert cols["iae"][i] == pytest.approx(iae, rel=1e-12)
        # e from the stored deviation state vs q - q_d here: equal to a rounding (1e-15 relative)
        assert cols["final_error"][i] == pytest.approx(max(abs(e[-1, 0]), abs(e[-1, 1])), rel=1e-15)
        assert cols["peak_tau"][i] == np.max(np.abs(r.tau))
        step = r.q_d - q0
        for j in range(2):
            tol = 0.02 * abs(step[j])
            out = np.flatnonzero(np.abs(e[:, j]) > tol)
            expect = math.inf if out.size and out[-1] == len(e) - 1 else (0.0 if out.size == 0 else r.t[out[-1] + 1])
            assert cols[f"settling_time[{j}]"][i] == pytest.approx(expect, rel=1e-12)
            past = np.max((r.q[:, j] - r.q_d[j]) * np.sign(step[j]))
            assert cols[f"overshoot_pct[{j}]"][i] == pytest.approx(max(0.0, past) / abs(step[j]) * 100, rel=1e-12)
        z2 = np.sum(r.u[:-1] ** 2) + 1.45**2 * np.sum(e[:-1] ** 2)
        assert cols["energy_ratio"][i] == pytest.approx(math.sqrt(z2 / (np.sum(w**2) * (len(e) - 1))), rel=1e-12)
        assert not cols["diverged"][i] and cols["reason"][i] == ""


def test_diverged_and_refused_samples_are_recorded_not_raised():
    # a strong torque disturbance and a small state bound make some runs leave it
    plan = nlhinf.Campaign(
        runs=40,
        seed=1,
        parameters={"arm.m22": Uncertain.between(0.17, 0.62), "arm.m12": Uncertain.between(0.76, 1.2)},
        disturbances=(ConstantDisturbance(channel="w1", amplitude=(0.0, 60.0), joints=(0,)),),
        scenario=nlhinf.Scenario(horizon=2.0, state_bound=1.0),
    ).plan()
    cols = monte_carlo_chunk(plan, 0, 40)["columns"]
    # M(q) is positive definite for all q iff det M > 0 at cos q2 = ±1 (m22 > 0 here)
    m11, b = 8.77, 0.51
    det = [
        min((m11 + 2 * b * c) * m22 - (m12 + b * c) ** 2 for c in (-1, 1))
        for m22, m12 in zip(cols["arm.m22"], cols["arm.m12"])
    ]
    assert np.array_equal(cols["invalid"], np.array(det) <= 0) and cols["invalid"].any()
    div = cols["diverged"]
    assert div.any() and (~div & ~cols["invalid"]).any()
    for i in np.flatnonzero(div | cols["invalid"]):
        assert all(math.isnan(cols[m][i]) for m in plan.metric_names)
        assert cols["reason"][i]
    for i in np.flatnonzero(div):
        assert "state bound" in cols["reason"][i] and 0 < cols["diverged_at"][i] <= 2.0 and cols["failed"][i]
        assert not cols["reason"][i].startswith("run ")  # no chunk-local index in the stored reason
    for i in np.flatnonzero(cols["invalid"]):
        assert "refused" in cols["reason"][i] and not cols["failed"][i]


def test_evaluating_given_values_reproduces_drawn_runs():
    plan = nlhinf.Campaign(
        runs=4,
        parameters={"*": Uncertain.percent(5)},
        disturbances=(NoiseDisturbance(channel="w0", amplitude=(0, 1e-3), band=(1.0, 50.0)),),
        scenario=nlhinf.Scenario(horizon=1.0),
    ).plan()
    a = monte_carlo_chunk(plan, 0, 4)["columns"]
    given = np.column_stack([a[k] for k in plan.knob_names])
    b = evaluate(plan, a["run"], a["seed"], given)["columns"]
    for m in plan.metric_names:
        assert np.array_equal(a[m], b[m], equal_nan=True)


# ------------------------------------------------------------------------------------ statistics


@pytest.mark.parametrize("n", [1, 7, 1000])
def test_clopper_pearson_at_zero_and_all_failures_is_the_closed_form(n):
    # k = 0: P(X = 0 | p) = (1 - p)^n = α/2 at the upper end; k = n: p^n = α/2 at the lower end
    lo, hi = clopper_pearson(0, n)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / n), rel=1e-12)
    lo, hi = clopper_pearson(n, n)
    assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / n), rel=1e-12)


@pytest.mark.parametrize("k,n", [(1, 10), (3, 40), (17, 10000)])
def test_clopper_pearson_ends_are_where_the_binomial_tails_are_alpha_over_two(k, n):
    lo, hi = clopper_pearson(k, n)
    assert stats.binom.sf(k - 1, n, lo) == pytest.approx(0.025, rel=1e-9)  # P(X >= k | lo)
    assert stats.binom.cdf(k, n, hi) == pytest.approx(0.025, rel=1e-9)  # P(X <= k | hi)
    assert lo < k / n < hi


def test_metric_quantiles_are_order_statistics_with_inf_and_nan():
    values = np.array([3.0, 1.0, math.inf, 2.0, math.nan, 5.0, 4.0, 6.0, 7.0, 8.0, 9.0])
    s = metric_stats(values)
    finite_sorted = sorted(v for v in values if not math.isnan(v))  # 1..9 and inf: 10 values
    assert s["count"] == 10 and s["nan"] == 1 and s["inf"] == 1
    # inverted CDF: the smallest x with F(x) >= q, i.e. sorted[ceil(q n) - 1]
    for q in (0.05, 0.5, 0.95, 0.99):
        assert s[f"q{q:g}"] == finite_sorted[math.ceil(q * 10) - 1]
    assert s["min"] == 1.0 and s["max"] == math.inf and s["mean"] == math.inf


def test_progress_line_on_a_terminal_and_silent_when_piped():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    now = [0.0]
    tty = Tty()
    p = CampaignProgress(1000, done=100, stream=tty, interval=0.0, clock=lambda: now[0])
    now[0] = 2.0
    p.update(200)
    assert "300/1000 runs (30.0 %), 100 runs/s, ETA 7 s" in tty.getvalue()
    piped = io.StringIO()
    q = CampaignProgress(10, stream=piped, clock=lambda: now[0])
    q.update(5)
    q.close()
    assert piped.getvalue() == ""


# ---------------------------------------------------------------------------------- bad files

BAD = [
    ("[campaign]\nruns = 0\n", "[campaign] runs"),
    ("[campaign]\nrun = 3\n", "[campaign] run: unknown key"),
    ('[uncertain]\n"arm.m13" = "±5%"\n', "[uncertain] arm.m13: unknown name"),
    ('[uncertain]\n"arm.m11" = "5%"\n', "[uncertain] arm.m11"),
    ('[uncertain]\n"arm.m11" = { pct = -1 }\n', "[uncertain] arm.m11: pct must be >= 0"),
    ('[uncertain]\n"arm.m11" = { range = [2, 1] }\n', "[uncertain] arm.m11: range must have lo <= hi"),
    ('[uncertain]\n"arm.m11" = { dist = "normal" }\n', "needs one of sigma or sigma_pct"),
    ('[uncertain]\n"arm.m11" = { dist = "cauchy", pct = 1 }\n', "dist must be one of"),
    ('[uncertain]\n"friction.fc[0]" = { range = [-1, 5] }\n', "[uncertain] friction.fc[0]: the value -1.0 is refused"),
    ('[uncertain]\n"arm.m11" = { pct = 5, sgma = 1 }\n', "[uncertain] arm.m11 sgma: unknown key"),
    ('[[disturbances]]\nkind = "sine"\namplitude = 1\n', "[[disturbances]] entry 1: kind"),
    ('[[disturbances]]\nkind = "sinusoid"\namplitude = [0, 1]\n', "entry 1: frequency: required"),
    ('[[disturbances]]\nkind = "sinusoid"\namplitude = [0, 1]\nfrequency = [1, 900]\n', "Nyquist"),
    ('[[disturbances]]\nkind = "noise"\namplitude = [0, 1]\nband = [0.01, 0.02]\n', "band: holds no frequency"),
    ('[[disturbances]]\nkind = "step"\namplitude = 1\nat = [0, 99]\n', "at: must lie within the horizon"),
    ('[[disturbances]]\nkind = "constant"\namplitude = 1\njoints = [2]\n', "joints: every entry"),
    ('[[disturbances]]\nkind = "constant"\namplitude = 1\nchannel = "w3"\n', "channel"),
    ("[disturbance]\nw1 = [0.1, 0.1]\n", "[disturbance]: not a campaign table"),
    ('[variation]\nkind = "+5%"\n', "[variation]: not a campaign table"),
    ('[controller]\ntype = "lqr"\n', "[controller] type"),
    ('[controller]\ntype = "pid"\n', "[controller] kp: required"),
    ('[controller]\ntype = "pd_gravity"\nkp = 100\n', "[controller] kd: required"),
    ('[controller]\ntype = "hinf"\nkp = 100\n', "[controller] kp: unknown key"),
    ('[controller]\ntype = "tuned"\n', "[controller] family: required"),
    ('[controller]\ntype = "tuned"\nfamily = "lqr"\n', "[controller] family: unknown controller family"),
    ('[controller]\ntype = "tuned"\nfamily = "pid"\nparams = 3\n', "[controller] params: expected a table"),
    ('[controller]\ntype = "tuned"\nfamily = "pid"\nparams = { kp = 1 }\n', "[controller] params: family 'pid' needs"),
    (
        '[controller]\ntype = "tuned"\nfamily = "pd_gravity"\nparams = { omega = "fast", zeta = 1 }\n',
        "[controller] params.omega",
    ),
    (  # issue #23: named as written, not as the gains derived from it, and no OverflowError
        '[controller]\ntype = "tuned"\nfamily = "pd_gravity"\nparams = { omega = 1e308, zeta = 1, tf = 0.01 }\n',
        "[controller] params.omega = 1e+308: must be a number in the family's box [2, 80] rad/s",
    ),
    (
        '[controller]\ntype = "tuned"\nfamily = "pd_gravity"\nparams = { omega = 10, zeta = -0.9, tf = 0.01 }\n',
        "[controller] params.zeta = -0.9: must be a number in the family's box [0.3, 3]",
    ),
    ("[failure]\niae_max = 1\n", "[failure] iae_max: unknown metric"),
    ('[summary]\nrank_by = "speed"\n', "[summary] rank_by"),
    ("[worst_case]\npopulation = 2\n", "[worst_case] population"),
    ('[worst_case]\nmetric = "iae"\n', "[worst_case]: nothing to search"),
    ('[robot]\nm11 = "heavy"\n', "[robot] m11"),
    ("[simulation]\nhorizon = 1.0005\n", "[simulation] horizon"),
    ("[metrics]\nsettling_band = 2\n", "[metrics] settling_band"),
    ("[campaign\n", "not valid TOML"),
    ("[campaign\nruns = 1\n", "(at line 1, column 10)"),  # the line and column of the error (issue #23)
    (
        "[campaign]\nruns = 1000000000\n",  # issue #23: refused with the limit, not out of memory later
        "[campaign] runs: must be an integer in [1, 1000000], got 1000000000 (the summary holds every run in memory)",
    ),
]


@pytest.mark.parametrize("text,key", BAD, ids=[b[1] for b in BAD])
def test_a_bad_campaign_file_names_the_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(CampaignError) as info:
        load_campaign(path)
    assert key in str(info.value)


def test_python_declarations_are_checked_like_the_file():
    with pytest.raises(CampaignError, match=r"\[uncertain\] arm.m99: unknown name"):
        nlhinf.Campaign(parameters={"arm.m99": Uncertain.percent(1)}).plan()
    with pytest.raises(TypeError, match=r"\[uncertain\] arm.m11: must be an Uncertain"):
        nlhinf.Campaign(parameters={"arm.m11": 0.05}).plan()
    with pytest.raises(CampaignError, match="leave the scenario's variation"):
        nlhinf.Campaign(scenario=nlhinf.paper_case(2)).plan()


def test_cli_bad_campaign_file_exits_2_names_the_key_and_writes_nothing(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text(
        textwrap.dedent("""
        [campaign]
        runs = 10
        [uncertain]
        "friction.fc[7]" = "±5%"
    """)
    )
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "nlhinf.cli", "campaign", str(spec), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=HANG_GUARD,
    )
    assert proc.returncode == 2
    assert "[uncertain] friction.fc[7]: unknown name" in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_cli_refuses_a_folder_that_holds_another_campaign_or_files(tmp_path):
    spec = tmp_path / "c.toml"
    spec.write_text("[campaign]\nruns = 2\n[simulation]\nhorizon = 0.1\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "campaign.json").write_text("{}")
    proc = subprocess.run(
        [sys.executable, "-m", "nlhinf.cli", "campaign", str(spec), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=HANG_GUARD,
    )
    assert proc.returncode == 2 and "holds a campaign already" in proc.stderr and "--resume" in proc.stderr
    proc = subprocess.run(
        [sys.executable, "-m", "nlhinf.cli", "campaign", str(spec), "--out", str(tmp_path / "none"), "--resume"],
        capture_output=True,
        text=True,
        timeout=HANG_GUARD,
    )
    assert proc.returncode == 2 and "nothing to resume" in proc.stderr
    assert not (tmp_path / "none").exists()
    assert Path(out / "campaign.json").read_text() == "{}"


def test_a_pd_gravity_campaign_runs_like_simulate_with_the_same_controller(tmp_path):
    path = tmp_path / "pd.toml"
    path.write_text(
        textwrap.dedent("""
        [campaign]
        runs = 3
        [controller]
        type = "pd_gravity"
        kp = [200.0, 100.0]
        kd = 20.0
        [simulation]
        horizon = 1.0
        [uncertain]
        "*" = "±5%"
        "initial.q" = { range = [-0.05, 0.05] }
        [[disturbances]]
        kind = "sinusoid"
        channel = "w0"
        amplitude = [0.0, 0.001]
        frequency = [1.0, 10.0]
    """)
    )
    plan = load_campaign(path).plan()
    out = monte_carlo_chunk(plan, 0, 3)["columns"]
    pd = nlhinf.PDGravity(nlhinf.Plant(), (0.1, 0.3), kp=(200.0, 100.0), kd=20.0)
    for i in range(3):
        values, rng = run_values(plan, int(out["seed"][i]))
        plant, q0, v0, s0, w = run_inputs(plan, values, rng)
        r = nlhinf.simulate(plant, pd, horizon=1.0, q0=q0, disturbance=w)
        # the single-run simulator starts the PD filter at y(0) itself: the same run, bit for bit
        assert out["final_error"][i] == np.max(np.abs(r.x[-1, :2]))
        assert out["peak_tau"][i] == np.max(np.abs(r.tau))


@pytest.mark.parametrize(
    ("tables", "controller"),
    [
        ({}, "hinf"),  # no knob at all
        ({"uncertain": {"*": "±5%", "initial.s": {"range": [-1e-4, 1e-4]}}}, "hinf"),  # the last knob declared
        ({"controller": {"type": "pd_gravity", "kp": 200.0, "kd": 20.0}, "uncertain": {"arm.*": "±5%"}}, "pd_gravity"),
    ],
)
def test_a_campaigns_description_and_summary_name_its_controller(tables, controller):
    """(Before #18 they named the arm's last knob, initial.s[1]: a shadowed loop variable.)"""
    from nlhinf.study.campaign.summary import summary_markdown

    plan = campaign_from_dict({"campaign": {"runs": 2}, "simulation": {"horizon": 0.05}, **tables}).plan()
    assert plan.description["controller"]["type"] == controller
    table = CampaignStore(Path("unused"), plan).table()  # no chunk: the summary of no run
    summary, _ = build_summary(plan, table, None)
    assert summary["controller"]["type"] == controller
    assert f"- controller: `{controller}`" in summary_markdown(summary, [])


def test_a_tuned_campaign_runs_the_committed_tuned_design(tmp_path):
    """type = "tuned" without params: the tuner family's controller from the committed
    tuned_default.json, designed on the nominal plant; each run is simulate of that controller."""
    from nlhinf.tuning import get_family
    from nlhinf.tuning.families import DesignContext
    from nlhinf.tuning.record import load_tuned

    path = tmp_path / "tuned.toml"
    path.write_text(
        '[campaign]\nruns = 2\n[robot]\ntorque_limit = 40.0\n[controller]\ntype = "tuned"\n'
        'family = "hinf_weighted"\n[simulation]\nhorizon = 1.0\n[uncertain]\n"*" = "±5%"\n'
    )
    plan = load_campaign(path).plan()
    cols = monte_carlo_chunk(plan, 0, 2)["columns"]
    _, tuned, _ = load_tuned()
    nominal = nlhinf.Plant(torque_limit=40.0)
    controller = get_family("hinf_weighted").make(tuned["hinf_weighted"], DesignContext(nominal, (0.1, 0.3)))
    for i in range(2):
        values, rng = run_values(plan, int(cols["seed"][i]))
        plant, q0, v0, s0, w = run_inputs(plan, values, rng)
        r = nlhinf.simulate(plant, controller, horizon=1.0, q0=q0, disturbance=w)
        assert cols["final_error"][i] == np.max(np.abs(r.x[-1, :2]))
        assert cols["peak_tau"][i] == np.max(np.abs(r.tau)) <= 40.0
    assert np.all(cols["final_error"] < 0.01)  # the tuned design settles within 1 s


def test_a_registered_controller_type_is_available_to_campaign_files(tmp_path):
    from nlhinf.study.campaign import CONTROLLERS, ControllerKind, register_controller

    def parse(table, n):
        return {"gain": float(table.get("gain", 50.0))}

    def prepare(nominal, q_d, params, design):
        return {"plant": nominal, "q_d": tuple(q_d), **params}

    def build(recipe):
        return nlhinf.PDGravity(recipe["plant"], recipe["q_d"], kp=recipe["gain"], kd=recipe["gain"] / 10)

    register_controller(ControllerKind("stiff_pd", ("gain",), parse, prepare, build))
    try:
        path = tmp_path / "c.toml"
        path.write_text(
            '[campaign]\nruns = 2\n[controller]\ntype = "stiff_pd"\ngain = 80.0\n[simulation]\nhorizon = 0.5\n'
        )
        plan = load_campaign(path).plan()
        cols = monte_carlo_chunk(plan, 0, 2)["columns"]
        r = nlhinf.simulate(nlhinf.Plant(), nlhinf.PDGravity(nlhinf.Plant(), (0.1, 0.3), kp=80.0, kd=8.0), horizon=0.5)
        assert cols["iae"][0] == cols["iae"][1] == pytest.approx(float(np.sum(np.abs(r.x[:-1, :2]))) * 1e-3, rel=1e-12)
        with pytest.raises(CampaignError, match=r"\[controller\] kp: unknown key for type = 'stiff_pd'"):
            campaign_from_dict({"controller": {"type": "stiff_pd", "kp": 1.0}})
    finally:
        del CONTROLLERS["stiff_pd"]


def test_a_lugre_plant_campaign_names_its_own_coefficients(tmp_path):
    path = tmp_path / "lugre.toml"
    path.write_text(
        textwrap.dedent("""
        [campaign]
        runs = 2
        [friction]
        model = "lugre"
        [controller]
        type = "pd_gravity"
        kp = 100.0
        kd = 10.0
        [simulation]
        horizon = 0.2
        [uncertain]
        "friction.sigma0" = "±10%"
        "friction.fs[1]" = { range = [1.2, 1.8] }
    """)
    )
    plan = load_campaign(path).plan()
    assert plan.knob_names == ["friction.sigma0[0]", "friction.sigma0[1]", "friction.fs[1]"]
    cols = monte_carlo_chunk(plan, 0, 2)["columns"]
    assert np.all((cols["friction.fs[1]"] >= 1.2) & (cols["friction.fs[1]"] <= 1.8))
    assert not cols["diverged"].any() and np.all(np.isfinite(cols["iae"]))
    with pytest.raises(CampaignError, match=r"\[uncertain\] friction.fv: unknown name"):
        campaign_from_dict({"friction": {"model": "lugre"}, "uncertain": {"friction.fv": "±5%"}})


@pytest.mark.parametrize(
    "damage, words",
    [
        (lambda out: (out / "campaign.json").write_text("[]"), "not an nlhinf campaign manifest"),
        (lambda out: (out / "campaign.json").write_text('{"format": '), "campaign.json': not valid JSON"),
        (lambda out: (out / "campaign.json").write_text("null"), "not an nlhinf campaign manifest"),
        (lambda out: (out / "chunks").rmdir() or (out / "chunks").write_text(""), "its chunks is not a folder"),
    ],
    ids=["a list", "cut JSON", "null", "chunks a file"],
)
def test_a_damaged_campaign_folder_is_refused_on_resume_by_name(tmp_path, damage, words):
    """Issue #23 class 5/8: the folder is checked before any cluster is contacted (exit 2)."""
    from nlhinf.study.campaign.store import CampaignStore

    campaign = nlhinf.Campaign(runs=4, chunk_runs=2, scenario=nlhinf.Scenario(horizon=0.05))
    CampaignStore.create(tmp_path / "out", campaign.plan())
    damage(tmp_path / "out")
    with pytest.raises(CampaignError, match=words.replace("(", r"\(")):
        run_campaign(campaign, tmp_path / "out", resume=True, progress=False, scheduler="tcp://127.0.0.1:9")


def test_a_manifest_whose_chunk_size_is_a_bool_is_refused(tmp_path):
    import json

    from nlhinf.study.campaign.store import CampaignStore

    campaign = nlhinf.Campaign(runs=4, chunk_runs=2, scenario=nlhinf.Scenario(horizon=0.05))
    CampaignStore.create(tmp_path / "out", campaign.plan())
    manifest = json.loads((tmp_path / "out" / "campaign.json").read_text())
    (tmp_path / "out" / "campaign.json").write_text(json.dumps({**manifest, "chunk_runs": True}))
    with pytest.raises(CampaignError, match="campaign.json has no valid chunk_runs"):
        run_campaign(campaign, tmp_path / "out", resume=True, progress=False, scheduler="tcp://127.0.0.1:9")
