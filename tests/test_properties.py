"""Property-based tests (hypothesis): parity and physics on random valid plants, simulation
inputs (disturbance sampling, parameter variations), and clean exceptions (never a crash or a
NaN) for random invalid input.

Strategies reject invalid draws with ``assume`` (never a substitute plant), and bound the
conditioning where the numerics need it, saying why next to the bound.
"""

import math
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import nlhinf
from conftest import HANG_GUARD, Q_D, spd_matrix
from nlhinf import _core
from oracle import reference as ref

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
finite = st.floats(-3.0, 3.0, allow_nan=False)
DT = 1e-3


def mass_eigen_bounds(arm):
    """(λ_min, λ_max) of M(q) over all q. M depends on q only through c = cos q2 ∈ [−1, 1]; the
    extremes are taken over a grid of 401 values of c (the bounds below keep a wide margin)."""
    c = np.linspace(-1.0, 1.0, 401)
    a11, a12, a22 = arm.m11 + 2 * arm.b * c, arm.m12 + arm.b * c, arm.m22
    mean, radius = (a11 + a22) / 2, np.sqrt(((a11 - a22) / 2) ** 2 + a12**2)
    return float(np.min(mean - radius)), float(np.max(mean + radius))


@st.composite
def plants(draw, friction="dahl", max_cond=None):
    """Random valid plants: every coefficient of Plant.coefficients() within a factor 0.3–3 of the
    default (the coupling b: a factor in (0, 1]), drawn independently. Draws the core refuses (M(q) not positive
    definite for some q) are rejected with assume, never replaced. For LuGre the static level FS
    is drawn at or above the Coulomb level FC (the model's rule), so those draws are all valid.

    max_cond: also reject plants whose M(q) has a condition number above it somewhere.
    """
    base = nlhinf.Plant() if friction == "dahl" else nlhinf.Plant(friction=nlhinf.LuGreFriction())
    names = list(base.coefficients())
    factors = {k: draw(st.floats(0.3, 3.0)) for k in names if not k.startswith("friction.fs")}
    factors["arm.b"] = draw(st.floats(0.0, 1.0, exclude_min=True))  # (b = 0 itself: see the examples)
    if friction == "lugre":
        coeffs = base.coefficients()
        for i in range(2):
            fc = coeffs[f"friction.fc[{i}]"] * factors[f"friction.fc[{i}]"]
            fs = coeffs[f"friction.fs[{i}]"]
            low = max(0.3, fc / fs)
            while fs * low < fc:  # (fc/fs)·fs may round below fc
                low = float(np.nextafter(low, np.inf))
            factors[f"friction.fs[{i}]"] = draw(st.floats(low, max(low, 3.0)))
    try:
        plant = base.scaled(factors)
    except nlhinf.ParameterError as exc:
        assume(exc.name != "arm")  # an arm the core refuses: reject the draw
        raise  # anything else is a bug in this strategy or the package
    if max_cond is not None:
        lo, hi = mass_eigen_bounds(plant.arm)
        assume(hi / lo <= max_cond)
    return plant


@st.composite
def states(draw, size):
    return np.array(draw(st.lists(finite, min_size=size, max_size=size)))


def scaled_state(plant, x):
    """x with the friction entries at the model's scale (LuGre z ~ FC/σ0 instead of N m)."""
    x = np.array(x, dtype=float)
    if ref.is_lugre(plant.friction):
        x[4:6] *= np.array(plant.friction.fc) / np.array(plant.friction.sigma0)
    return x


# Parity needs bounded conditioning: two correct solvers of M v̇ = r (the core's closed-form 2×2
# inverse, the oracle's LAPACK solve) differ by up to ~cond(M)·eps relative, so 1e-12 parity is
# only a fair demand for cond(M) ≤ 1e3 (1e3 · 2.2e-16 ≈ 2e-13). The strategy's range reaches
# cond(M) ~ 1e5 near its singular edge.
PARITY_PLANTS = st.one_of(plants("dahl", max_cond=1e3), plants("lugre", max_cond=1e3))


