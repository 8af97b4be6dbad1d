"""Issue #13, classes 3, 4 and 6 at the Python API: strict types, named errors, no noise.

The rule, for every public entry point: an input either works (finite results of the documented
shape) or raises TypeError / ValueError (ParameterError) / an nlhinf error whose message names
the argument at fault. Complex, bool (where a number is meant) and object values are refused,
never converted; extreme but finite values are refused by name and rule, not by numpy's or
scipy's words; no warning escapes (pytest runs with filterwarnings=error, so one would fail the
test) and a missing optional dependency says what to install. Issue #23, class 6: the Python
faces of the core (arm terms, friction, plant rhs/step/energy, the regulator's rhs) return finite
numbers or name the argument whose size made the arithmetic overflow, for generated magnitudes
up to 1e308.
"""

import math
import os
import sys
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import nlhinf
from nlhinf import DahlFriction, LuGreFriction, ParameterError, Plant, Problem, TwoLinkArm

#: NLHINF_FUZZ_SCALE=10 runs ten times the examples (a longer hunt than the default, fast, suite).
SCALE = float(os.environ.get("NLHINF_FUZZ_SCALE", "1"))
SETTINGS = settings(max_examples=int(60 * SCALE), deadline=None)
NAMED_ERRORS = (TypeError, ValueError, nlhinf.SynthesisError, nlhinf.DivergenceError)


@pytest.fixture(scope="module")
def design():
    return Problem.paper().synthesize(350.0)


@pytest.fixture(scope="module")
def regulator(design):
    return nlhinf.HinfRegulator(design)


def refused_by_name(exc: BaseException, *names: str) -> None:
    assert isinstance(exc, NAMED_ERRORS), f"{type(exc).__name__}: {exc}"
    message = str(exc)
    assert any(name in message for name in names), f"{names} not named in: {message[:300]}"
    assert len(message) < 2000
    for leak in ("Array must not contain infs or NaNs", "incompatible function arguments", "Q=array("):
        assert leak not in message


# ----------------------------------------------------------------- strategies

finite = st.floats(allow_nan=False, allow_infinity=False)
hostile_scalar = st.one_of(
    st.floats(),
    finite.map(lambda x: x * 1e300),
    st.sampled_from([5e-324, 1e-320, 1e-300, -0.0, 1.7976931348623157e308]),
    st.integers(-(2**70), 2**70),
    st.sampled_from([2**31, 2**63, 10**400]),
    st.booleans(),
    st.complex_numbers(),
    st.none(),
    st.text(max_size=5),
    st.binary(max_size=3),
    st.just(object()),
    st.just([]),
    st.sampled_from([np.float32(1.5), np.int64(3), np.bool_(True), np.complex128(1), np.float16(2.0)]),
)
array_dtypes = st.sampled_from([np.float64, np.float32, np.int64, np.uint8, np.bool_, np.complex128, np.float16])


def hostile_array(size: int):
    """Arrays of any dtype and shape near (size,), lists, and scalars, with extreme values."""
    shapes = st.sampled_from([(size,), (size,), (0,), (1,), (size + 1,), (size, 1), (1, size), ()])
    arrays = hnp.arrays(array_dtypes, shapes, elements=None)
    return st.one_of(
        arrays,
        st.lists(hostile_scalar, min_size=0, max_size=size + 1),
        hostile_scalar,
        st.lists(finite, min_size=size, max_size=size).map(np.array),
    )


def plain_floats(value, size):
    """value as a float64 array of shape (size,) if it is a real, finite, non-bool numeric input."""
    try:
        arr = np.asarray(value)
    except Exception:  # noqa: BLE001 - ragged lists and the like are not plain
        return None
    if arr.dtype.kind not in "fiu" or arr.shape != (size,):
        return None
    with np.errstate(all="ignore"):
        arr = arr.astype(np.float64)
    return arr if np.all(np.isfinite(arr)) else None


def plain_float(value):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        return None
    try:
        value = float(value)
    except OverflowError:
        return None
    return value if math.isfinite(value) else None


# ----------------------------------------------------------------- models

ARM_FIELDS = ["m11", "m12", "m22", "b", "g1", "g2"]


