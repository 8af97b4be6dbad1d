"""Parity of the C++ core with the plain-numpy oracle (tests/oracle), to 1e-12 relative.

The oracle is written independently from the formulation and the model definitions; both sides
implement the same algorithms, so they may differ only by floating-point rounding. Relative
means: max |core − oracle| ≤ 1e-12 · max(1, max |oracle|) (conftest.close), except for the
LuGre bristle state z (~1e-5 rad), which is compared relative to its own size.
"""

import numpy as np
import pytest

import nlhinf
from conftest import Q_D, RTOL, SOFT_LUGRE, close, lugre_plant, spd_matrix
from oracle import reference as ref

DAHL_PLANTS = [nlhinf.Plant(), nlhinf.Plant().varied("random", seed=7), nlhinf.Plant().varied("-5%")]
LUGRE_PLANTS = [lugre_plant(), lugre_plant().varied("random", seed=3), lugre_plant(**SOFT_LUGRE)]
PLANTS = DAHL_PLANTS + LUGRE_PLANTS
IDS = ["dahl-paper", "dahl-random", "dahl-minus5", "lugre-default", "lugre-random", "lugre-soft"]

rng = np.random.default_rng(2024)
# (q, v, s, w): absolute positions, velocities, a friction state of the Dahl scale (N m), w.
SAMPLES = [
    (rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 2), rng.uniform(-1, 1, 6)) for _ in range(20)
]
# velocities in the sticking range too (|v| of the order of the Stribeck speed 0.01 rad/s)
SAMPLES += [(q, 0.01 * v, s, w) for q, v, s, w in SAMPLES[:8]]


def friction_state(plant, s):
    """A friction state of the model's scale: Dahl Fd ~ N m; LuGre z ~ FC/σ0."""
    if ref.is_lugre(plant.friction):
        return s / 5.0 * np.array(plant.friction.fc) / np.array(plant.friction.sigma0)
    return s