@SETTINGS
@given(PARITY_PLANTS, states(2), states(6), states(2), states(6))
@example(nlhinf.Plant(), Q_D, np.zeros(6), np.zeros(2), np.zeros(6))  # at rest at q_d
@example(
    nlhinf.Plant(friction=nlhinf.LuGreFriction()),
    Q_D,
    np.array([0.1, -0.2, 0.0, 0.0, 1.0, -1.0]),
    np.array([3.0, -3.0]),
    np.array([0.0, 0.0, 1.0, 1.0, 0.5, -0.5]),
)  # LuGre at v = 0 (the |v| kink)
@example(nlhinf.Plant(nlhinf.TwoLinkArm(b=0.0)), Q_D, np.full(6, 3.0), np.full(2, -3.0), np.full(6, 3.0))  # no coupling
def test_random_plants_keep_parity(plant, q_d, x, tau, w):
    x = scaled_state(plant, x)
    got, want = plant.rhs(q_d, x, tau, w), ref.plant_rhs(plant, q_d, x, tau, w)
    assert np.max(np.abs(got - want)) <= 1e-12 * max(1.0, np.max(np.abs(want)))
    step, step_ref = plant.step(q_d, x, tau, w, DT), ref.plant_step(plant, q_d, x, tau, w, DT)
    assert np.max(np.abs(step[:4] - step_ref[:4])) <= 1e-12 * max(1.0, np.max(np.abs(step_ref[:4])))
    assert np.max(np.abs(step[4:] - step_ref[4:])) <= 1e-12 * max(1e-300, np.max(np.abs(step_ref[4:])))
    q = q_d + x[:2]
    M = plant.arm.mass(q)
    assert np.allclose(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)


@SETTINGS
@given(st.one_of(plants("dahl"), plants("lugre")), states(2), states(2))
def test_random_plants_mdot_minus_2c_is_skew(plant, q, v):
    arm = plant.arm
    h = 1e-6
    Mdot = (arm.mass(q + h * v) - arm.mass(q - h * v)) / (2 * h)
    N = Mdot - 2 * arm.coriolis(q, v)
    assert np.max(np.abs(N + N.T)) < 1e-6 * max(1.0, np.max(np.abs(Mdot)))


def fastest_rate(plant, x):
    """An upper bound [1/s] of the fastest local rate of the unforced Dahl plant along the whole
    motion from x: viscous damping fv/λ_min, the stiffness of gravity and the Dahl spring
    √((|g1| + 2|g2| + σ1)/λ_min), the velocity-dependent Coriolis (2 b |v|/λ_min) and Dahl
    (σ1 |v|/FC) terms, with |v| bounded by the energy, ½ λ_min |v|² ≤ E(x) − min U."""
    arm, fr = plant.arm, plant.friction
    lam, _ = mass_eigen_bounds(arm)
    u_min = -abs(arm.g1) - abs(arm.g2)
    v_max = math.sqrt(2.0 * max(plant.stored_energy(Q_D, x) - u_min, 0.0) / lam)
    stiffness = abs(arm.g1) + 2 * abs(arm.g2) + max(fr.sigma1)
    return (
        max(fr.fv) / lam
        + math.sqrt(stiffness / lam)
        + 2 * abs(arm.b) * v_max / lam
        + max(np.array(fr.sigma1) / np.array(fr.fc)) * v_max
    )


@st.composite
def rk4_cases(draw):
    """(plant, x0) for the energy property: a random valid Dahl plant and start whose fastest
    rate keeps classic RK4 at dt = 1 ms well inside its stability region (dt·rate ≤ 1; RK4's
    region reaches 2.8 on both axes). Why the bound: the property is about the plant, but it is
    checked on the RK4 trajectory, and a valid but nearly singular M(q) (hypothesis found det M ≈
    9e-4, λ_min ≈ 2e-4) makes the plant so stiff that RK4 at 1 ms amplifies — 'energy growth' that
    is the integrator's, not the physics' (see the test below on that plant)."""
    plant = draw(plants("dahl"))
    x = draw(states(6))
    assume(DT * fastest_rate(plant, x) <= 1.0)
    return plant, x


