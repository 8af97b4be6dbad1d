"""The paper's study end to end: the CLI's files, the numbers of summary.json recomputed from
the arrays and from independent solvers, the summary from before the redesign, independent
integration (solve_ivp of the numpy oracle), convergence in dt, scenario files and their errors.
"""

from __future__ import annotations

import json
import math
import struct
import sys
import zlib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp
from scipy.optimize import linear_sum_assignment

sys.path.insert(0, str(Path(__file__).resolve().parent))

import nlhinf  # noqa: E402
from nlhinf.analysis.metrics import overshoot, settling_time  # noqa: E402
from nlhinf.cli import main  # noqa: E402
from nlhinf.design.riccati import solve_observer_are, solve_state_feedback_are  # noqa: E402
from nlhinf.study.paper import run_case  # noqa: E402
from nlhinf.study.scenario import ScenarioError, load_scenario, paper_case, scenario_to_toml  # noqa: E402
from oracle import reference as ref  # noqa: E402  (the numpy oracle, independent of nlhinf)


def need_slycot(what: str):
    """slycot, or skip the calling test (only it) with the reason. A missing or broken install
    (any ImportError) skips; pytest.importorskip would let a broken one fail on pytest >= 8.2."""
    try:
        import slycot
    except ImportError as exc:
        pytest.skip(f"{what} needs slycot (SLICOT), which cannot be imported: {exc}")
    return slycot


Q_D = np.array(nlhinf.PAPER_Q_DESIRED)
RHO, GAMMA, EPS = 1.45, 350.0, 0.8
DATA = Path(__file__).resolve().parent / "data"