def z_close(a, b, rtol=RTOL):
    """Relative agreement of quantities of any size (the LuGre z, small rates and energies):
    max |a − b| ≤ rtol · max |b|."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and float(np.max(np.abs(a - b))) <= rtol * float(np.max(np.abs(b)))


@pytest.mark.parametrize("plant", PLANTS, ids=IDS)
def test_arm_and_friction_parity(plant):
    arm, fr = plant.arm, plant.friction
    for q, v, s, w in SAMPLES:
        s = friction_state(plant, s)
        assert close(arm.mass(q), ref.mass_matrix(arm, q))
        assert close(arm.coriolis(q, v), ref.coriolis_matrix(arm, q, v))
        assert close(arm.bias(q, v), ref.coriolis_matrix(arm, q, v) @ v + ref.gravity(arm, q))
        assert close(arm.gravity(q), ref.gravity(arm, q))
        assert close(arm.gravity_jacobian(q), ref.gravity_jacobian(arm, q))
        assert close(arm.potential_energy(q), ref.potential_energy(arm, q))
        s_dot, F = fr.evaluate(v, s, w[4:])
        assert z_close(F, ref.friction_torque(fr, v, s, w[4:]))
        assert z_close(s_dot, ref.friction_rate(fr, v, s, w[4:]))
        assert z_close(fr.stored_energy(s), ref.friction_storage(fr, s))  # LuGre: ~1e-4 J
        assert close(
            plant.stored_energy(Q_D, np.concatenate([q - Q_D, v, s])),
            ref.storage(plant, Q_D, np.concatenate([q - Q_D, v, s])),
        )


@pytest.mark.parametrize("plant", PLANTS, ids=IDS)
def test_plant_rhs_and_one_step_parity(plant):
    for q, v, s, w in SAMPLES:
        x = np.concatenate([q - Q_D, v, friction_state(plant, s)])
        tau = ref.gravity(plant.arm, Q_D) + w[2:4] * 10
        assert close(plant.rhs(Q_D, x, tau, w), ref.plant_rhs(plant, Q_D, x, tau, w))
        for dt in (1e-3, 2e-3):
            got, want = plant.step(Q_D, x, tau, w, dt), ref.plant_step(plant, Q_D, x, tau, w, dt)
            assert close(got[:4], want[:4])
            assert z_close(got[4:], want[4:]) if ref.is_lugre(plant.friction) else close(got[4:], want[4:])


def test_lugre_step_is_plain_rk4_only_where_no_joint_slides_fast():
    # The two step rules of the oracle differ for a LuGre joint that slides fast (a(v)·dt > 1:
    # so the parity above pins the split step, not RK4) and coincide for Dahl, for soft bristles
    # and for stiff bristles that stick (here: at rest, unloaded bristles, gravity held, so that
    # not even the end velocity the first stage predicts slides).
    q, v, s, w = SAMPLES[0]
    stiff = LUGRE_PLANTS[0]
    assert np.max(ref.lugre.decay(stiff.friction, v)) * 1e-3 > ref.EXPLICIT_DECAY  # the premise
    held = ref.gravity(stiff.arm, q)
    for plant, v_case, s_case, tau, w_case, same in (
        (DAHL_PLANTS[0], v, s, np.zeros(2), w, True),
        (stiff, v, s, np.zeros(2), w, False),
        (LUGRE_PLANTS[2], v, s, np.zeros(2), w, True),
        (stiff, np.array([1e-9, -1e-9]), np.zeros(2), held, np.zeros(6), True),
    ):
        x = np.concatenate([q - Q_D, v_case, friction_state(plant, s_case)])
        a = ref.plant_step(plant, Q_D, x, tau, w_case, 1e-3)
        b = ref.plant_rk4_step(plant, Q_D, x, tau, w_case, 1e-3)
        assert np.array_equal(a, b) == same


def _regulator_cases():
    """(nominal, γ, P, Z): Dahl and LuGre nominal models, γ near 1 (γ⁻² terms of order one) and large."""
    P, Z = spd_matrix(1, scale=3.0), spd_matrix(2, scale=2.0)
    cases = []
    for nominal in (DAHL_PLANTS[0], lugre_plant(**SOFT_LUGRE), LUGRE_PLANTS[0]):
        for gamma in (0.9, 1.1, 7.0, 350.0):
            cases.append((nominal, gamma, P, Z))
    return cases


@pytest.mark.parametrize(
    "nominal, gamma, P, Z",
    _regulator_cases(),
    ids=[f"{f}-gamma{g}" for f in ("dahl", "lugre-soft", "lugre-default") for g in (0.9, 1.1, 7, 350)],
)
def test_regulator_rhs_control_and_step_parity(nominal, gamma, P, Z):
    reg = nlhinf.HinfRegulator.from_matrices(nominal, Q_D, P, Z, gamma)
    # The observer carries the nominal friction: with the stiff default LuGre bristles (decay
    # rates up to ~1e5 1/s at these speeds) one RK4 step is stable only for a tiny period.
    dt = 1e-6 if nominal.friction == LUGRE_PLANTS[0].friction else 2e-3
    worst_seen = 0.0
    for q, v, s, w in SAMPLES:
        xi = np.concatenate([0.3 * (q - Q_D), v, friction_state(nominal, s)])
        assert np.all(xi != 0.0)
        y = q + w[:2]
        assert close(reg.rhs(xi, y), ref.regulator_rhs(nominal, Q_D, P, Z, gamma, xi, y))
        assert close(reg.control(xi), ref.regulator_control(nominal, Q_D, P, xi))
        reg.set_state(xi)
        tau = reg.step(y, dt)
        tau_ref, xi_ref = ref.regulator_step(nominal, Q_D, P, Z, gamma, xi, y, dt)
        assert close(tau, tau_ref)
        assert close(reg.state[:4], xi_ref[:4])
        assert (
            z_close(reg.state[4:], xi_ref[4:]) if ref.is_lugre(nominal.friction) else close(reg.state[4:], xi_ref[4:])
        )
        worst_seen = max(
            worst_seen,
            np.max(
                np.abs(
                    ref.regulator_worst_case(nominal, Q_D, P, gamma, xi)[2:]
                    - ref.regulator_worst_case(nominal, Q_D, P, 1e8, xi)[2:]
                )
            ),
        )
    if gamma < 2:  # the γ⁻² part of the worst case is of order one here, so parity checks it
        assert worst_seen > 1.0


def test_regulator_lugre_d_term_matters():
    # For a LuGre nominal model the w2 column of g1 reaches v̇ through −M⁻¹σ1/σ0: the oracle's rhs
    # with that block differs from one without it (so the parity above pins the D term). The soft
    # model's σ1/σ0 = 0.15, 0.2 makes it of order 0.01 here (0.04 measured), well above rounding.
    nominal = lugre_plant(**SOFT_LUGRE)
    P = spd_matrix(1, scale=3.0)
    xi = np.concatenate([[0.05, -0.1], [0.3, -0.2], [1e-3, -2e-3]])
    g1, g2 = ref.input_matrices(nominal, Q_D, xi)
    g1_dahl_like = g1.copy()
    g1_dahl_like[2:4, 4:6] = 0.0
    s = P @ xi
    with_d = (1.1**-2) * g1 @ g1.T @ s
    without_d = (1.1**-2) * g1_dahl_like @ g1_dahl_like.T @ s
    assert np.max(np.abs(with_d - without_d)) > 1e-2
    np.testing.assert_allclose(
        ref.regulator_worst_case(nominal, Q_D, P, 1.1, xi), with_d - g2 @ g2.T @ s, rtol=1e-12, atol=1e-12
    )


@pytest.mark.parametrize(
    "true_plant, nominal",
    [
        (DAHL_PLANTS[0].varied("+5%"), DAHL_PLANTS[0]),
        (LUGRE_PLANTS[0], DAHL_PLANTS[0]),
        (LUGRE_PLANTS[2].varied("-5%"), LUGRE_PLANTS[2]),
    ],
    ids=["dahl-on-dahl", "dahl-design-on-lugre", "lugre-on-lugre"],
)
def test_closed_loop_rhs_parity(true_plant, nominal):
    # The continuous closed loop (plant + regulator, τ = G_nominal(q_d) + u(ξ), y = q + w0) composed
    # from the core's plant rhs and regulator rhs/control, against the oracle's closed_loop_rhs.
    P, Z = spd_matrix(1, scale=3.0), spd_matrix(2, scale=2.0)
    reg = nlhinf.HinfRegulator.from_matrices(nominal, Q_D, P, Z, 350.0)
    for q, v, s, w in SAMPLES:
        x = np.concatenate([q - Q_D, v, friction_state(true_plant, s)])
        xi = np.concatenate([0.5 * (q - Q_D), 0.9 * v, 1.1 * friction_state(nominal, s)])
        tau = reg.equilibrium_torque + reg.control(xi)
        got = np.concatenate([true_plant.rhs(Q_D, x, tau, w), reg.rhs(xi, q + w[:2])])
        assert close(got, ref.closed_loop_rhs(true_plant, nominal, Q_D, P, Z, 350.0, np.concatenate([x, xi]), w))


@pytest.mark.parametrize("plant", [DAHL_PLANTS[0], LUGRE_PLANTS[0]], ids=["dahl", "lugre"])
def test_pd_gravity_step_parity(plant):
    kp, kd, tf, limit = np.array([120.0, 40.0]), np.array([2.0, 0.4]), np.array([0.05, 0.1]), np.array([15.0, 4.0])
    pd = nlhinf.PDGravity(plant, Q_D, kp=kp, kd=kd, tf=tf, torque_limit=limit)
    oracle = ref.PDGravityController(plant.arm, Q_D, kp, kd, tf, limit)
    ys = [Q_D + 0.02 * q for q, *_ in SAMPLES]
    oracle.reset(ys[0])
    clipped = 0
    for y in ys:
        tau = pd.step(y, 1e-3)
        want = oracle.step(y, 1e-3)
        assert close(tau, want)
        assert close(pd.state, oracle.state)
        clipped += int(np.any(np.abs(want) == limit))
    assert 0 < clipped < len(ys)  # both the clipped and the linear branch are exercised


LIMIT = np.array(
    [14.0, 10.0]
)  # torque limits of the PD loop: it saturates at first (|τ| ≤ G(q_d) + 5 is enough to hold q_d)


@pytest.fixture(scope="module")
def long_loops():
    """The closed loops, computed once: name -> (core result, oracle result, steps)."""
    dt = 1e-3
    t = np.arange(20000) * dt
    per_step = 0.1 * np.column_stack([np.sin((k + 1) * t) for k in range(6)])
    # For LuGre, w2 disturbs the bristle rate ż, whose physical scale is FC/σ0 per second
    # (~1e-5 rad/s): 0.1 rad/s would push σ0 z far beyond the static level FS. Scaled so, and
    # with 1 mrad of sensor noise w0.
    per_step_lugre = per_step * np.repeat([1e-2, 1.0, 1e-4], 2)
    P, Z = spd_matrix(3, scale=4.0), spd_matrix(4, scale=2.0)
    nominal = nlhinf.Plant()
    x0 = np.concatenate([-Q_D, np.zeros(4)])  # the paper's start, q(0) = 0
    cases = {
        # H∞ regulator on its Dahl nominal model (paper case 1), every step, 20 s
        "hinf-dahl-ce1": (nominal, "hinf", 1, None, 20.0),
        # the same regulator on a +5 % Dahl plant, a constant disturbance, every 4th step (5 s:
        # the constant row is the per-step path below with one row)
        "hinf-dahl-ce4-constant": (nominal.varied("+5%"), "hinf", 4, np.full(6, 0.1), 5.0),
        # ... and a per-step disturbance array, every 2nd step, 20 s
        "hinf-dahl-ce2-per-step": (nominal.varied("+5%"), "hinf", 2, per_step, 20.0),
        # PD + gravity on the stiff default LuGre plant with torque limits, every 2nd step, 20 s
        "pd-lugre-ce2-per-step": (
            nlhinf.Plant(friction=nlhinf.LuGreFriction(), torque_limit=LIMIT),
            "pd",
            2,
            per_step_lugre,
            20.0,
        ),
    }
    loops = {}
    for name, (true_plant, kind, ce, w, horizon) in cases.items():
        steps = int(round(horizon / dt))
        if w is not None and w.ndim == 2:
            w = w[:steps]
        if kind == "hinf":
            ctrl = nlhinf.HinfRegulator.from_matrices(nominal, Q_D, P, Z, 350.0)
            oracle = ref.HinfController(nominal, Q_D, P, Z, 350.0)
        else:
            ctrl = nlhinf.PDGravity(true_plant, Q_D, kp=(150.0, 40.0), kd=(30.0, 3.0), tf=0.01)
            oracle = ref.PDGravityController(true_plant.arm, Q_D, (150.0, 40.0), (30.0, 3.0), 0.01, LIMIT)
        got = nlhinf.simulate(true_plant, ctrl, horizon=horizon, dt=dt, control_every=ce, disturbance=w)
        want = ref.simulate(true_plant, oracle, x0, dt, steps, control_every=ce, disturbance=w, rho=1.45)
        loops[name] = (got, want, steps)
    return loops


@pytest.mark.parametrize(
    "name", ["hinf-dahl-ce1", "hinf-dahl-ce4-constant", "hinf-dahl-ce2-per-step", "pd-lugre-ce2-per-step"]
)
def test_closed_loop_trajectory_parity_20s(long_loops, name):
    """A whole 20 s closed loop (5 s for the constant disturbance; the paper's start, q(0) = 0)
    agrees to 1e-12 relative."""
    got, want, steps = long_loops[name]
    assert got.t.shape == (steps + 1,)
    assert close(got.t, want["t"])
    assert close(got.x[:, :4], want["x"][:, :4])
    if got.friction_state == "z":
        assert z_close(got.s, want["x"][:, 4:])
    else:
        assert close(got.s, want["x"][:, 4:])
    assert close(got.controller_state, want["c"])  # ξ of a Dahl nominal or the PD filter state y_f
    assert close(got.u, want["u"])
    assert close(got.tau, want["tau"])
    assert close(got.performance_output(1.45), want["z"])  # z = [u; ρ e] (28)
    # the loop really moved: parity of a trajectory that stays put would prove little
    assert np.max(np.abs(got.v)) > 1e-3
    if name.startswith("pd"):
        # the PD loop saturates at first and both sticks and slides
        assert np.all(np.any(np.abs(got.tau) == LIMIT, axis=0))
        assert np.mean(np.abs(got.v[:, 1]) < 1e-3) > 0.1 and np.max(np.abs(got.v)) > 0.1