def flaky_plant():
    """The valid plant with det M(q) = 9e-4 at cos q2 = 1 that made the old energy test flaky."""
    base = nlhinf.Plant()
    a = base.arm
    m11, b, m12 = 0.3 * a.m11, a.b, 0.5 * a.m12
    m22 = (m12 + b) ** 2 / (m11 + 2 * b) + 9e-4 / (m11 + 2 * b)  # det at c = 1 is 9e-4
    return nlhinf.Plant(arm=nlhinf.TwoLinkArm(m11=m11, m12=m12, m22=m22, b=b, g1=a.g1, g2=a.g2))


def energy_never_grows(plant, x, dt, steps):
    E = plant.stored_energy(Q_D, x)
    for _ in range(steps):
        x = plant.step(Q_D, x, np.zeros(2), np.zeros(6), dt)
        if not np.all(np.abs(x) < 1e6):
            return False
        E_next = plant.stored_energy(Q_D, x)
        if not E_next <= E + 1e-9 * max(1.0, abs(E)):
            return False
        E = E_next
    return True


@settings(max_examples=25, deadline=None)
@given(rk4_cases())
@example((nlhinf.Plant(), np.array([-0.1, -0.3, 0.0, 0.0, 4.0, 0.9])))  # hanging, Dahl springs loaded
@example((nlhinf.Plant(nlhinf.TwoLinkArm(b=0.0)), np.array([3.0, -3.0, 3.0, -3.0, 3.0, -3.0])))  # no coupling
@example(
    (nlhinf.Plant(friction=nlhinf.DahlFriction(fv=(0.0, 0.0))), np.array([1.0, 0.5, 2.0, -2.0, 0.0, 0.0]))
)  # no viscous loss
def test_random_plants_unforced_energy_never_grows(case):
    plant, x = case
    assert energy_never_grows(plant, x, DT, 200)


def test_the_excluded_plant_is_an_integrator_limit_not_physics():
    # The plant the strategy above excludes: RK4 at 1 ms gains energy (or blows up) on it, while
    # at dt = 0.1 ms its energy never grows over the same 0.2 s. (The bound is conservative — it
    # allows for any velocity the energy permits — so it excludes dt = 0.1 ms here too.)
    plant = flaky_plant()
    lo, _ = mass_eigen_bounds(plant.arm)
    c = 1.0
    a11, a12 = plant.arm.m11 + 2 * plant.arm.b * c, plant.arm.m12 + plant.arm.b * c
    assert a11 * plant.arm.m22 - a12**2 == pytest.approx(9e-4, rel=1e-9) and lo < 3e-4
    x = np.array([0.5, -0.5, 1.0, 1.0, 1.0, -1.0])
    assert DT * fastest_rate(plant, x) > 1.0
    assert not energy_never_grows(plant, x, DT, 200)
    assert energy_never_grows(plant, x, 1e-4, 2000)


# ------------------------------------------------------------------------------ simulation inputs


def _small_loop():
    plant = nlhinf.Plant()
    return plant, nlhinf.PDGravity(plant, Q_D, kp=80.0, kd=10.0)


def test_callable_disturbance_of_the_wrong_shape_is_a_parameter_error_naming_the_time():
    # check.vector's ParameterError is re-raised with the sample time in its name (it used to be
    # rebuilt with the message alone, which ParameterError's constructor refused with a TypeError).
    plant, pd = _small_loop()
    with pytest.raises(nlhinf.ParameterError, match=r"disturbance\(t=0\)=.*shape \(6,\)") as info:
        nlhinf.simulate(plant, pd, horizon=0.01, dt=DT, disturbance=lambda t: np.zeros(5))
    assert info.value.name == "disturbance(t=0)"
    with pytest.raises(TypeError, match=r"disturbance\(t=0\)='x': must be a real numeric array of shape \(6,\)"):
        nlhinf.simulate(plant, pd, horizon=0.01, dt=DT, disturbance=lambda t: "x")
    with pytest.raises(TypeError, match=r"disturbance\(t=0\): .*takes 0 positional arguments"):
        nlhinf.simulate(plant, pd, horizon=0.01, dt=DT, disturbance=lambda: 0.0)


