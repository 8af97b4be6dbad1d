"""LuGre friction in the core: accuracy of the plant step with stiff bristles, sticking, energy,
and the exponential bristle update (cpp/include/nlhinf/friction/lugre.hpp).

Expected values come from an independent stiff integrator (scipy's LSODA, switching to BDF, at
rtol 1e-10 on the full (e, v, z) ODE of the oracle's rhs), from hand derivations and from the
oracle; tolerances are stated where they are used.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import nlhinf
from oracle import lugre
from oracle import reference as ref

DEFAULT = nlhinf.LuGreFriction()  # σ0 = 1e5, σ1 = 316 ≈ √σ0, σ2 = (1, 1.2), FC = (5, 1), FS = (6, 1.5), vs = 0.01
Q0 = np.zeros(2)  # the arm hangs at rest at q = 0; the plant's coordinates are then absolute (q_d = 0)
DT = 1e-3
RK4_REAL_AXIS_LIMIT = 2.785  # |λ dt| beyond which classic RK4 amplifies a real decaying mode


# ------------------------------------------------------------------------------ (a) accuracy

HORIZON = 3.0
AMPLITUDE, PERIOD, PHASE = np.array([20.0, 3.0]), 2.0, np.array([0.0, 1.0])


def torque(t):
    """An open-loop torque for the hanging paper arm: joint 1 swings ±0.65 rad sliding most of the
    time, joint 2 (|τ2| ≤ 3 N m against FS = 1.5 N m and gravity) sticks more than half of it."""
    return AMPLITUDE * np.sin(2 * np.pi * t / PERIOD + PHASE)


def core_run(plant, dt, horizon=HORIZON):
    """The core's plant step with the torque sampled at each step's mid-point and held (a zero-order
    hold with an O(dt²) error, so the comparison measures the plant step, not the hold)."""
    steps = int(round(horizon / dt))
    every = int(round(1e-3 / dt))
    x = np.zeros(6)
    out = [x]
    for k in range(steps):
        x = plant.step(Q0, x, torque((k + 0.5) * dt), np.zeros(6), dt)
        if (k + 1) % every == 0:
            out.append(x)
    return np.array(out)


@pytest.fixture(scope="module")
def reference_motion():
    plant = nlhinf.Plant(friction=DEFAULT)
    t = DT * np.arange(int(round(HORIZON / DT)) + 1)
    sol = solve_ivp(
        lambda tt, s: ref.plant_rhs(plant, Q0, s, torque(tt), np.zeros(6)),
        (0.0, HORIZON),
        np.zeros(6),
        method="LSODA",
        rtol=1e-10,
        atol=np.array([1e-12] * 4 + [1e-16] * 2),
        t_eval=t,
    )
    assert sol.success
    return plant, sol.y.T


def test_stiff_lugre_step_matches_a_stiff_reference(reference_motion):
    # σ0 = 1e5 at dt = 1 ms over 3 s of stick-slip: measured errors 6e-6 / 2.5e-5 rad in q,
    # 3e-5 / 1.7e-4 rad/s in v and 0.08 N m in the bristle force σ0 z (around the stick-slip
    # transitions); asserted with a margin of about 4.
    plant, want = reference_motion
    got = core_run(plant, DT)
    err = np.abs(got - want)
    s0 = np.array(DEFAULT.sigma0)
    assert np.max(err[:, 0:2]) < 1e-4  # positions [rad]
    assert np.max(err[:, 2:4]) < 1e-3  # velocities [rad/s]
    assert np.max(s0 * err[:, 4:6]) < 0.3  # bristle force σ0 z [N m] (FS = 6 and 1.5 N m)
    # the motion both slides and sticks
    v = want[:, 2:4]
    vs = np.array(DEFAULT.vs)
    assert np.max(np.abs(v[:, 0])) > 100 * vs[0] and np.max(np.abs(v[:, 1])) > 10 * vs[1]
    assert np.mean(np.abs(v[:, 1]) < 0.1 * vs[1]) > 0.3 and np.mean(np.abs(v[:, 0]) < 0.1 * vs[0]) > 0.005
    assert np.max(np.abs(want[:, 0])) > 0.5
    # and the error shrinks with the step (at least twice for half the step; measured 3.6–5.5)
    half = core_run(plant, DT / 2)
    assert np.max(np.abs(half - want)[:, 0:2]) < np.max(err[:, 0:2]) / 2


def test_plain_rk4_on_the_full_state_is_unstable_at_1ms(reference_motion):
    # Why the split step exists: classic RK4 on (e, v, z) (the oracle's plant_rk4_step) leaves its
    # stability region as soon as the joints slide — the bristle decay a = σ0|v|/g(v) times dt is far
    # beyond 2.785 along the motion — and the state blows up within the 3 s the core follows.
    plant, want = reference_motion
    a_dt = np.max(lugre.decay(DEFAULT, want[:, 2:4]) * DT)
    assert a_dt > 10 * RK4_REAL_AXIS_LIMIT
    x = np.zeros(6)
    blew_up = None
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(int(round(HORIZON / DT))):
            x = ref.plant_rk4_step(plant, Q0, x, torque((k + 0.5) * DT), np.zeros(6), DT)
            if not np.all(np.abs(x) < 1e6):
                blew_up = k
                break
    assert blew_up is not None, "plain RK4 stayed bounded"
    # it went while the reference was sliding, with the stiffness far beyond RK4's reach
    k = blew_up
    assert np.max(lugre.decay(DEFAULT, want[k - 50 : k + 1, 2:4]) * DT) > RK4_REAL_AXIS_LIMIT
    # and plain RK4 is fine where the bristles are soft (σ0 = 100): the stiffness is the cause
    soft = nlhinf.Plant(friction=nlhinf.LuGreFriction(sigma0=(100.0, 100.0), sigma1=(10.0, 10.0)))
    x = np.zeros(6)
    for k in range(1000):
        x = ref.plant_rk4_step(soft, Q0, x, torque((k + 0.5) * DT), np.zeros(6), DT)
    assert np.all(np.abs(x) < 10)


# ------------------------------------------------------------------------------ (b) sticking

FLAT_ARM = nlhinf.TwoLinkArm(g1=0.0, g2=0.0)  # no gravity: a torque below FC meets only friction


def push(sigma1, fraction, ramp, horizon=3.0):
    """A joint at rest (no gravity) under τ = fraction·FC per joint, ramped linearly over `ramp`
    seconds (0: a sudden step) and then held; the core's plant step at 1 ms. Returns the final
    displacement and the largest speed."""
    fr = nlhinf.LuGreFriction(sigma1=(sigma1, sigma1))
    plant = nlhinf.Plant(arm=FLAT_ARM, friction=fr)
    tau_end = fraction * np.array(fr.fc)
    x = np.zeros(6)
    v_max = np.zeros(2)
    for k in range(int(round(horizon / DT))):
        t = (k + 0.5) * DT
        tau = tau_end * (min(t / ramp, 1.0) if ramp > 0 else 1.0)
        x = plant.step(Q0, x, tau, np.zeros(6), DT)
        v_max = np.maximum(v_max, np.abs(x[2:4]))
    return x[0:2], v_max, x[2:4], plant, tau_end


def quasi_static_displacement(tau):
    """The displacement of a slow push to τ < FS, by hand. With v ≪ vs (g = FS) and the force in
    balance with the bristles (σ0 z = τ; inertia, σ1 ż, σ2 v negligible), dz = (1 − σ0 z/FS) dq
    for v > 0, so q = −(FS/σ0) ln(1 − τ/FS): a little more than the elastic τ/σ0."""
    fs, s0 = np.array(DEFAULT.fs), np.array(DEFAULT.sigma0)
    return -(fs / s0) * np.log1p(-tau / fs)


def test_slow_push_below_coulomb_moves_only_the_bristles():
    # τ = FC/2 ramped over 2 s and held 1 s: the displacement is the quasi-static value within 5 %
    # (measured 1.1 %), i.e. between 1 and 1.5 times τ/σ0 (~3e-5 rad), and the joint never slides
    # (speeds below vs/10).
    dq, v_max, v_end, plant, tau = push(316.0, 0.5, ramp=2.0)
    expected = quasi_static_displacement(tau)
    elastic = tau / np.array(DEFAULT.sigma0)
    np.testing.assert_allclose(dq, expected, rtol=0.05)
    assert np.all(dq >= elastic) and np.all(dq <= 1.5 * elastic)
    assert np.all(v_max < 0.1 * np.array(DEFAULT.vs))
    assert np.all(np.abs(v_end) < 1e-6)  # at rest again after the hold


def test_sudden_step_with_light_bristle_damping_slips_briefly():
    # The same force applied at once: the bristles overshoot towards the Stribeck level and let the
    # joint slip, and with light σ1 it keeps creeping while the bristles ring (LuGre's drift) before
    # it sticks again — further the lighter σ1. Recorded qualitatively only (measured at 0.8 FC
    # after 3 s: 1.7 / 4.3 / 12 times τ/σ0 for the ramp / σ1 = 316 / σ1 = 10 on joint 1; 1.5 / 2.3
    # / 6.4 on joint 2); the asserted facts are orderings, each robust by a factor of 1.5 or more.
    ramp, *_ = push(316.0, 0.8, ramp=2.0)
    step_default, v_default, *_ = push(316.0, 0.8, ramp=0.0)
    step_light, v_light, v_end, plant, tau = push(10.0, 0.8, ramp=0.0)
    assert np.all(step_light > step_default) and np.all(step_default > ramp)
    assert np.all(step_light > quasi_static_displacement(tau))  # beyond what the bristles alone give
    assert np.all(v_light > v_default)
    assert np.all(np.abs(v_end) < 0.01 * np.array(DEFAULT.vs))  # it sticks again (τ < FC: no gross sliding)
    # the slip is physics, not the step rule: over the first 0.2 s the stiff reference agrees on the
    # displacement to 2 % (measured 0.4 %)
    early, *_ = push(10.0, 0.8, ramp=0.0, horizon=0.2)
    sol = solve_ivp(
        lambda t, s: ref.plant_rhs(plant, Q0, s, tau, np.zeros(6)),
        (0.0, 0.2),
        np.zeros(6),
        method="LSODA",
        rtol=1e-10,
        atol=np.array([1e-14] * 4 + [1e-16] * 2),
    )
    np.testing.assert_allclose(early, sol.y[0:2, -1], rtol=0.02)
    assert np.all(early > 3 * tau / np.array(DEFAULT.sigma0))


# ------------------------------------------------------------------------------ (c) energy


@pytest.mark.parametrize(
    "x0", [[1.0, -0.8, 0.0, 0.0, 0.0, 0.0], [0.3, 0.5, 1.0, -2.0, 0.0, 0.0]], ids=["released", "thrown"]
)
def test_unforced_plant_never_gains_energy_while_passive(x0):
    # τ = 0, w = 0, stiff bristles (σ0 = 1e5) with σ1 = 1, so σ1|v| ≤ 4 g(v) holds for |v| ≤ 4 FC
    # (asserted along the run): E = T + U + Σσ0 z²/2 (the core's Plant.stored_energy, checked
    # against the oracle) never increases over 5 s of the core's steps at 1 ms; allowance 1e-9 J
    # per step for round-off (measured: E decreases at every step, by at least 1.6e-11 J).
    fr = nlhinf.LuGreFriction(sigma1=(1.0, 1.0))
    plant = nlhinf.Plant(friction=fr)
    x = np.array(x0, dtype=float)
    E = [plant.stored_energy(Q0, x)]
    ratio, bristle = 0.0, 0.0
    v_hist = []
    for _ in range(5000):
        x = plant.step(Q0, x, np.zeros(2), np.zeros(6), DT)
        E.append(plant.stored_energy(Q0, x))
        v = x[2:4]
        ratio = max(ratio, float(np.max(np.array(fr.sigma1) * np.abs(v) / (4 * lugre.stribeck(fr, v)))))
        bristle = max(bristle, fr.stored_energy(x[4:6]))
        v_hist.append(v)
    E, v_hist = np.array(E), np.array(v_hist)
    assert ratio <= 1.0  # the passivity condition held along the run
    assert np.max(np.diff(E)) <= 1e-9
    assert E[-1] == pytest.approx(ref.storage(plant, Q0, x), rel=1e-13)
    # not vacuous: much is dissipated, the joints reverse, the bristles store energy on the way
    assert E[-1] < E[0] - 1.0
    assert np.all(np.any(np.diff(np.sign(v_hist), axis=0) != 0, axis=0))
    assert bristle > 1e-5


# ------------------------------------------------------------------------------ (d) the bristle update


def rel_err(a, b, scale):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)) / scale))


def test_advance_parity_with_the_oracle_over_all_decays():
    # LuGreFriction.advance against the oracle for decays x = a h from 0 through the small-x range
    # (x < 0.1, where a naive (1 − e^{−x})/x would cancel) to 1e8, relative to the size of the
    # update's terms (z ~ 1e-5 here, so an absolute 1e-12 would be no test): ≤ 1e-12.
    fr = DEFAULT
    rng = np.random.default_rng(31)
    h = 1e-3
    worst, xs = 0.0, []
    for v_mid in np.concatenate([[0.0, 1e-300, 1e-12], np.geomspace(1e-9, 1e3, 60)]):
        for sign in (1.0, -1.0):
            dv = rng.uniform(-0.5, 0.5, 2) * v_mid
            v0, v1 = sign * v_mid - dv, sign * v_mid + dv
            w2 = rng.uniform(-1e-4, 1e-4, 2)
            z0 = rng.uniform(-6e-5, 6e-5, 2)
            got = fr.advance(v0, v1, w2, h, z0)
            want = lugre.advance(fr, v0, v1, w2, h, z0)
            x = lugre.decay(fr, 0.5 * (v0 + v1)) * h
            scale = np.abs(np.exp(-x) * z0) + h * np.array([lugre.phi1(xi) for xi in x]) * np.abs(0.5 * (v0 + v1) + w2)
            worst = max(worst, rel_err(got, want, scale))
            xs.extend(x)
    assert worst <= 1e-12
    xs = np.array(xs)
    assert np.sum((xs > 0) & (xs < 0.1)) > 20 and np.sum(xs > 10) > 10 and np.any(xs == 0.0)


def test_advance_limits():
    h = 1e-3
    z0, w2 = np.array([3e-5, -2e-5]), np.array([1e-4, -3e-4])
    v0, v1 = np.array([0.02, -0.5]), np.array([0.04, -0.3])
    v_mid = 0.5 * (v0 + v1)
    # (w2 is a friction force rate: z sees w2/σ0)
    # a → 0 (σ0 → 0): the trapezoid z + h (v0 + v1)/2 + h w2/σ0 (error O(x) ~ 1e-12 relative here)
    soft = nlhinf.LuGreFriction(sigma0=(1e-12, 1e-12))
    np.testing.assert_allclose(soft.advance(v0, v1, w2, h, z0), z0 + h * v_mid + h * w2 / 1e-12, rtol=1e-11)
    # a = 0 exactly at a mid-point velocity 0 (a reversal symmetric in the step): z + h w2/σ0
    sigma0 = np.array(DEFAULT.sigma0)
    np.testing.assert_allclose(DEFAULT.advance(v0, -v0, w2, h, z0), z0 + h * w2 / sigma0, rtol=1e-15)
    # a → ∞ (σ0 = 1e12, x ~ 1e10): the quasi-static deflection (v̄ + w2/σ0)/a(v̄) = sign(v̄) g(v̄)/σ0 + w2/(σ0 a)
    stiff = nlhinf.LuGreFriction(sigma0=(1e12, 1e12))
    a = lugre.decay(stiff, v_mid)
    expected = np.sign(v_mid) * lugre.stribeck(stiff, v_mid) / 1e12 + w2 / 1e12 / a
    np.testing.assert_allclose(stiff.advance(v0, v1, w2, h, z0), expected, rtol=1e-12)
    np.testing.assert_allclose(stiff.advance(v0, v1, w2, h, z0), (v_mid + w2 / 1e12) / a, rtol=1e-12)


def test_advance_is_exact_for_sliding_and_stays_within_the_bristle_bound():
    # For w2 = 0, |v| ≫ vs (g = FC) and v linear without a sign change, the bristle equation is
    # solved exactly: z = sζ + (z0 − sζ) exp(−Δs/ζ), ζ = FC/σ0, Δs = h|v̄| (by hand, 1e-13) — which
    # is why the update holds the mid-point velocity. And it is a convex combination of z0 and
    # sign(v̄) g(v̄)/σ0, so it never leaves the bristle bound |z| ≤ g/σ0 (any decay, any step).
    fr = DEFAULT
    s0, fc = np.array(fr.sigma0), np.array(fr.fc)
    rng = np.random.default_rng(32)
    for _ in range(200):
        sign = rng.choice([-1.0, 1.0], 2)
        v0, v1 = sign * rng.uniform(0.5, 3.0, 2), sign * rng.uniform(0.5, 3.0, 2)
        h = 10 ** rng.uniform(-6, -2)
        z0 = rng.uniform(-1, 1, 2) * fc / s0
        zeta = fc / s0
        by_hand = sign * zeta + (z0 - sign * zeta) * np.exp(-h * np.abs(0.5 * (v0 + v1)) / zeta)
        got = fr.advance(v0, v1, np.zeros(2), h, z0)
        np.testing.assert_allclose(got, by_hand, rtol=1e-13, atol=1e-13 * float(np.max(zeta)))
        # any velocities, including reversals and the Stribeck range
        v0, v1 = rng.normal(scale=0.05, size=2), rng.normal(scale=0.05, size=2)
        bound = lugre.stribeck(fr, 0.5 * (v0 + v1)) / s0
        z0 = rng.uniform(-1, 1, 2) * bound
        assert np.all(np.abs(fr.advance(v0, v1, np.zeros(2), h, z0)) <= bound * (1 + 1e-15))


def test_advance_checks_its_arguments():
    with pytest.raises(ValueError, match="h"):
        DEFAULT.advance([0, 0], [0, 0], [0, 0], 0.0, [0, 0])
    with pytest.raises(ValueError, match="z"):
        DEFAULT.advance([0, 0], [0, 0], [0, 0], 1e-3, [0, 0, 0])
    with pytest.raises(ValueError, match="v0"):
        DEFAULT.advance([math.nan, 0], [0, 0], [0, 0], 1e-3, [0, 0])