# The values the paper prints (shared/paper/printed-values.md), written out here.
PRINTED_P = np.array(
    [
        [6.129, 0.0, 0.0, 0.743, 0.0, 0.0],
        [0.0, 9.93, 2.977, 0.0, 1.952, 0.758],
        [0.0, 2.977, 1.466, 0.0, 0.795, 0.352],
        [0.743, 0.0, 0.0, 0.182, 0.0, 0.0],
        [0.0, 1.952, 0.795, 0.0, 0.495, 0.203],
        [0.0, 0.758, 0.352, 0.0, 0.203, 0.088],
    ]
)
PRINTED_Z = np.array(
    [
        [40.55, 0.0, 0.0, 139.69, 0.0, 0.0],
        [0.0, 890.83, 234.12, 0.0, 313.53, 92.61],
        [0.0, 234.12, 152.61, 0.0, 51.22, 95.02],
        [139.69, 0.0, 0.0, 504.28, 0.0, 0.0],
        [0.0, 313.53, 51.22, 0.0, 132.20, -13.57],
        [0.0, 92.61, 95.02, 0.0, -13.57, 117.59],
    ]
)


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    """`nlhinf reproduce` with default arguments (only --out given)."""
    out = tmp_path_factory.mktemp("paper")
    assert main(["reproduce", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def summary(reproduced):
    return json.loads((reproduced / "summary.json").read_text())


@pytest.fixture(scope="module")
def design():
    return nlhinf.synthesize(nlhinf.Problem.paper(), GAMMA)


def png_pixels(path):
    """Decode an 8-bit RGB/RGBA PNG with the standard library (no image package needed)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG signature"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + length
    width, height, depth, color = header[:4]
    assert depth == 8 and color in (2, 6)
    channels = 3 if color == 2 else 4
    raw = zlib.decompress(idat)
    stride = width * channels
    rows, prev = [], bytearray(stride)
    for r in range(height):
        ftype, line = raw[r * (stride + 1)], bytearray(raw[r * (stride + 1) + 1 : (r + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - channels] if i >= channels else 0
            b, c = prev[i], prev[i - channels] if i >= channels else 0
            if ftype == 1:
                line[i] = (line[i] + a) & 255
            elif ftype == 2:
                line[i] = (line[i] + b) & 255
            elif ftype == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif ftype == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return np.frombuffer(b"".join(rows), dtype=np.uint8).reshape(height, width, channels)


def loop_written_out(m, P, Z, gamma, literal=False):
    """Synthesis model + linearized observer-controller, written out (formulation §7): states
    (x, ξ), u = −B2ᵀPξ, ξ̇ = Aξ + (γ⁻²B1B1ᵀ − B2B2ᵀ)Pξ + ZC2ᵀ(y − C2ξ), y = C2x + D21w, z = C1x + D12u."""
    A = np.array(m.A1_literal if literal else m.A1)
    B1 = np.array(m.B1_literal if literal else m.B1)
    K, L = -m.B2.T @ P, Z @ m.C2.T
    A_cl = np.block([[A, m.B2 @ K], [L @ m.C2, A + (B1 @ B1.T / gamma**2) @ P + m.B2 @ K - L @ m.C2]])
    return A_cl, np.vstack([B1, L @ m.D21]), np.hstack([m.C1, m.D12 @ K])


def assert_same_spectrum(actual, expected, atol):
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape
    cost = np.abs(actual[:, None] - expected[None, :])
    rows, cols = linear_sum_assignment(cost)
    assert cost[rows, cols].max() <= atol, cost[rows, cols].max()


# --------------------------------------------------------------------------- the CLI's files


def test_reproduce_writes_every_file(reproduced):
    for name in ("figure1.png", "case1.npz", "case2.npz", "case1.csv", "case2.csv", "summary.json", "report.md"):
        assert (reproduced / name).stat().st_size > 0, name
    assert not list(reproduced.parent.glob(".nlhinf-*")), "temporary folder left behind"


def test_figure_is_a_real_plot(reproduced):
    img = png_pixels(reproduced / "figure1.png")[:, :, :3].astype(int)
    h, w, _ = img.shape
    assert w > h > 400
    not_white = np.any(img < 200, axis=2)
    assert 0.01 < not_white.mean() < 0.5, "blank or solid image"
    # coloured curves (matplotlib's C0 blue and C1 orange) in both columns
    blue = (img[:, :, 2] > 150) & (img[:, :, 0] < 80)
    orange = (img[:, :, 0] > 200) & (img[:, :, 1] > 100) & (img[:, :, 1] < 160) & (img[:, :, 2] < 60)
    for half in (slice(0, w // 2), slice(w // 2, w)):
        assert blue[:, half].sum() > 500 and orange[:, half].sum() > 500


# What each number of summary.json is known to on another machine (another BLAS kernel, CPU or
# thread count; issue #22). Everything downstream of the Riccati solutions inherits their error:
# LAPACK's Schur method gives P, Z to about ε·cond(U1)/gap, with the conditioning the design
# records (cond(U1) ≈ 42, distance of the Hamiltonian's spectrum from the imaginary axis ≈ 6e-4:
# 2.2e-16·42/6e-4 ≈ 1.6e-11; P's computed asymmetry, 3e-14 of its norm, says the same order).
# Perturbing P, Z by 1e-10 relative moves the cases' numbers and the pulse experiments by at most
# 2.4e-10 (amplification ≤ 2.4): 1e-9 covers both with room. The peak frequency of the H∞ norm
# is the argmax of a flat maximum, known to about √ε relative, not to ε; the sinusoid and the
# band-limited noise of the L2 experiment are built from it (a 20-period window, a filter cut-off
# at 4ω), and their energies moved by up to 1.5e3× a relative change of P, Z: 1e-6 covers √ε
# (1.5e-8) times that sensitivity. Quantities at the round-off level (the residuals of (13),
# (14) at the design, the structurally zero eigenvalues of the true plant's loop) are known only in absolute
# terms, to ε times the size of the matrices they come from (‖P‖ ≈ 80, |λ| ≤ 4): 1e-12.
# γ* and its bracket are bisection points: exact arithmetic on the bracket, moved only if a C1/C2
# decision flips, and every tried γ's margins are far above round-off: 1e-12.
KNOWN_TO = 1e-9  # relative: everything computed from P, Z
FREQUENCY_KNOWN_TO = 1e-6  # relative: the peak frequency and the experiments built from it
ROUND_OFF = 1e-12  # absolute: round-off-level quantities


def _tolerance(path: str, b: float) -> float:
    if path.endswith("_frequency") or "sinusoid" in path or "band-limited noise" in path:
        return FREQUENCY_KNOWN_TO * abs(b)
    if path in ("summary/design/residual_13", "summary/design/residual_14"):
        return ROUND_OFF
    if path.startswith("summary/gamma_star"):
        return 1e-12 * abs(b)
    return max(KNOWN_TO * abs(b), ROUND_OFF)


def _close(a, b, path, context=""):
    """a equals b: same keys in the same order, same strings/None/bools/ints, floats within what
    they are known to (_tolerance; for an experiment's numbers, its name is the context)."""
    assert type(a) is type(b) or (
        isinstance(a, (int, float))
        and isinstance(b, (int, float))
        and not isinstance(a, bool)
        and not isinstance(b, bool)
    ), f"{path}: {type(a).__name__} vs {type(b).__name__}"
    if isinstance(a, dict):
        assert list(a) == list(b), f"{path}: keys {list(a)} vs {list(b)}"
        name = str(a.get("name", context))
        for k in a:
            _close(a[k], b[k], f"{path}/{k}", name)
    elif isinstance(a, list):
        assert len(a) == len(b), f"{path}: length {len(a)} vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{path}[{i}]", context)
    elif isinstance(a, float) or isinstance(b, float):
        tol = _tolerance(f"{path} {context}".strip() if context else path, b)
        assert abs(a - b) <= tol, f"{path}: {a!r} vs {b!r} (known to {tol:.2g})"
    else:
        assert a == b, f"{path}: {a!r} vs {b!r}"


def test_summary_equals_the_one_from_before_the_redesign(summary):
    before = json.loads((DATA / "paper_summary_before_redesign.json").read_text())
    _close(summary, before, "summary")


def test_summary_agrees_with_trajectories(reproduced, summary):
    arm = nlhinf.Plant().arm
    for k, name in ((1, "paper case 1"), (2, "paper case 2")):
        data = np.load(reproduced / f"case{k}.npz")
        case = summary["cases"][name]
        q, q_d, u, tau = data["q"], data["q_d"], data["u"], data["tau"]
        np.testing.assert_array_equal(q_d, Q_D)
        assert list(data["controller_labels"]) == ["xi_e1", "xi_e2", "xi_v1", "xi_v2", "xi_F1", "xi_F2"]
        np.testing.assert_allclose(case["final_q"], q[-1], rtol=1e-12)
        np.testing.assert_allclose(case["final_error"], q[-1] - q_d, rtol=1e-12)
        assert case["max_abs_final_error"] == pytest.approx(np.abs(q[-1] - q_d).max(), rel=1e-12)
        np.testing.assert_allclose(case["peak_abs_u"], np.abs(u).max(axis=0), rtol=1e-12)
        np.testing.assert_allclose(case["peak_abs_tau"], np.abs(tau).max(axis=0), rtol=1e-12)
        np.testing.assert_allclose(case["final_Fd"], data["s"][-1], rtol=1e-12)
        np.testing.assert_allclose(case["final_F_hat"], data["controller_state"][-1, 4:6], rtol=1e-12)
        # u = τ − G(q_d) of the controller's nominal arm (the oracle's gravity), also in case 2,
        # whose true plant is varied; no torque limit, so τ is what the controller returned.
        np.testing.assert_allclose(u, tau - ref.gravity(arm, Q_D), rtol=0, atol=1e-13)
        np.testing.assert_allclose(tau[0], ref.gravity(arm, Q_D), rtol=1e-14)  # ξ(0) = 0 ⇒ u(0) = 0
        # Overshoot and settling computed here: the largest excursion past q_d in % of the step.
        step = q_d - np.zeros(2)
        expected_over = 100 * np.maximum(0.0, ((q - q_d) * np.sign(step)).max(axis=0)) / np.abs(step)
        np.testing.assert_allclose(case["overshoot_pct"], expected_over, rtol=1e-12)
        outside_at_end = np.abs(q[-1] - q_d) > 0.02 * np.abs(step)
        assert [s is None for s in case["settling_time_2pct"]] == outside_at_end.tolist()
        csv = np.genfromtxt(reproduced / f"case{k}.csv", delimiter=",", names=True)
        assert csv.dtype.names == (
            "t",
            "q1",
            "q2",
            "v1",
            "v2",
            "Fd1",
            "Fd2",
            "u1",
            "u2",
            "tau1",
            "tau2",
            "xi_e1",
            "xi_e2",
            "xi_v1",
            "xi_v2",
            "xi_F1",
            "xi_F2",
            "w0_1",
            "w0_2",
            "w1_1",
            "w1_2",
            "w2_1",
            "w2_2",
        )
        for col, arr in (
            ("q1", q[:, 0]),
            ("tau2", tau[:, 1]),
            ("Fd1", data["s"][:, 0]),
            ("u2", u[:, 1]),
            ("xi_F2", data["controller_state"][:, 5]),
            ("t", data["t"]),
        ):
            np.testing.assert_allclose(csv[col], arr, rtol=1e-12, atol=1e-300)
        assert data["t"][-1] == pytest.approx(20.0) and len(data["t"]) == 20001
        assert case["horizon"] == 20.0 and case["dt"] == 1e-3
    # case 2 was really disturbed: w = 0.1 on every channel
    w = np.load(reproduced / "case2.npz")["w"]
    np.testing.assert_array_equal(w, np.full_like(w, 0.1))
    assert summary["cases"]["paper case 2"]["variation"] == "+5%"
    assert summary["cases"]["paper case 2"]["disturbance"] == [0.1] * 6
    # Its energy ratio √(∫|z|²/∫|w|²), z = [u; ρ e], rectangle rule on the held rows, computed here.
    d2 = np.load(reproduced / "case2.npz")
    z = np.hstack([d2["u"], RHO * (d2["q"] - d2["q_d"])])[:-1]
    expected = math.sqrt(np.sum(z**2) / np.sum(d2["w"][:-1] ** 2))
    assert summary["cases"]["paper case 2"]["energy_ratio"] == pytest.approx(expected, rel=1e-12)
    assert summary["cases"]["paper case 1"]["energy_ratio"] is None
    assert summary["l2_gain"]["initial_condition"].startswith("x = 0")


def test_summary_design_is_the_arrays_of_a_fresh_design(summary, design):
    # JSON vs arrays: the floats round-trip exactly, and the design is deterministic.
    d = summary["design"]
    np.testing.assert_array_equal(np.array(d["P"]), design.P)
    np.testing.assert_array_equal(np.array(d["Z"]), design.Z)
    assert (d["gamma"], d["eps"], d["rho"], d["v_bar"], d["q_d"]) == (GAMMA, EPS, RHO, 0.05, list(Q_D))
    assert d["residual_13"] == design.residual_P and d["residual_14"] == design.residual_Z
    P = np.array(d["P"])
    assert np.all(np.linalg.eigvalsh(P) > 0) and d["residual_13"] < 1e-10 and d["residual_14"] < 1e-10
    assert summary["gamma_star"] < d["gamma"]
    assert summary["gamma_star_bracket"][1] == summary["gamma_star"]
    assert summary["gamma_star_bracket"][1] / summary["gamma_star_bracket"][0] - 1 <= 1e-4


def test_summary_eigenvalues_are_those_of_the_loop_rebuilt_here(summary, design):
    d = summary["design"]
    P, Z = np.array(d["P"]), np.array(d["Z"])
    m = nlhinf.linearize(nlhinf.Problem.paper())
    for key, literal in (
        ("closed_loop_eigenvalues_synthesis_model", False),
        ("closed_loop_eigenvalues_true_plant", True),
    ):
        reported = np.array([complex(re, im) for re, im in d[key]])
        A_cl, _, _ = loop_written_out(m, P, Z, d["gamma"], literal=literal)
        assert_same_spectrum(reported, np.linalg.eigvals(A_cl), atol=1e-9 * np.linalg.norm(A_cl, 2))


def test_summary_hinf_norms_match_ab13dd(summary):
    slycot = need_slycot("SLICOT's ab13dd")
    d = summary["design"]
    P, Z = np.array(d["P"]), np.array(d["Z"])
    m = nlhinf.linearize(nlhinf.Problem.paper())

    def ab13dd(A, B, C):
        n, k, p = A.shape[0], B.shape[1], C.shape[0]
        return slycot.ab13dd("C", "I", "S", "Z", n, k, p, A, np.eye(n), B, C, np.zeros((p, k)))[0]

    A_cl, B_cl, C_cl = loop_written_out(m, P, Z, d["gamma"])
    l2 = summary["l2_gain"]
    assert l2["hinf_norm_synthesis_model"] == pytest.approx(ab13dd(A_cl, B_cl, C_cl), rel=1e-7)
    # The true linearization from (w0, w1), restricted here to ker ℓ, ℓ = [−σ1, 0, I, 0] (σ1 = 1).
    A_cl, B_cl, C_cl = loop_written_out(m, P, Z, d["gamma"], literal=True)
    ell = np.hstack([-np.eye(2), np.zeros((2, 2)), np.eye(2), np.zeros((2, 6))])
    V = sla.null_space(ell)
    expected = ab13dd(V.T @ A_cl @ V, V.T @ B_cl[:, :4], C_cl @ V)
    assert l2["hinf_norm_true_linearization_w0_w1"] == pytest.approx(expected, rel=1e-7)
    assert l2["below_gamma"] is (l2["worst_ratio"] < l2["gamma"])
    # The worst of the runs at the study's L2 horizon (60 s); the 4× longer runs are listed too.
    base = [e for e in l2["experiments"] if e["horizon"] == 60.0]
    assert len(base) == 6 and len(l2["experiments"]) == 12
    worst = max(base, key=lambda e: e["ratio"])
    assert (l2["worst_ratio"], l2["worst_experiment"]) == (worst["ratio"], worst["name"])
    for e in l2["experiments"]:
        assert e["ratio"] == pytest.approx(math.sqrt(e["energy_z"] / e["energy_w"]), rel=1e-12)


def test_summary_gamma_star_vs_v_bar_is_where_c1_c2_switch(summary):
    rows = summary["gamma_star_vs_v_bar"]
    assert [r["v_bar"] for r in rows] == [0.0, 0.01, 0.05, 0.2, 1.0]
    assert rows[0]["gamma_star"] is None  # v̄ = 0: infeasible (formulation §4)
    for r in rows[1:]:
        m = nlhinf.linearize(replace(nlhinf.Problem.paper(), v_bar=r["v_bar"]))

        def holds(g, m=m):
            s13 = solve_state_feedback_are(m.A1, m.B1, m.B2, m.C1, g, EPS)
            return s13.ok and solve_observer_are(m.A1, m.B1, m.B2, m.C2, s13.X, g, EPS).ok

        g = r["gamma_star"]
        assert holds(g * (1 + 1e-3)) and not holds(g * (1 - 1e-3)), r


def test_report_says_what_does_not_reproduce(reproduced, summary):
    text = (reproduced / "report.md").read_text()
    assert "Does not reproduce: the printed P_ε and Z_ε" in text
    assert "F − σ1 e" in text and "not** the L2 gain" in text
    assert f"{summary['gamma_star']:.6g}" in text
    pc = summary["paper_comparison"]
    assert pc["min_residual_13"] > 1e-3  # printed P is not a solution
    assert pc["printed_min_eig_P"] == pytest.approx(9.1e-4, rel=0.01)  # printed-values.md
    assert pc["printed_min_eig_Z"] == pytest.approx(1.57, rel=0.01)
    # Each residual of the printed matrices, recomputed here in that state order and sign.
    m = nlhinf.linearize(nlhinf.Problem.paper())
    g, I6 = GAMMA, np.eye(6)
    orders = {"(e1, e2, v1, v2, F1, F2)": [0, 1, 2, 3, 4, 5], "(e1, v1, F1, e2, v2, F2)": [0, 2, 4, 1, 3, 5]}
    signs = {"e = q − q_d": 1.0, "x1 = q_d − q (paper's (30))": -1.0}
    assert len(pc["residuals"]) == 4
    for row in pc["residuals"]:
        perm = np.zeros((6, 6))
        perm[orders[row["order"]], range(6)] = 1.0
        T = np.diag([signs[row["sign"]]] * 2 + [1.0] * 4) @ perm
        P, Z = T @ PRINTED_P @ T.T, T @ PRINTED_Z @ T.T
        q13 = m.C1.T @ m.C1 + EPS * I6
        f13 = P @ m.A1 + m.A1.T @ P + q13 + P @ (m.B1 @ m.B1.T / g**2 - m.B2 @ m.B2.T) @ P
        A_eps = m.A1 + m.B1 @ m.B1.T @ P / g**2
        q14 = m.B1 @ m.B1.T + EPS * I6
        f14 = A_eps @ Z + Z @ A_eps.T + q14 + Z @ (P @ m.B2 @ m.B2.T @ P / g**2 - m.C2.T @ m.C2) @ Z
        assert row["residual_13"] == pytest.approx(np.linalg.norm(f13) / np.linalg.norm(q13), rel=1e-12)
        assert row["residual_14"] == pytest.approx(np.linalg.norm(f14) / np.linalg.norm(q14), rel=1e-12)
    assert pc["min_residual_13"] == min(r["residual_13"] for r in pc["residuals"])


# ------------------------------------------------------------------ independent integration


def continuous_reference(design, t_end, plant=None):
    """The oracle's closed loop (continuous-time u, no hold) integrated by solve_ivp, tightly."""
    plant = design.plant if plant is None else plant
    X0 = np.concatenate([-Q_D, np.zeros(4), np.zeros(6)])
    w = np.zeros(6)
    sol = solve_ivp(
        lambda t, X: ref.closed_loop_rhs(plant, design.plant, Q_D, design.P, design.Z, design.gamma, X, w),
        (0.0, t_end),
        X0,
        method="DOP853",
        rtol=1e-11,
        atol=1e-12,
        dense_output=True,
    )
    assert sol.success
    return sol


def test_case1_agrees_with_independent_solve_ivp(design):
    """C++ sampled-data RK4 (dt = 1 ms, τ held) against the continuous loop: the hold costs O(dt).

    Stated tolerance: max |q_C++ − q_ivp| ≤ 2e-3 · max |q − q_d| over 20 s (the ZOH error is
    ≈ dt/2 · |du/dt|-sized; measured ≈ 1e-4 relative)."""
    run = nlhinf.simulate(design.plant, nlhinf.HinfRegulator(design), horizon=20.0, dt=1e-3)
    sol = continuous_reference(design, 20.0)
    X = sol.sol(run.t).T
    q_ivp = X[:, :2] + Q_D
    scale = np.max(np.abs(run.q - Q_D))
    assert np.max(np.abs(run.q - q_ivp)) <= 2e-3 * scale
    assert np.max(np.abs(run.Fd - X[:, 4:6])) <= 2e-3 * np.max(np.abs(run.Fd))
    assert np.max(np.abs(run.xi - X[:, 6:])) <= 2e-3 * np.max(np.abs(run.xi))
    # The recorded torque is absolute: τ = G(q_d) + u(ξ) with the oracle's (34), u = τ − G(q_d).
    u_ivp = np.array([ref.regulator_control(design.plant, Q_D, design.P, xi) for xi in run.xi[::100]])
    np.testing.assert_allclose(run.tau[::100], u_ivp + ref.gravity(design.plant.arm, Q_D), rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.u, run.tau - ref.gravity(design.plant.arm, Q_D), rtol=0, atol=1e-13)


def test_fixed_step_converges_as_dt_shrinks(design):
    t_end = 5.0
    sol = continuous_reference(design, t_end)
    errors = []
    for dt in (4e-3, 2e-3, 1e-3, 5e-4):
        run = nlhinf.simulate(design.plant, nlhinf.HinfRegulator(design), horizon=t_end, dt=dt)
        errors.append(np.max(np.abs(run.x - sol.sol(run.t)[:6].T)))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(np.diff(errors) < 0)
    assert np.all((ratios > 1.6) & (ratios < 2.5)), ratios  # first order: the zero-order hold dominates


def test_metrics_on_known_signals():
    t = np.linspace(0, 10, 1001)
    q = np.column_stack([1 - np.exp(-t), 1 - np.exp(-t) * np.cos(3 * t)])
    settle = settling_time(t, q, q_d=[1.0, 1.0], q0=[0.0, 0.0])
    assert settle[0] == pytest.approx(-np.log(0.02), abs=0.011)  # e^{-t} = 0.02
    over = overshoot(q, [1.0, 1.0], [0.0, 0.0])
    assert over[0] == 0.0
    tp = np.pi / 3 + np.arctan(-1 / 3) / 3  # first peak of 1 − e^{-t}cos 3t: tan(3t) = −1/3
    assert over[1] == pytest.approx(100 * np.exp(-tp) * -np.cos(3 * tp), rel=1e-3)
    assert settling_time(t, q[:, :1] * 0.5, [1.0], [0.0]) == [None]
    assert settling_time(t, np.ones((1001, 1)), [1.0], [0.0]) == [0.0]


# ------------------------------------------------------------------------------ scenarios, CLI


def test_scenario_round_trip_and_simulate_cli(tmp_path):
    path = tmp_path / "case2.toml"
    path.write_text(scenario_to_toml(paper_case(2)).replace("horizon = 20.0", "horizon = 2.0"))
    s = load_scenario(path)
    assert s.variation == "+5%" and s.horizon == 2.0 and s.disturbance == (0.1,) * 6
    assert replace(s, name="paper case 2", horizon=20.0) == paper_case(2)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out), "--plot"]) == 0
    data = np.load(out / "trajectory.npz")
    summary = json.loads((out / "summary.json").read_text())
    np.testing.assert_allclose(summary["final_q"], data["q"][-1], rtol=1e-12)
    assert data["t"][-1] == pytest.approx(2.0)
    assert (out / "trajectory.png").stat().st_size > 1000
    png_pixels(out / "trajectory.png")
    # The CLI's run is the API's run of the same scenario (same design, same C++ loop).
    case = run_case(s)
    np.testing.assert_array_equal(case.result.q, data["q"])
    np.testing.assert_array_equal(case.result.tau, data["tau"])