@settings(max_examples=20, deadline=None)
@given(
    amplitude=st.floats(1e-3, 0.5),
    omega=st.floats(5.0, 200.0),
    phase=st.floats(0.0, 2 * np.pi),
    control_every=st.integers(1, 3),
)
def test_callable_disturbance_is_sampled_at_the_start_of_each_step(amplitude, omega, phase, control_every):
    # w(t) given as a callable is sampled at t_k = k·dt and held on [t_k, t_{k+1}): the run equals the
    # run with the array of w(k·dt) given explicitly, bit for bit, and not the one sampled at t_{k+1}.
    plant, pd = _small_loop()
    steps, horizon = 60, 0.06
    w = lambda t: amplitude * np.sin(omega * t + phase + np.arange(6))  # noqa: E731
    rows = np.array([w(k * DT) for k in range(steps)])
    late = np.array([w((k + 1) * DT) for k in range(steps)])
    kw = dict(horizon=horizon, dt=DT, control_every=control_every, q0=(0.05, 0.1))
    by_callable = nlhinf.simulate(plant, pd, disturbance=w, **kw)
    by_array = nlhinf.simulate(plant, pd, disturbance=rows, **kw)
    for name in ("x", "controller_state", "u", "tau", "w"):
        assert np.array_equal(getattr(by_callable, name), getattr(by_array, name)), name
    np.testing.assert_array_equal(by_callable.w[:steps], rows)
    np.testing.assert_array_equal(by_callable.w[steps], rows[-1])  # the last row is held
    # the first measurement is y(0) = q(0) + w0(0): PD's filter starts there
    np.testing.assert_array_equal(by_callable.controller_state[0], Q_D + (np.array([0.05, 0.1]) - Q_D) + rows[0, :2])
    assert not np.array_equal(by_callable.x, nlhinf.simulate(plant, pd, disturbance=late, **kw).x)
    # the batch samples a callable the same way, shared or one per run
    batch = nlhinf.simulate_batch([plant, plant], pd, disturbances=w, **kw)
    per_run = nlhinf.simulate_batch([plant, plant], pd, disturbances=[w, rows], **kw)
    for result in (batch[0], batch[1], per_run[0], per_run[1]):
        assert np.array_equal(result.x, by_array.x) and np.array_equal(result.tau, by_array.tau)


@settings(max_examples=30, deadline=None)
@given(friction=st.sampled_from(["dahl", "lugre"]), seed=st.integers(0, 2**32 - 1), data=st.data())
@example(friction="dahl", seed=0, data=None)
def test_parameter_variations_coefficient_by_coefficient(friction, seed, data):
    # "+5%" multiplies every coefficient of Plant.coefficients() by exactly 1.05, "-5%" by 0.95
    # (and a given fraction f by 1 ± f); "random" multiplies each by its own factor in
    # [1 − f, 1 + f], the same for the same seed. (LuGre: f ≤ 0.09 keeps FS ≥ FC for every draw.)
    base = nlhinf.Plant() if friction == "dahl" else nlhinf.Plant(friction=nlhinf.LuGreFriction())
    f_max = 0.2 if friction == "dahl" else 0.09
    fraction = 0.05 if data is None else data.draw(st.floats(0.0, f_max), label="fraction")
    c = base.coefficients()
    names = list(c)
    assert all(v >= 0 for v in c.values())
    plus, minus = base.varied("+5%").coefficients(), base.varied("-5%").coefficients()
    assert list(plus) == names and list(minus) == names
    for k in names:
        assert plus[k] == c[k] * 1.05 and minus[k] == c[k] * 0.95, k
    up = base.varied("+5%", fraction=fraction).coefficients()
    down = base.varied("-5%", fraction=fraction).coefficients()
    rand = base.varied("random", seed=seed, fraction=fraction).coefficients()
    for k in names:
        assert up[k] == c[k] * (1.0 + fraction) and down[k] == c[k] * (1.0 - fraction), k
        assert c[k] * (1.0 - fraction) <= rand[k] <= c[k] * (1.0 + fraction), k
    assert base.varied("random", seed=seed, fraction=fraction).coefficients() == rand  # reproducible
    if fraction > 1e-3:
        ratios = {rand[k] / c[k] for k in names if c[k] != 0}
        assert len(ratios) > len(names) // 2  # each coefficient has its own factor
        other = base.varied("random", seed=(seed + 1) % 2**32, fraction=fraction).coefficients()
        assert other != rand
    # the true plant of a variation is what it says: its core computes with the varied values
    varied = base.varied("random", seed=seed, fraction=fraction)
    q = np.array([0.3, -0.7])
    np.testing.assert_allclose(varied.arm.mass(q), ref.mass_matrix(varied.arm, q), rtol=1e-15)