@SETTINGS
@given(st.sampled_from(ARM_FIELDS), hostile_scalar)
def test_arm_coefficients(name, value):
    try:
        arm = TwoLinkArm(**{name: value})
    except Exception as exc:  # noqa: BLE001
        refused_by_name(exc, name)
        return
    assert plain_float(value) is not None, f"{name}={value!r} accepted"
    assert getattr(arm, name) == plain_float(value)


DAHL_FIELDS = ["fv", "sigma1", "fc"]
LUGRE_FIELDS = ["sigma0", "sigma1", "sigma2", "fc", "fs", "vs"]


@SETTINGS
@given(
    st.sampled_from([(DahlFriction, f) for f in DAHL_FIELDS] + [(LuGreFriction, f) for f in LUGRE_FIELDS]),
    hostile_array(2),
)
def test_friction_fields(model_field, value):
    model, name = model_field
    try:
        friction = model(**{name: value})
        plant = Plant(friction=friction)
    except Exception as exc:  # noqa: BLE001
        refused_by_name(exc, name)
        return
    expected = plain_floats(value, 2)
    assert expected is not None, f"{name}={value!r} accepted"
    assert getattr(friction, name) == tuple(expected.tolist())
    assert plant.friction is friction


def test_friction_lengths_blame_the_odd_one():
    """The issue: FrictionParams(fv=[1, 2, 3]) blamed sigma1."""
    for kwargs, culprit in (
        ({"fv": [1.0, 2.0, 3.0]}, "fv"),
        ({"sigma1": [1.0]}, "sigma1"),
        ({"fc": [1.0, 1.0, 1.0, 1.0]}, "fc"),
    ):
        with pytest.raises(ParameterError) as info:
            DahlFriction(**kwargs)
        assert info.value.name == culprit and "one entry per joint" in str(info.value)
    with pytest.raises(ParameterError) as info:
        LuGreFriction(vs=[0.01, 0.01, 0.01])
    assert info.value.name == "vs"
    with pytest.raises(ParameterError) as info:
        Plant(friction=DahlFriction(fv=[1.0] * 3, sigma1=[1.0] * 3, fc=[1.0] * 3))
    assert info.value.name == "friction"


@SETTINGS
@given(hostile_scalar, hostile_scalar, st.sampled_from(["+5%", "-5%", "random", "none", "", None, 5]))
def test_varied(seed, fraction, kind):
    try:
        plant = Plant().varied(kind, seed=seed, fraction=fraction)
    except Exception as exc:  # noqa: BLE001
        refused_by_name(exc, "seed", "fraction", "kind")
        return
    assert 0.0 <= plain_float(fraction) < 1.0 and kind in ("+5%", "-5%", "random")
    if kind == "random":
        assert type(seed) in (int, np.int64) and seed >= 0
    assert all(math.isfinite(v) for v in plant.coefficients().values())


@pytest.mark.parametrize("seed", [-1, 1.5, True, "3", None, 2**70 * -1])
def test_random_variation_seed_is_named(seed):
    with pytest.raises((TypeError, ParameterError)) as info:
        Plant().varied("random", seed=seed)
    assert "seed" in str(info.value) and "numpy" not in str(info.value).lower()


# ----------------------------------------------------------------- synthesis


@settings(max_examples=int(40 * SCALE), deadline=None)
@given(st.sampled_from(["rho", "eps", "v_bar", "q_d", "gamma"]), st.one_of(hostile_scalar, hostile_array(2)))
def test_problem_and_synthesis(name, value):
    kwargs = {"rho": 1.45, "eps": 0.8, "v_bar": 0.05, "q_d": (0.1, 0.3), "gamma": 350.0, name: value}
    gamma = kwargs.pop("gamma")
    try:
        design = Problem(Plant(), **kwargs).synthesize(gamma)
    except nlhinf.SynthesisError as exc:  # the problem has no design at these values: said so
        assert "γ" in str(exc)
        return
    except Exception as exc:  # noqa: BLE001
        refused_by_name(exc, name)
        return
    assert np.all(np.isfinite(design.P)) and np.all(np.isfinite(design.Z))
    assert design.residual_P < 1e-8 and design.residual_Z < 1e-8