def test_lugre_pd_gravity_scenario_round_trip_and_run(tmp_path):
    text = (
        "\n".join(
            [
                "[friction]",
                'model = "lugre"',
                "sigma0 = [50.0, 80.0]",
                "sigma1 = [2.0, 3.0]",
                "sigma2 = [0.5, 0.7]",
                "fc = [2.0, 1.0]",
                "fs = [3.0, 1.6]",
                "vs = [0.04, 0.1]",
                "[controller]",
                'type = "pd_gravity"',
                "kp = [40.0, 20.0]",
                "kd = 8.0",
                "[initial]",
                "s = [0.001, -0.002]",
                "[simulation]",
                "horizon = 0.5",
                "dt = 0.001",
            ]
        )
        + "\n"
    )
    path = tmp_path / "lugre.toml"
    path.write_text(text)
    s = load_scenario(path)
    assert isinstance(s.plant.friction, nlhinf.LuGreFriction) and s.controller == "pd_gravity"
    assert s.kp == (40.0, 20.0) and s.kd == 8.0 and s.s0 == (0.001, -0.002)
    again = tmp_path / "again.toml"
    again.write_text(scenario_to_toml(s))
    assert replace(load_scenario(again), name=s.name) == s
    case = run_case(s)
    r = case.result
    assert r.friction_state == "z" and r.rho is None and r.t[-1] == pytest.approx(0.5)
    np.testing.assert_array_equal(r.s[0], [0.001, -0.002])
    # u = τ − G(q_d) of the controller's model; PD + gravity (pd_gravity.py):
    # τ = G(y) + Kp (q_d − y) − Kd v̂, and at t = 0 y = q(0) = 0 with v̂ = 0 (filter started at y(0)).
    G = ref.gravity(s.plant.arm, Q_D)
    np.testing.assert_allclose(r.u, r.tau - G, rtol=0, atol=1e-12)
    y0 = np.zeros(2)
    np.testing.assert_allclose(
        r.tau[0], ref.gravity(s.plant.arm, y0) + np.array([40.0, 20.0]) * (Q_D - y0), rtol=1e-12, atol=1e-15
    )
    assert case.summary["energy_ratio"] is None and case.summary["final_F_hat"] is None