def test_random_variations_spread_over_the_range():
    # Over 40 seeds the factors of the paper plant fill [0.95, 1.05]: some in each outer fifth.
    c = nlhinf.Plant().coefficients()
    ratios = np.array(
        [[v / c[k] for k, v in nlhinf.Plant().varied("random", seed=s).coefficients().items()] for s in range(40)]
    )
    assert ratios.min() >= 0.95 and ratios.max() <= 1.05
    assert np.mean(ratios < 0.96) > 0.05 and np.mean(ratios > 1.04) > 0.05


# ------------------------------------------------------------------------------ invalid input


def bad_arrays(shape):
    good = np.ones(shape)
    cases = [
        np.full(shape, np.nan),
        np.full(shape, np.inf),
        np.full(shape, -np.inf),
        np.ones(shape[0] + 1),
        np.ones((2,) + shape),
        np.ones(shape, dtype=complex),
        np.ones(shape, dtype=bool),
        "abc",
        None,
        [[1, 2], [3]],
        object(),
    ]
    cases += [np.where(np.arange(good.size).reshape(shape) == k, np.nan, good) for k in range(good.size)][:2]
    return cases


LUGRE = nlhinf.LuGreFriction()


@pytest.mark.parametrize(
    "call, args, index, name",
    [
        (nlhinf.Plant().arm.mass, [np.zeros(2)], 0, "q"),
        (nlhinf.Plant().arm.gravity, [np.zeros(2)], 0, "q"),
        (nlhinf.Plant().arm.coriolis, [np.zeros(2), np.zeros(2)], 1, "v"),
        (nlhinf.Plant().rhs, [Q_D, np.zeros(6), np.zeros(2), np.zeros(6)], 1, "x"),
        (nlhinf.Plant().rhs, [Q_D, np.zeros(6), np.zeros(2), np.zeros(6)], 3, "w"),
        (nlhinf.Plant().step, [Q_D, np.zeros(6), np.zeros(2), np.zeros(6), 1e-3], 2, "tau"),
        (nlhinf.Plant().friction.evaluate, [np.zeros(2), np.zeros(2), np.zeros(2)], 2, "w2"),
        (LUGRE.evaluate, [np.zeros(2), np.zeros(2), np.zeros(2)], 1, "s"),
        (LUGRE.advance, [np.zeros(2), np.zeros(2), np.zeros(2), 1e-3, np.zeros(2)], 4, "z"),
    ],
    ids=[
        "mass",
        "gravity",
        "coriolis",
        "rhs-x",
        "rhs-w",
        "step-tau",
        "dahl-evaluate",
        "lugre-evaluate",
        "lugre-advance",
    ],
)
def test_bindings_reject_bad_arrays_cleanly(call, args, index, name):
    for bad in bad_arrays(np.shape(args[index])):
        values = list(args)
        values[index] = bad
        with pytest.raises((ValueError, TypeError)) as info:
            call(*values)
        assert name in str(info.value)