@pytest.mark.parametrize(
    "plant, words",
    [
        (lambda: Plant(friction=DahlFriction(fc=(1e-300, 1.0))), "plant"),
        (lambda: Plant(friction=DahlFriction(fc=(5e-324, 1.0))), "plant"),
        (lambda: Plant(friction=DahlFriction(sigma1=(1e300, 1e300))), "plant"),
        (lambda: Plant(friction=LuGreFriction(sigma0=(1e300, 1e300))), "plant"),
        (lambda: Plant(arm=TwoLinkArm(g2=1.7e308)), "plant"),
        (lambda: Plant(friction=DahlFriction(fv=(1.7e308, 1.7e308))), "plant"),
    ],
)
def test_extreme_plants_are_refused_by_name(plant, words):
    """The issue: extreme but finite values gave numpy's 'array must not contain infs or NaNs',
    an OverflowError or an error naming an internal Q=array([[inf…."""
    with pytest.raises(ParameterError) as info:
        Problem(plant(), (0.1, 0.3)).synthesize(350.0)
    refused_by_name(info.value, words)
    assert "magnitude" in str(info.value)


@pytest.mark.parametrize(
    "kwargs, gamma, name",
    [
        ({}, 1e-300, "gamma"),
        ({}, 1e300, "gamma"),
        ({}, math.inf, "gamma"),
        ({"rho": 1e300}, 350.0, "rho"),
        ({"v_bar": 1e300}, 350.0, "v_bar"),
        ({"eps": -1e-300}, 350.0, "eps"),
        ({"q_d": (1e300, 0.0)}, 350.0, None),
    ],
)
def test_extreme_weights_are_refused_by_name(kwargs, gamma, name):
    try:
        Problem(Plant(), **{"q_d": (0.1, 0.3), **kwargs}).synthesize(gamma)
    except nlhinf.SynthesisError as exc:
        assert name is None and "γ" in str(exc)
        return
    except ParameterError as exc:
        refused_by_name(exc, name or "q_d")
        return
    assert name is None  # q_d = 1e300 rad is a (periodic) angle: it may have a design


@pytest.mark.parametrize("friction", [DahlFriction(), LuGreFriction()])
def test_gamma_iteration_near_gamma_star_is_quiet(friction):
    """The issue: near γ* scipy's RuntimeWarning reached the caller (an exception under -W error)."""
    problem = Problem(Plant(friction=friction), (0.1, 0.3))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        search = problem.gamma_iteration(rtol=1e-12)
        design = search.design(search.gamma_star * (1 + 1e-9))
    assert caught == []
    assert search.converged and search.gamma_lower < search.gamma_star
    assert np.all(np.isfinite(design.P))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        problem.gamma_iteration(rtol=1e-12)


def test_to_pandas_without_pandas_says_what_to_install(regulator, monkeypatch):
    result = nlhinf.simulate(Plant(), regulator, horizon=0.01)
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas raises ImportError
    with pytest.raises(ImportError) as info:
        result.to_pandas()
    assert "pip install pandas" in str(info.value)


# ----------------------------------------------------------------- strict types (class 4)


