"""Property-based tests (hypothesis): parity and physics on random valid plants, and clean
exceptions (never a crash or a NaN) for random invalid input."""

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import nlhinf
from nlhinf import _core
from nlhinf import reference as ref
from nlhinf.core import core_plant

from conftest import Q_D, spd_matrix

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
finite = st.floats(-3.0, 3.0, allow_nan=False)


@st.composite
def plants(draw):
    """Random valid plants: each coefficient within a factor 0.3–3 of the paper's, M(q) > 0."""
    base = nlhinf.PlantParams()
    factors = {k: draw(st.floats(0.3, 3.0)) for k in base.coefficients()}
    factors["arm.b"] = draw(st.floats(0.0, 1.0))  # keep det M(q) > 0 for every q
    try:
        return base.scaled(factors)
    except nlhinf.ParameterError:
        return base


@st.composite
def states(draw, size):
    return np.array(draw(st.lists(finite, min_size=size, max_size=size)))


@SETTINGS
@given(plants(), states(2), states(6), states(2), states(6))
def test_random_plants_keep_parity(params, q_d, x, tau, w):
    cpp = core_plant(params)
    got, want = cpp.rhs(q_d, x, tau, w), ref.plant_rhs(params, q_d, x, tau, w)
    assert np.max(np.abs(got - want)) <= 1e-12 * max(1.0, np.max(np.abs(want)))
    q = q_d + x[:2]
    M = cpp.mass(q)
    assert np.allclose(M, M.T) and np.all(np.linalg.eigvalsh(M) > 0)


@SETTINGS
@given(plants(), states(2), states(2))
def test_random_plants_mdot_minus_2c_is_skew(params, q, v):
    cpp = core_plant(params)
    h = 1e-6
    Mdot = (cpp.mass(q + h * v) - cpp.mass(q - h * v)) / (2 * h)
    N = Mdot - 2 * cpp.coriolis(q, v)
    assert np.max(np.abs(N + N.T)) < 1e-6 * max(1.0, np.max(np.abs(Mdot)))


@settings(max_examples=25, deadline=None)
@given(plants(), states(6))
def test_random_plants_unforced_energy_never_grows(params, x):
    cpp = core_plant(params)
    E = cpp.stored_energy(Q_D, x)
    for _ in range(200):
        x = cpp.rk4_step(Q_D, x, np.zeros(2), np.zeros(6), 1e-3)
        E_next = cpp.stored_energy(Q_D, x)
        assert E_next <= E + 1e-9 * max(1.0, abs(E))
        E = E_next


# ------------------------------------------------------------------------------ invalid input

def bad_arrays(shape):
    good = np.ones(shape)
    cases = [np.full(shape, np.nan), np.full(shape, np.inf), np.full(shape, -np.inf), np.ones(shape[0] + 1),
             np.ones((2,) + shape), np.ones(shape, dtype=complex), "abc", None, [[1, 2], [3]], object()]
    cases += [np.where(np.arange(good.size).reshape(shape) == k, np.nan, good) for k in range(good.size)][:2]
    return cases


@pytest.mark.parametrize("method, args, index", [
    ("mass", [np.zeros(2)], 0), ("gravity", [np.zeros(2)], 0), ("coriolis", [np.zeros(2), np.zeros(2)], 1),
    ("rhs", [Q_D, np.zeros(6), np.zeros(2), np.zeros(6)], 1), ("rhs", [Q_D, np.zeros(6), np.zeros(2), np.zeros(6)], 3),
    ("dahl_rate", [np.zeros(2), np.zeros(2), np.zeros(2)], 2),
])
def test_bindings_reject_bad_arrays_cleanly(method, args, index):
    cpp = core_plant(nlhinf.PlantParams())
    names = {"mass": ["q"], "gravity": ["q"], "coriolis": ["q", "v"], "rhs": ["q_d", "x", "tau", "w"],
             "dahl_rate": ["v", "Fd", "w2"]}[method]
    for bad in bad_arrays(np.shape(args[index])):
        call = list(args)
        call[index] = bad
        with pytest.raises((ValueError, TypeError)) as info:
            getattr(cpp, method)(*call)
        assert names[index] in str(info.value)