def test_bindings_accept_integer_fortran_and_strided_arrays():
    plant = nlhinf.Plant()
    x = np.arange(12, dtype=float)[::2] * 0.1  # non-contiguous view
    q_d = np.array([0, 0], dtype=np.int64)  # integers are converted
    expected = plant.rhs(np.zeros(2), np.ascontiguousarray(x), np.zeros(2), np.zeros(6))
    assert np.array_equal(plant.rhs(q_d, x, np.zeros(2, dtype=np.int32), np.zeros(6)), expected)
    P = np.asfortranarray(spd_matrix(5))
    reg = nlhinf.HinfRegulator.from_matrices(plant, Q_D, P, np.eye(6), 10)
    assert np.array_equal(reg.P, np.ascontiguousarray(P))


SCALAR_CORNERS = [0.0, -0.0, -1.0, -1e-300, 5e-324, 1e-150, 1e100, 1e150, 1e308, -1e300, math.nan, math.inf, -math.inf]


def scalar_rule(name, value):
    """Whether the package must accept the value (else refuse it naming the argument)."""
    if not math.isfinite(value) or value <= 0.0:
        return False
    if name == "gamma":
        return 1e-150 <= value <= 1e150  # γ² and γ⁻² representable
    if name == "rho":
        return value <= 1e100  # ρ² representable
    return True  # dt: any finite positive step


def with_corners(test):
    for v in SCALAR_CORNERS:
        test = example(value=v)(test)
    return test


@pytest.mark.parametrize("name", ["gamma", "rho", "dt"])
@settings(max_examples=40, deadline=None)
@given(value=st.floats())
@with_corners
def test_scalars_are_checked_by_their_rule(name, value):
    plant = nlhinf.Plant()
    accepted = scalar_rule(name, value)
    if name == "gamma":
        make = lambda: nlhinf.HinfRegulator.from_matrices(plant, Q_D, np.eye(6), np.eye(6), value)  # noqa: E731
    elif name == "rho":
        make = lambda: nlhinf.Problem(plant, Q_D, rho=value)  # noqa: E731
    else:
        reg = nlhinf.HinfRegulator.from_matrices(plant, Q_D, np.eye(6), np.eye(6), 10.0)
        pd = nlhinf.PDGravity(plant, Q_D, kp=10.0, kd=1.0)

        def make():
            if accepted and value > reg.rk4_dt_limit:  # RK4 would make a decaying mode grow (issue 19)
                with pytest.raises(nlhinf.ParameterError, match="dt.*RK4"):
                    reg.step(Q_D, value)
            else:
                reg.step(Q_D, value)  # ξ = 0 and y = q_d: an equilibrium for any step
            pd.step(Q_D, value)
            try:
                nlhinf.simulate(plant, pd, horizon=value, dt=value)  # one step
            except nlhinf.DivergenceError:
                pass  # a valid but absurd step (1e308 s) may diverge: that is reported, not a crash

    if accepted:
        make()
    else:
        with pytest.raises(ValueError, match=name):
            make()


FRICTION_RULES = {
    # (model, coefficient): rule for entry 0 given the defaults of the other entries
    ("dahl", "fv"): lambda v: v >= 0,
    ("dahl", "sigma1"): lambda v: v > 0,
    ("dahl", "fc"): lambda v: v > 0,
    ("lugre", "sigma0"): lambda v: v > 0,
    ("lugre", "sigma1"): lambda v: v >= 0,
    ("lugre", "sigma2"): lambda v: v >= 0,
    ("lugre", "fc"): lambda v: 0 < v <= 6.0,  # FC ≤ FS (the default FS[0] = 6)
    ("lugre", "fs"): lambda v: v >= 5.0,  # FS ≥ FC (the default FC[0] = 5)
    ("lugre", "vs"): lambda v: v > 0,
}


@pytest.mark.parametrize("model, name", list(FRICTION_RULES), ids=[f"{m}-{n}" for m, n in FRICTION_RULES])
@settings(max_examples=30, deadline=None)
@given(value=st.floats())
@with_corners
@example(value=5.0)
@example(value=6.0)
def test_friction_rules(model, name, value):
    cls = nlhinf.DahlFriction if model == "dahl" else nlhinf.LuGreFriction
    default = getattr(cls(), name)
    values = {name: (value, default[1])}
    allowed = math.isfinite(value) and FRICTION_RULES[(model, name)](value)
    if allowed:
        assert cls(**values).values()[name][0] == value
    else:
        # FC above FS (or FS below FC) is reported against fs, the rule that relates them
        expected = "fs" if model == "lugre" and name in ("fc", "fs") and math.isfinite(value) and value > 0 else name
        with pytest.raises(nlhinf.ParameterError) as info:
            cls(**values)
        assert info.value.name == expected and str(info.value).startswith(expected)