@pytest.mark.parametrize(
    "make, name",
    [
        (lambda d, a: nlhinf.HinfRegulator.from_matrices(Plant(), (0.1, 0.3), a(d.P), d.Z, 350.0), "P"),
        (lambda d, a: nlhinf.HinfRegulator.from_matrices(Plant(), (0.1, 0.3), d.P, a(d.Z), 350.0), "Z"),
        (lambda d, a: Problem(Plant(), a(np.array([0.1, 0.3]))), "q_d"),
        (lambda d, a: nlhinf.simulate(Plant(), nlhinf.HinfRegulator(d), horizon=0.01, q0=a(np.zeros(2))), "q0"),
        (lambda d, a: nlhinf.simulate(Plant(), nlhinf.HinfRegulator(d), horizon=0.01, v0=a(np.zeros(2))), "v0"),
        (
            lambda d, a: nlhinf.simulate(
                Plant(), nlhinf.HinfRegulator(d), horizon=0.01, disturbance=a(np.full(6, 0.1))
            ),
            "disturbance",
        ),
        (
            lambda d, a: nlhinf.simulate(
                Plant(), nlhinf.HinfRegulator(d), horizon=0.01, controller_state0=a(np.zeros(6))
            ),
            "controller_state0",
        ),
        (lambda d, a: DahlFriction(fv=a(np.array([1.0, 1.2]))), "fv"),
        (lambda d, a: LuGreFriction(sigma0=a(np.array([1e5, 1e5]))), "sigma0"),
        (lambda d, a: Plant(torque_limit=a(np.array([50.0, 50.0]))), "torque_limit"),
        (lambda d, a: nlhinf.PDGravity(Plant(), (0.1, 0.3), kp=a(np.array([50.0, 50.0])), kd=10.0), "kp"),
        (lambda d, a: nlhinf.HinfRegulator(d).step(a(np.array([0.1, 0.3])), 1e-3), "y"),
    ],
)
@pytest.mark.parametrize(
    "convert",
    [lambda x: x.astype(complex), lambda x: x + 0j * 1e-30, lambda x: x.astype(bool), lambda x: x.astype(object)],
    ids=["complex", "complex-tiny-imaginary", "bool", "object"],
)
def test_complex_bool_and_object_arrays_are_refused_by_name(design, make, name, convert):
    """The issue: complex arrays lost their imaginary part with only a warning, bool arrays
    counted as 0/1."""
    with pytest.raises(TypeError) as info:
        make(design, convert)
    assert name in str(info.value)


@pytest.mark.parametrize("dt", [True, False, "a", None, 1j, np.bool_(True), [1e-3]])
def test_step_dt_must_be_a_real_number(regulator, dt):
    """The issue: step(y, True) was taken as dt = 1.0; dt='a' got pybind11's generic message."""
    c = regulator.copy()
    before = c.state.copy()
    with pytest.raises(TypeError) as info:
        c.step((0.1, 0.3), dt)
    assert "dt" in str(info.value) and "incompatible" not in str(info.value)
    assert np.array_equal(c.state, before)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"dt": "a"}, "dt"),
        ({"dt": None}, "dt"),
        ({"dt": True}, "dt"),
        ({"control_every": 2**31}, "control_every"),
        ({"control_every": True}, "control_every"),
        ({"control_every": 2.0}, "control_every"),
        ({"horizon": 1e308}, "horizon"),
        ({"dt": 1e-320}, "horizon"),
        ({"state_bound": 0.0}, "state_bound"),
        ({"state_bound": math.nan}, "state_bound"),
        ({"horizon": 10**400}, "horizon"),
    ],
)
def test_simulation_options_are_named(regulator, kwargs, name):
    with pytest.raises((TypeError, ParameterError)) as info:
        nlhinf.simulate(Plant(), regulator, **{"horizon": 0.01, **kwargs})
    refused_by_name(info.value, name)


# ----------------------------------------------------------------- simulation


@settings(max_examples=int(50 * SCALE), deadline=None)
@given(
    st.sampled_from(
        ["horizon", "dt", "control_every", "state_bound", "q0", "v0", "s0", "controller_state0", "disturbance"]
    ),
    st.one_of(hostile_scalar, hostile_array(2), hostile_array(6), st.floats(1e-4, 0.05)),
)
def test_simulate(regulator, name, value):
    kwargs = {"horizon": 0.02, "dt": 1e-3, name: value}
    try:
        result = nlhinf.simulate(Plant(), regulator, **kwargs)
    except nlhinf.DivergenceError as exc:
        assert exc.time > 0 and exc.component
        return
    except Exception as exc:  # noqa: BLE001
        refused_by_name(exc, name, "horizon")  # horizon/dt rules name the horizon
        return
    steps = round(result.t[-1] / result.dt)
    assert result.x.shape == (steps + 1, 6) and result.tau.shape == (steps + 1, 2)
    for signal in (result.t, result.x, result.controller_state, result.u, result.tau, result.w):
        assert np.all(np.isfinite(signal))