def test_bindings_accept_integer_fortran_and_strided_arrays():
    cpp = core_plant(nlhinf.PlantParams())
    x = np.arange(12, dtype=float)[::2] * 0.1          # non-contiguous view
    q_d = np.array([0, 0], dtype=np.int64)              # integers are converted
    expected = cpp.rhs(np.zeros(2), np.ascontiguousarray(x), np.zeros(2), np.zeros(6))
    assert np.array_equal(cpp.rhs(q_d, x, np.zeros(2, dtype=np.int32), np.zeros(6)), expected)
    P = np.asfortranarray(spd_matrix(5))
    reg = nlhinf.Regulator(P=P, Z=np.eye(6), gamma=10, q_d=Q_D)
    assert np.array_equal(reg.P, np.ascontiguousarray(P))


@SETTINGS
@given(st.sampled_from(["gamma", "rho", "dt"]),
       st.sampled_from([0.0, -1.0, -1e300, np.nan, np.inf, -np.inf]))
def test_nonpositive_or_nonfinite_scalars_are_refused(name, value):
    kwargs = dict(P=np.eye(6), Z=np.eye(6), gamma=10.0, q_d=Q_D, rho=1.0)
    if name == "dt":
        reg = nlhinf.Regulator(**kwargs)
        with pytest.raises(ValueError, match="dt"):
            reg.step(Q_D, value)
        with pytest.raises(ValueError, match="dt"):
            nlhinf.simulate(nlhinf.PlantParams(), reg, horizon=1.0, dt=value)
    else:
        kwargs[name] = value
        with pytest.raises(ValueError, match=name):
            nlhinf.Regulator(**kwargs)


@SETTINGS
@given(st.sampled_from(["fv", "sigma1", "fc"]), st.sampled_from([-1.0, 0.0, np.nan, np.inf, 1e308]))
def test_friction_rules(name, value):
    values = {"fv": [1.0, 1.2], "sigma1": [1.0, 1.0], "fc": [5.0, 1.0]}
    values[name] = [value, 1.0]
    allowed = np.isfinite(value) and (value > 0 or (name == "fv" and value == 0))
    if allowed:
        nlhinf.FrictionParams(**values)
    else:
        with pytest.raises(ValueError, match=f"friction.{name}"):
            nlhinf.FrictionParams(**values)


def test_asymmetric_or_wrong_shape_matrices_are_refused():
    A = np.eye(6)
    A[0, 1] = 1.0
    for kwargs, word in ((dict(P=A, Z=np.eye(6)), "P"), (dict(P=np.eye(6), Z=A), "Z"),
                         (dict(P=np.eye(5), Z=np.eye(6)), "P"), (dict(P=np.eye(6), Z=np.ones((6, 7))), "Z")):
        with pytest.raises(ValueError, match=word):
            nlhinf.Regulator(**kwargs, gamma=10.0, q_d=Q_D)
    # the C++ constructor checks too (for callers that bypass the Python layer)
    with pytest.raises(ValueError, match="symmetric"):
        _core.TwoLinkRegulator(core_plant(nlhinf.PlantParams()), A, np.eye(6), 10.0, Q_D, 1.0)


def test_simulation_arguments_are_checked():
    reg = nlhinf.Regulator(P=np.eye(6), Z=np.eye(6), gamma=10.0, q_d=Q_D)
    plant = nlhinf.PlantParams()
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
    with pytest.raises(ValueError, match="q0"):  # huge but finite: outside the divergence bound
        nlhinf.simulate(plant, reg, horizon=1.0, q0=[1e300, 0.0])
    with pytest.raises(ValueError, match="xi0"):
        nlhinf.simulate(plant, reg, horizon=1.0, xi0=np.full(6, 1e7))