def test_asymmetric_or_wrong_shape_matrices_are_refused():
    A = np.eye(6)
    A[0, 1] = 1.0
    plant = nlhinf.Plant()
    for P, Z, word in (
        (A, np.eye(6), "P"),
        (np.eye(6), A, "Z"),
        (np.eye(5), np.eye(6), "P"),
        (np.eye(6), np.ones((6, 7)), "Z"),
    ):
        with pytest.raises(ValueError, match=word):
            nlhinf.HinfRegulator.from_matrices(plant, Q_D, P, Z, 10.0)
    # the C++ constructor checks too (for callers that bypass the Python layer)
    with pytest.raises(ValueError, match="symmetric"):
        _core.TwoLinkDahlHinfRegulator(nominal=plant._core, P=A, Z=np.eye(6), gamma=10.0, q_d=Q_D)


def test_simulation_arguments_are_checked():
    plant = nlhinf.Plant()
    reg = nlhinf.HinfRegulator.from_matrices(plant, Q_D, np.eye(6), np.eye(6), 10.0)
    with pytest.raises(ValueError, match="horizon"):
        nlhinf.simulate(plant, reg, horizon=1.0005, dt=1e-3)
    with pytest.raises(ValueError, match="control_every"):
        nlhinf.simulate(plant, reg, horizon=1.0, control_every=0)
    with pytest.raises(ValueError, match="disturbance"):
        nlhinf.simulate(plant, reg, horizon=1.0, disturbance=np.ones((10, 6)))
    with pytest.raises(ValueError, match="q0"):
        nlhinf.simulate(plant, reg, horizon=1.0, q0=[np.nan, 0.0])
    with pytest.raises(TypeError, match="plant"):
        nlhinf.simulate("paper", reg, horizon=1.0)
    with pytest.raises(TypeError, match="controller"):
        nlhinf.simulate(plant, "hinf", horizon=1.0)
    with pytest.raises(ValueError, match="q0"):  # huge but finite: outside the divergence bound
        nlhinf.simulate(plant, reg, horizon=1.0, q0=[1e300, 0.0])
    with pytest.raises(ValueError, match="controller_state0"):
        nlhinf.simulate(plant, reg, horizon=1.0, controller_state0=np.full(6, 1e7))
    with pytest.raises(ValueError, match="controller_state0"):
        nlhinf.simulate(plant, reg, horizon=1.0, controller_state0=np.zeros(5))


def test_divergence_stops_and_reports():
    plant = nlhinf.Plant()
    reg = nlhinf.HinfRegulator.from_matrices(plant, Q_D, -50 * np.eye(6), 5 * np.eye(6), 350.0)
    with pytest.raises(nlhinf.DivergenceError) as info:
        nlhinf.simulate(plant, reg, horizon=20.0, q0=(0.15, 0.3), state_bound=10.0)
    err = info.value
    assert 0 < err.time < 20 and err.component in {
        "e1",
        "e2",
        "v1",
        "v2",
        "F1",
        "F2",
        "xi_e1",
        "xi_e2",
        "xi_v1",
        "xi_v2",
        "xi_F1",
        "xi_F2",
    }
    assert np.all(np.isfinite(err.last_state)) and np.max(np.abs(err.last_state)) <= 10.0
    assert f"t = {err.time:g}" in str(err) and err.component in str(err)