@pytest.mark.parametrize(
    "text, words",
    [
        ("[robot]\nm13 = 1.0\n", "[robot] 'm13': unknown key"),
        ("[design]\ngamma = -3\n", "[design] gamma: must be > 0"),
        ('[design]\neps = "big"\n', "[design] eps: expected a number"),
        ("[design]\nv_bar = -0.1\n", "[design] v_bar: must be >= 0"),
        ("[friction]\nfc = [1.0, 0.0]\n", "[friction] fc: every entry must be > 0"),
        ('[friction]\nmodel = "stick"\n', "[friction] model: expected one of 'dahl', 'lugre'"),
        ('[friction]\nmodel = "lugre"\nfv = [1.0, 1.0]\n', "[friction] fv: not a parameter of the lugre model"),
        ('[friction]\nmodel = "lugre"\nfs = [1.0, 1.0]\n', "[friction] fs: every entry must be >= fc"),
        ('[friction]\nmodel = "lugre"\n[initial]\nFd = [0.0, 0.0]\n', "[initial] Fd: the Dahl state"),
        ("[initial]\ns = [0.0, 0.0]\nFd = [0.0, 0.0]\n", "[initial] Fd: give the friction state once"),
        ("[initial]\nxi = [0.0]\n", "[initial] xi: expected a list of 6 numbers"),
        ('[controller]\ntype = "pd_gravity"\nkp = 10.0\n', '[controller] kd: required for type = "pd_gravity"'),
        ("[controller]\nkp = 10.0\n", '[controller] kp: only for type = "pd_gravity"'),
        ('[controller]\ntype = "pd_gravity"\nkp = -1.0\nkd = 1.0\n', "[controller] kp: every entry must be >= 0"),
        ("[target]\nq_d = [0.1]\n", "[target] q_d: expected a list of 2"),
        ("[robot]\ntorque_limit = -1.0\n", "[robot] torque_limit: every entry must be > 0"),
        ("[simulation]\ncontrol_every = 0\n", "[simulation] control_every: must be an integer in [1,"),
        ("[simulation]\ndt = 0.003\n", "[simulation] horizon: must be a whole multiple"),
        ('[variation]\nkind = "+7%"\n', "[variation] kind: expected one of"),
        ("[variation]\nfraction = 1.5\n", "[variation] fraction: must be in [0, 1)"),
        ("[wind]\nspeed = 3\n", "['wind']: unknown table"),
        ("[robot]\nm11 = 0.1\n", "M(q) must be positive definite"),
        ("not toml at all [", "not valid TOML"),
    ],
)
def test_bad_scenario_names_the_key_and_writes_nothing(tmp_path, capsys, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert words in str(info.value)
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 2
    assert words in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.glob(".nlhinf-*"))