def test_batch_runs_equal_single_runs(regulator):
    """The batch without controller_state0 read each run's initial controller state past an
    empty buffer; every run must equal the single run of the same plant."""
    plants = [Plant().varied("random", seed=s) for s in range(6)]
    batch = nlhinf.simulate_batch(plants, regulator, horizon=0.05, q0=(0.05, -0.05), threads=2)
    for i, plant in enumerate(plants):
        single = nlhinf.simulate(plant, regulator, horizon=0.05, q0=(0.05, -0.05))
        assert np.array_equal(batch.controller_state[i], single.controller_state)
        assert np.array_equal(batch.x[i], single.x)
    assert np.all(batch.controller_state[:, 0, :] == 0.0)  # ξ(0) = 0, the regulator's reset


# ----------------------------------------------------------------- issue #23, class 6: overflow is not a result

Q_D = np.array(nlhinf.PAPER_Q_DESIRED)


def _faces(regulator):
    """Each Python face of the core with one argument to blow up: (label, argument, call(value))."""
    plant, arm, dahl, lugre = Plant(), TwoLinkArm(), DahlFriction(), LuGreFriction()
    zero2, zero6 = np.zeros(2), np.zeros(6)
    return [
        ("TwoLinkArm.bias", "v", lambda x: arm.bias(np.array([0.0, 0.5]), np.array([x, x]))),
        ("TwoLinkArm.coriolis", "v", lambda x: arm.coriolis(np.array([0.0, 0.5]), np.array([x, -x]))),
        ("DahlFriction.evaluate", "v", lambda x: dahl.evaluate(np.array([x, x]), np.array([0.5, 1.0]), zero2)),
        ("LuGreFriction.evaluate", "v", lambda x: lugre.evaluate(np.array([x, 1.0]), np.array([0.5, 1.0]), zero2)),
        ("Plant.rhs", "tau", lambda x: plant.rhs(Q_D, zero6, np.array([x, x]), zero6)),
        ("Plant.step", "dt", lambda x: plant.step(Q_D, np.full(6, 0.1), np.ones(2), zero6, abs(x) or 1.0)),
        ("Plant.stored_energy", "x", lambda x: plant.stored_energy(Q_D, np.full(6, x))),
        ("HinfRegulator.rhs", "xi", lambda x: regulator.rhs(np.full(6, x), Q_D)),
    ]


@pytest.mark.parametrize(
    "index, value",
    [(0, 1e200), (4, 1e308), (5, 1e300), (6, 1e200), (7, 1e200)],
    ids=["bias(v=1e200)", "rhs(tau=1e308)", "step(dt=1e300)", "stored_energy(x=1e200)", "hinf rhs(xi=1e200)"],
)
def test_the_issues_overflows_raise_naming_the_argument(regulator, index, value):
    label, argument, call = _faces(regulator)[index]
    with pytest.raises(ParameterError) as info:
        call(value)
    assert info.value.name == argument and label in str(info.value) and "too large" in str(info.value)


@SETTINGS
@given(face=st.integers(0, 7), value=(finite.map(lambda x: x * 1e300) | st.floats(-1e308, 1e308)).filter(math.isfinite))
def test_every_face_returns_finite_numbers_or_names_the_argument(regulator, face, value):
    label, argument, call = _faces(regulator)[face]
    try:
        out = call(value)
    except NAMED_ERRORS as exc:
        refused_by_name(exc, argument)
        return
    parts = out if isinstance(out, tuple) else (out,)
    assert all(np.all(np.isfinite(part)) for part in parts), (label, value, out)


@pytest.mark.parametrize("noise", [1e-9, 1e-5])
def test_a_weighted_design_that_fails_names_the_weight_given_outside_its_range(noise):
    """Issue #23 class 4: weighted_regulator(noise=1e-9) failed with a statement about the
    regulator (too fast, or not stabilizing) that did not name the ``noise`` the caller gave."""
    from nlhinf.control.hinf_kinds import weighted_regulator
    from nlhinf.design.weighted import BOUNDS

    with pytest.raises(nlhinf.SynthesisError) as info:
        weighted_regulator(Plant(), Q_D, {"noise": noise})
    low, high = BOUNDS["noise"]
    assert f"params.noise = {noise:g} (outside [{low:g}, {high:g}])" in str(info.value)