def test_divergence_stops_and_reports():
    reg = nlhinf.Regulator(P=-50 * np.eye(6), Z=5 * np.eye(6), gamma=350.0, q_d=Q_D)
    with pytest.raises(nlhinf.DivergenceError) as info:
        nlhinf.simulate(nlhinf.PlantParams(), reg, horizon=20.0, q0=(0.15, 0.3), state_bound=10.0)
    err = info.value
    assert 0 < err.time < 20 and err.component in {"e1", "e2", "v1", "v2", "F1", "F2", "xi_e1", "xi_e2",
                                                   "xi_v1", "xi_v2", "xi_F1", "xi_F2"}
    assert np.all(np.isfinite(err.last_state)) and np.max(np.abs(err.last_state)) <= 10.0
    assert f"t = {err.time:g}" in str(err) and err.component in str(err)


def test_concurrent_simulations_match_serial():
    design_P, design_Z = spd_matrix(11, scale=3.0), spd_matrix(12, scale=2.0)
    reg = nlhinf.Regulator(P=design_P, Z=design_Z, gamma=50.0, q_d=Q_D)
    plants = [nlhinf.PlantParams().varied("random", seed=s) for s in range(8)]
    serial = [nlhinf.simulate(p, reg, horizon=2.0).x for p in plants]
    barrier = threading.Barrier(4)

    def run(p):
        barrier.wait(timeout=10) if threading.current_thread() is not threading.main_thread() else None
        return nlhinf.simulate(p, reg, horizon=2.0).x

    with ThreadPoolExecutor(max_workers=4) as pool:
        threaded = list(pool.map(run, plants[:4])) + list(pool.map(lambda p: nlhinf.simulate(p, reg, horizon=2.0).x,
                                                                    plants[4:]))
    for a, b in zip(serial, threaded):
        assert np.array_equal(a, b)
    assert np.array_equal(reg.state, np.zeros(6)), "simulate must not touch the caller's regulator"


# Random arrays of random shapes and dtypes, finite or not: every entry point either accepts
# them (right shape, real, finite) and returns finite numbers, or raises ValueError/TypeError.
from hypothesis.extra import numpy as hnp  # noqa: E402

any_array = hnp.arrays(
    dtype=st.sampled_from([np.float64, np.float32, np.int64, np.int32, np.complex128, np.bool_]),
    shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=7),
    elements=None,
)


def _is_valid(a, shape):
    return (a.shape == shape and a.dtype.kind in "fiub"
            and bool(np.all(np.isfinite(a.astype(np.float64, casting="unsafe")))))


@settings(max_examples=150, deadline=None)
@given(any_array, st.booleans())
def test_random_arrays_never_crash_the_core(a, fortran):
    a = np.asfortranarray(a) if fortran else a
    cpp = core_plant(nlhinf.PlantParams())
    reg = nlhinf.Regulator(P=np.eye(6), Z=np.eye(6), gamma=10.0, q_d=Q_D)
    for call, shape in ((lambda: cpp.mass(a), (2,)), (lambda: cpp.rhs(Q_D, a, np.zeros(2), np.zeros(6)), (6,)),
                        (lambda: reg.step(a, 1e-3), (2,)), (lambda: reg.rhs(a, Q_D), (6,))):
        try:
            out = call()
        except (ValueError, TypeError) as exc:
            assert not _is_valid(a, shape) or "exceeds" in str(exc)
            continue
        assert _is_valid(a, shape), f"accepted an invalid array {a!r}"
        if np.max(np.abs(a.astype(float))) < 1e6:
            assert np.all(np.isfinite(out))


@settings(max_examples=60, deadline=None)
@given(st.one_of(st.floats(), st.integers(-10**6, 10**6), st.none(), st.text(max_size=3)),
       st.sampled_from(["horizon", "dt", "state_bound"]))
def test_random_scalars_to_simulate_are_clean(value, name):
    reg = nlhinf.Regulator(P=np.eye(6), Z=np.eye(6), gamma=10.0, q_d=Q_D)
    kwargs = {"horizon": 0.01, "dt": 1e-3, "state_bound": 1e6}
    kwargs[name] = value
    try:
        run = nlhinf.simulate(nlhinf.PlantParams(), reg, **kwargs)
    except nlhinf.DivergenceError:
        return
    except (ValueError, TypeError) as exc:
        assert name in str(exc)
        return
    assert np.all(np.isfinite(run.x))