def test_cli_help_for_every_subcommand(capsys):
    for command in ("reproduce", "synthesize", "simulate"):
        with pytest.raises(SystemExit) as exit_info:
            main([command, "--help"])
        assert exit_info.value.code == 0
        assert "--out" in capsys.readouterr().out


def test_synthesize_cli_json_and_infeasible_gamma(tmp_path, capsys, design):
    out = tmp_path / "design.json"
    assert main(["synthesize", "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    assert 0 < d["gamma_star"] < d["gamma"] == 350.0
    # JSON vs arrays: exactly the API's design and γ-iteration at the same defaults.
    np.testing.assert_array_equal(np.array(d["P"]), design.P)
    np.testing.assert_array_equal(np.array(d["Z"]), design.Z)
    np.testing.assert_array_equal(np.array(d["state_feedback_gain"]), -design.model.B2.T @ design.P)
    np.testing.assert_array_equal(np.array(d["observer_gain"]), design.Z @ design.model.C2.T)
    assert d["gamma_star"] == nlhinf.Problem.paper().gamma_iteration(rtol=1e-4).gamma_star
    assert d["state_labels"] == ["e1", "e2", "v1", "v2", "F1", "F2"]
    assert (d["eps"], d["rho"], d["v_bar"], d["q_d"]) == (EPS, RHO, 0.05, list(Q_D))
    assert (d["residual_13"], d["residual_14"]) == (design.residual_P, design.residual_Z)
    # The txt format: the 72 numbers of P then Z, row by row, to full precision.
    txt = tmp_path / "design.txt"
    assert main(["synthesize", "--format", "txt", "--no-gamma-star", "--out", str(txt)]) == 0
    np.testing.assert_array_equal(np.loadtxt(txt), np.vstack([design.P, design.Z]))
    # Another setting by flags is the API's design of that problem.
    assert (
        main(
            [
                "synthesize",
                "--gamma",
                "120",
                "--rho",
                "2",
                "--eps",
                "0.1",
                "--v-bar",
                "0.2",
                "--q-d",
                "0.3",
                "-0.2",
                "--no-gamma-star",
                "--out",
                str(out),
                "--force",  # replaces the design.json written above
            ]
        )
        == 0
    )
    other = nlhinf.synthesize(nlhinf.Problem(nlhinf.Plant(), (0.3, -0.2), rho=2.0, eps=0.1, v_bar=0.2), 120.0)
    d = json.loads(out.read_text())
    np.testing.assert_array_equal(np.array(d["P"]), other.P)
    assert d["gamma_star"] is None
    capsys.readouterr()
    assert main(["synthesize", "--gamma", "20", "--no-gamma-star"]) == 2
    err = capsys.readouterr().err
    assert "γ" in err and "C1" in err
    assert main(["synthesize", "--v-bar", "0", "--no-gamma-star"]) == 2
    assert "F - sigma1*(q - q_d)" in capsys.readouterr().err