def test_concurrent_simulations_match_serial():
    reg = nlhinf.HinfRegulator.from_matrices(
        nlhinf.Plant(), Q_D, spd_matrix(11, scale=3.0), spd_matrix(12, scale=2.0), 50.0
    )
    plants_ = [nlhinf.Plant().varied("random", seed=s) for s in range(8)]
    serial = [nlhinf.simulate(p, reg, horizon=2.0).x for p in plants_]
    barrier = threading.Barrier(4)

    def run(p):
        barrier.wait(timeout=HANG_GUARD) if threading.current_thread() is not threading.main_thread() else None
        return nlhinf.simulate(p, reg, horizon=2.0).x

    with ThreadPoolExecutor(max_workers=4) as pool:
        threaded = list(pool.map(run, plants_[:4])) + list(
            pool.map(lambda p: nlhinf.simulate(p, reg, horizon=2.0).x, plants_[4:])
        )
    for a, b in zip(serial, threaded):
        assert np.array_equal(a, b)
    assert np.array_equal(reg.state, np.zeros(6)), "simulate must not touch the caller's regulator"


# Random arrays of random shapes and dtypes, finite or not: every entry point either accepts
# them (right shape, real numbers — bool refused —, finite) and returns finite numbers, or
# raises ValueError/TypeError (or ControllerFault for a measurement beyond the state bound).
any_array = hnp.arrays(
    dtype=st.sampled_from([np.float64, np.float32, np.int64, np.int32, np.complex128, np.bool_]),
    shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=7),
    elements=None,
)


def _is_valid(a, shape):
    return (
        a.shape == shape and a.dtype.kind in "fiu" and bool(np.all(np.isfinite(a.astype(np.float64, casting="unsafe"))))
    )


@settings(max_examples=150, deadline=None)
@given(any_array, st.booleans())
@example(np.full(6, 1.2293388153503248e154), False)  # finite, but Plant.rhs overflows (found by CI)
def test_random_arrays_never_crash_the_core(a, fortran):
    a = np.asfortranarray(a) if fortran else a
    plant = nlhinf.Plant()
    reg = nlhinf.HinfRegulator.from_matrices(plant, Q_D, np.eye(6), np.eye(6), 10.0)
    pd = nlhinf.PDGravity(plant, Q_D, kp=10.0, kd=1.0)
    for call, shape in (
        (lambda: plant.arm.mass(a), (2,)),
        (lambda: plant.rhs(Q_D, a, np.zeros(2), np.zeros(6)), (6,)),
        (lambda: reg.step(a, 1e-3), (2,)),
        (lambda: reg.rhs(a, Q_D), (6,)),
        (lambda: pd.step(a, 1e-3), (2,)),
        (lambda: LUGRE.advance(a, a, a, 1e-3, a), (2,)),
    ):
        try:
            out = call()
        except (ValueError, TypeError) as refusal:
            if _is_valid(a, shape):  # valid but of no physical size: refused only because the arithmetic overflows
                assert isinstance(refusal, nlhinf.errors.ParameterError) and "overflows" in str(refusal)
                assert np.max(np.abs(a.astype(float))) > 1e6
            continue
        except nlhinf.ControllerFault:  # a measurement of the right shape that is not finite or beyond the bound
            assert a.shape == shape and a.dtype.kind in "fiu"
            assert not np.all(np.isfinite(a.astype(float))) or np.max(np.abs(a.astype(float))) > 1e6
            continue
        assert _is_valid(a, shape), f"accepted an invalid array {a!r}"
        if np.max(np.abs(a.astype(float))) < 1e6:
            assert np.all(np.isfinite(out))


@settings(max_examples=60, deadline=None)
@given(
    st.one_of(st.floats(), st.integers(-(10**6), 10**6), st.none(), st.text(max_size=3)),
    st.sampled_from(["horizon", "dt", "state_bound"]),
)
def test_random_scalars_to_simulate_are_clean(value, name):
    reg = nlhinf.HinfRegulator.from_matrices(nlhinf.Plant(), Q_D, np.eye(6), np.eye(6), 10.0)
    kwargs = {"horizon": 0.01, "dt": 1e-3, "state_bound": 1e6}
    kwargs[name] = value
    try:
        run = nlhinf.simulate(nlhinf.Plant(), reg, **kwargs)
    except nlhinf.DivergenceError:
        return
    except (ValueError, TypeError) as exc:
        assert name in str(exc)
        return
    assert np.all(np.isfinite(run.x))
