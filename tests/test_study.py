"""The paper's study end to end: the CLI's files, independent integration, convergence in dt."""

import json
import struct
import zlib

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import nlhinf
from nlhinf import reference as ref
from nlhinf.cli import main
from nlhinf.metrics import overshoot, settling_time
from nlhinf.scenario import ScenarioError, load_scenario, paper_case, scenario_to_toml
from nlhinf.synthesis import synthesize

Q_D = np.array(nlhinf.PAPER_Q_DESIRED)


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["reproduce", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def design():
    return synthesize(nlhinf.PlantParams(), Q_D, 1.45, 350.0, 0.8)


def png_pixels(path):
    """Decode an 8-bit RGB/RGBA PNG with the standard library (no image package needed)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG signature"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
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
        ftype, line = raw[r * (stride + 1)], bytearray(raw[r * (stride + 1) + 1:(r + 1) * (stride + 1)])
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


def test_summary_agrees_with_trajectories(reproduced):
    summary = json.loads((reproduced / "summary.json").read_text())
    for k, name in ((1, "paper case 1"), (2, "paper case 2")):
        data = np.load(reproduced / f"case{k}.npz")
        case = summary["cases"][name]
        np.testing.assert_allclose(case["final_q"], data["q"][-1], rtol=1e-12)
        np.testing.assert_allclose(case["final_error"], data["q"][-1] - data["q_d"], rtol=1e-12)
        np.testing.assert_allclose(case["peak_abs_u"], np.abs(data["u"]).max(axis=0), rtol=1e-12)
        np.testing.assert_allclose(case["peak_abs_tau"], np.abs(data["tau"]).max(axis=0), rtol=1e-12)
        np.testing.assert_allclose(case["final_Fd"], data["Fd"][-1], rtol=1e-12)
        np.testing.assert_allclose(case["final_F_hat"], data["xi"][-1, 4:6], rtol=1e-12)
        csv = np.genfromtxt(reproduced / f"case{k}.csv", delimiter=",", names=True)
        np.testing.assert_allclose(csv["q1"], data["q"][:, 0], rtol=1e-12)
        np.testing.assert_allclose(csv["tau2"], data["tau"][:, 1], rtol=1e-12)
        assert data["t"][-1] == pytest.approx(20.0)
    d = summary["design"]
    P = np.array(d["P"])
    assert np.all(np.linalg.eigvalsh(P) > 0) and d["residual_13"] < 1e-10 and d["residual_14"] < 1e-10
    assert summary["gamma_star"] < d["gamma"]
    # case 2 was really disturbed: w = 0.1 on every channel
    w = np.load(reproduced / "case2.npz")["w"]
    np.testing.assert_array_equal(w, np.full_like(w, 0.1))
    assert summary["cases"]["paper case 1"]["energy_ratio"] is None
    assert summary["l2_gain"]["initial_condition"].startswith("x = 0")


def test_report_says_what_does_not_reproduce(reproduced):
    text = (reproduced / "report.md").read_text()
    assert "Does not reproduce: the printed P_ε and Z_ε" in text
    assert "F − σ1 e" in text and "not** the L2 gain" in text
    summary = json.loads((reproduced / "summary.json").read_text())
    assert summary["paper_comparison"]["min_residual_13"] > 1e-3  # printed P is not a solution


def continuous_reference(design, t_end, plant=None):
    """The reference closed loop (continuous-time u, no hold) integrated by solve_ivp, tightly."""
    plant = design.plant if plant is None else plant
    X0 = np.concatenate([-Q_D, np.zeros(4), np.zeros(6)])
    w = np.zeros(6)
    sol = solve_ivp(lambda t, X: ref.closed_loop_rhs(plant, design.plant, Q_D, design.P, design.Z, design.gamma, X, w),
                    (0.0, t_end), X0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=True)
    assert sol.success
    return sol


def test_case1_agrees_with_independent_solve_ivp(design):
    """C++ sampled-data RK4 (dt = 1 ms, u held) against the continuous loop: the hold costs O(dt).

    Stated tolerance: max |q_C++ − q_ivp| ≤ 2e-3 · max |q − q_d| over 20 s (the ZOH error is
    ≈ dt/2 · |du/dt|-sized; measured ≈ 1e-4 relative)."""
    run = nlhinf.simulate(design.plant, nlhinf.Regulator(design), horizon=20.0, dt=1e-3)
    sol = continuous_reference(design, 20.0)
    q_ivp = sol.sol(run.t)[:2].T + Q_D
    scale = np.max(np.abs(run.q - Q_D))
    assert np.max(np.abs(run.q - q_ivp)) <= 2e-3 * scale
    F_ivp = sol.sol(run.t)[4:6].T
    assert np.max(np.abs(run.Fd - F_ivp)) <= 2e-3 * np.max(np.abs(run.Fd))


def test_fixed_step_converges_as_dt_shrinks(design):
    t_end = 5.0
    sol = continuous_reference(design, t_end)
    errors = []
    for dt in (4e-3, 2e-3, 1e-3, 5e-4):
        run = nlhinf.simulate(design.plant, nlhinf.Regulator(design), horizon=t_end, dt=dt)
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


def test_scenario_round_trip_and_simulate_cli(tmp_path):
    path = tmp_path / "case2.toml"
    path.write_text(scenario_to_toml(paper_case(2)).replace("horizon = 20.0", "horizon = 2.0"))
    s = load_scenario(path)
    assert s.variation == "+5%" and s.horizon == 2.0 and s.disturbance == (0.1,) * 6
    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out), "--plot"]) == 0
    data = np.load(out / "trajectory.npz")
    summary = json.loads((out / "summary.json").read_text())
    np.testing.assert_allclose(summary["final_q"], data["q"][-1], rtol=1e-12)
    assert data["t"][-1] == pytest.approx(2.0)
    assert (out / "trajectory.png").stat().st_size > 1000


@pytest.mark.parametrize("text, words", [
    ("[robot]\nm13 = 1.0\n", "[robot] m13: unknown key"),
    ("[design]\ngamma = -3\n", "[design] gamma: must be > 0"),
    ("[design]\neps = \"big\"\n", "[design] eps: expected a number"),
    ("[friction]\nfc = [1.0, 0.0]\n", "[friction] fc[1]: must be > 0"),
    ("[target]\nq_d = [0.1]\n", "[target] q_d: expected a list of 2"),
    ("[simulation]\ncontrol_every = 0\n", "[simulation] control_every: must be >= 1"),
    ("[simulation]\ndt = 0.003\n", "[simulation] horizon: must be a whole multiple"),
    ("[variation]\nkind = \"+7%\"\n", "[variation] kind: expected one of"),
    ("[variation]\nfraction = 1.5\n", "[variation] fraction: must be < 1"),
    ("[wind]\nspeed = 3\n", "[wind]: unknown table"),
    ("[robot]\nm11 = 0.1\n", "M(q) must be positive definite"),
    ("not toml at all [", "not valid TOML"),
])
def test_bad_scenario_names_the_key_and_writes_nothing(tmp_path, capsys, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=None) as info:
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


def test_synthesize_cli_json_and_infeasible_gamma(tmp_path, capsys):
    out = tmp_path / "design.json"
    assert main(["synthesize", "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    assert 0 < d["gamma_star"] < d["gamma"] == 350.0
    assert np.allclose(np.array(d["P"]), np.array(d["P"]).T)
    assert main(["synthesize", "--gamma", "20", "--no-gamma-star"]) == 2
    assert "γ" in capsys.readouterr().err
