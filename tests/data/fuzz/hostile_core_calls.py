"""Child process of tests/test_fuzz_core.py: a batch of hostile calls straight into nlhinf._core.

    python hostile_core_calls.py <seed> <count> <log file>     random calls
    python hostile_core_calls.py known 0 <log file>            the issue's crashers, one by one

Every call must return or raise TypeError, ValueError (ParameterError), ArithmeticError
(ControllerFault, DivergenceError) or MemoryError, with a message that names an argument; a
simulation or a controller step that returns must return finite numbers. A crash (segfault,
abort, OOM kill) ends this process abnormally, which the parent sees; each call is written to
the log file before it runs, so the last line names the crasher. Rule violations are printed
and the exit status is 3; on success one JSON line of counts is printed.
"""

import json
import math
import os
import sys
import warnings
from collections import Counter

import numpy as np

from nlhinf import _core

seed, count, log_path = sys.argv[1], int(sys.argv[2]), sys.argv[3]
np.seterr(all="ignore")  # making hostile values (1e308 * x) is not what is checked
try:  # a safety net: a regression of the memory check fails with MemoryError, not the OOM killer
    import resource

    if "asan" not in os.environ.get("LD_PRELOAD", ""):  # AddressSanitizer reserves terabytes of address space
        resource.setrlimit(resource.RLIMIT_AS, (16 << 30, resource.getrlimit(resource.RLIMIT_AS)[1]))
except (ImportError, ValueError, OSError):
    pass
rng = np.random.default_rng(0 if seed == "known" else int(seed))
log = open(log_path, "w", buffering=1)  # noqa: SIM115 - line-buffered for the parent to read after a crash


def pick(options):
    """One of options (any objects; rng.choice would make an array of them)."""
    return options[int(rng.integers(len(options)))]


def sample(names, most):
    """Up to `most` distinct names, as a set of str."""
    names = list(names)
    k = int(rng.integers(0, min(most, len(names)) + 1))
    return {names[i] for i in rng.permutation(len(names))[:k]}


class BadFloat:
    def __float__(self):
        raise RuntimeError("no float")


class BigIndex:
    def __index__(self):
        return 2**200


class BadArray:
    def __array__(self, *args, **kwargs):
        raise RuntimeError("no array")


class LyingLength:
    def __len__(self):
        return 10**12

    def __getitem__(self, i):
        raise IndexError(i)


SCALARS = [
    None,
    True,
    False,
    0,
    -1,
    1,
    2**31 - 1,
    2**31,
    2**63 - 1,
    2**63,
    2**64,
    -(2**63) - 1,
    10**400,
    0.0,
    -0.0,
    5e-324,
    1e-320,
    1e-300,
    1e300,
    1.7976931348623157e308,
    math.inf,
    -math.inf,
    math.nan,
    1j,
    1 + 0j,
    "1",
    "a" * 1000,
    b"1",
    np.float32(1.5),
    np.int8(-1),
    np.bool_(True),
    np.uint64(2**64 - 1),
    np.longdouble("1e4000"),
    np.complex64(1),
    np.float16(65504),
    object(),
    [],
    [1.0],
    {},
    BadFloat(),
    BigIndex(),
    (1,),
    np.array(2.0),
    np.array([3.0]),
]


def hostile_array(size, rows=None):
    """Something in place of a float array of shape (size,) or (rows, size)."""
    shape = (size,) if rows is None else (rows, size)
    choice = rng.integers(26)
    good = rng.normal(size=shape)
    if choice == 0:
        return pick(SCALARS[:30])
    if choice == 1:
        return np.zeros(pick([0, 1, max(size - 1, 0), size + 1, 64]))
    if choice == 2:
        return np.zeros((size, size + 1))
    if choice == 3:
        return good.astype(bool)
    if choice == 4:
        return good.astype(complex) * (1 + 1j)
    if choice == 5:
        return np.array([object()] * size)
    if choice == 6:
        return np.array(["1.0"] * size)
    if choice == 7:
        return good.astype(np.float16)
    if choice == 8:
        return good.astype(np.int64)
    if choice == 9:
        return (good * 100).astype(np.uint8)
    if choice == 10:
        return good.astype(np.longdouble) * np.longdouble("1e4000")
    if choice == 11:
        a = good.copy()
        a.flat[int(rng.integers(a.size))] = pick([math.nan, math.inf, -math.inf]) if a.size else 0.0
        return a
    if choice == 12:
        return good * 1e308
    if choice == 13:
        return np.repeat(good, 2, axis=-1)[..., ::2]  # a strided view
    if choice == 14:
        return np.asfortranarray(np.atleast_2d(good)) if rows is not None else good[None, :]
    if choice == 15:
        return np.broadcast_to(np.float64(1.0), shape)  # zero strides, read-only
    if choice == 16:
        return [[1.0], [1.0, 2.0]]
    if choice == 17:
        return good.tolist() + ["x"]
    if choice == 18:
        return BadArray()
    if choice == 19:
        return LyingLength()
    if choice == 20:
        return memoryview(np.ascontiguousarray(good))
    if choice == 21:
        return (x for x in range(size))
    if choice == 22:
        return np.zeros(shape + (1,))
    if choice == 23:
        return good.astype(np.float32)
    if choice == 24:
        return np.full(shape, 5e-324)
    return {"a": 1}


arm = _core.TwoLinkArm(m11=8.77, m12=0.76, m22=0.62, b=0.51, g1=74.48, g2=6.174)
dahl = _core.DahlFriction(fv=[1.0, 1.2], sigma1=[1.0, 1.0], fc=[5.0, 1.0])
lugre = _core.LuGreFriction(
    sigma0=[1e5, 1e5], sigma1=[316.0, 316.0], sigma2=[1.0, 1.2], fc=[5.0, 1.0], fs=[6.0, 1.5], vs=[0.01, 0.01]
)
plant_d = _core.TwoLinkDahlPlant(arm=arm, friction=dahl)
plant_l = _core.TwoLinkLuGrePlant(arm=arm, friction=lugre)
EYE = np.eye(6)
Q_D = np.array([0.1, 0.3])


def regulator(plant=plant_d):
    cls = _core.TwoLinkDahlHinfRegulator if plant is plant_d else _core.TwoLinkLuGreHinfRegulator
    return cls(nominal=plant, P=EYE, Z=EYE, gamma=10.0, q_d=Q_D)


def pd():
    return _core.TwoLinkPDGravity(arm=arm, q_d=Q_D, kp=[50.0, 50.0], kd=[10.0, 10.0], tf=[0.01, 0.01])


V2, V6 = np.array([0.01, -0.02]), np.zeros(6)

# name -> (function, {argument: (valid value maker, hostile value maker)}); the valid values make
# a call that works, so each hostile argument is the reason a call fails.
ARR2 = (lambda: V2.copy(), lambda: hostile_array(2))
ARR6 = (lambda: V6.copy(), lambda: hostile_array(6))
MAT6 = (lambda: EYE.copy(), lambda: hostile_array(6, 6))
SCALAR_DT = (lambda: 1e-3, lambda: pick(SCALARS))
POS = (lambda: 1.0, lambda: pick(SCALARS))
STEPS = (
    lambda: int(rng.integers(0, 30)),
    lambda: pick(
        [
            -1,
            2**31,
            2**31 + 1,
            2**62,
            2**63 - 1,
            2**63,
            2**64,
            -(2**63),
            1.5,
            "3",
            True,
            None,
            np.int64(-5),
            BigIndex(),
            np.uint64(2**64 - 1),
            1e10,
        ]
    ),
)
EVERY = (lambda: int(rng.integers(1, 4)), lambda: pick([0, -1, 2**31, 2**31 - 1, 2**63, True, 1.0, "1", None]))
PLANT = (lambda: plant_d, lambda: pick([plant_l, None, arm, dahl, "plant", 1.0, regulator()]))
CONTROLLER = (lambda: regulator(), lambda: pick([None, plant_d, arm, "reg", regulator(plant_l), pd()]))


def per_joint(n=2):
    return (lambda: np.ones(n), lambda: hostile_array(n))


def disturbance(steps):
    return pick(
        [
            None,
            np.zeros(6),
            np.zeros((steps, 6)),
            np.zeros((steps + 1, 6)),
            np.zeros((0, 6)),
            np.zeros((6, 1)),
            np.full((steps, 6), np.nan),
            np.zeros((steps, 6), dtype=complex),
            [[0.0] * 6] * steps,
            np.zeros((1, steps, 6)),
            "w",
        ]
    )


CALLS = {
    "TwoLinkArm": (
        _core.TwoLinkArm,
        {
            k: (lambda v=v: v, lambda: pick(SCALARS))
            for k, v in dict(m11=8.77, m12=0.76, m22=0.62, b=0.51, g1=74.48, g2=6.174).items()
        },
    ),
    "arm.mass": (arm.mass, {"q": ARR2}),
    "arm.coriolis": (arm.coriolis, {"q": ARR2, "v": ARR2}),
    "arm.bias": (arm.bias, {"q": ARR2, "v": ARR2}),
    "arm.gravity": (arm.gravity, {"q": ARR2}),
    "arm.gravity_jacobian": (arm.gravity_jacobian, {"q": ARR2}),
    "arm.potential_energy": (arm.potential_energy, {"q": ARR2}),
    "DahlFriction": (_core.DahlFriction, {"fv": per_joint(), "sigma1": per_joint(), "fc": per_joint()}),
    "LuGreFriction": (
        _core.LuGreFriction,
        {
            "sigma0": per_joint(),
            "sigma1": per_joint(),
            "sigma2": per_joint(),
            "fc": per_joint(),
            "fs": (lambda: np.full(2, 2.0), lambda: hostile_array(2)),
            "vs": per_joint(),
        },
    ),
    "dahl.evaluate": (dahl.evaluate, {"v": ARR2, "s": ARR2, "w2": ARR2}),
    "lugre.evaluate": (lugre.evaluate, {"v": ARR2, "s": ARR2, "w2": ARR2}),
    "dahl.linear_blocks": (dahl.linear_blocks, {"v_bar": (lambda: np.full(2, 0.05), lambda: hostile_array(2))}),
    "lugre.linear_blocks": (lugre.linear_blocks, {"v_bar": (lambda: np.full(2, 0.05), lambda: hostile_array(2))}),
    "dahl.stored_energy": (dahl.stored_energy, {"s": ARR2}),
    "lugre.advance": (lugre.advance, {"v0": ARR2, "v1": ARR2, "w2": ARR2, "h": SCALAR_DT, "z": ARR2}),
    "TwoLinkDahlPlant": (
        _core.TwoLinkDahlPlant,
        {
            "arm": (lambda: arm, lambda: pick([None, dahl, 1.0, "arm"])),
            "friction": (
                lambda: dahl,
                lambda: pick(
                    [
                        None,
                        lugre,
                        arm,
                        _core.DahlFriction(fv=[1.0], sigma1=[1.0], fc=[1.0]),
                        _core.DahlFriction(fv=[1.0] * 3, sigma1=[1.0] * 3, fc=[1.0] * 3),
                    ]
                ),
            ),
            "torque_limit": (lambda: None, lambda: hostile_array(2)),
        },
    ),
    "TwoLinkLuGrePlant": (
        _core.TwoLinkLuGrePlant,
        {
            "arm": (lambda: arm, lambda: pick([None, lugre, 1.0])),
            "friction": (
                lambda: lugre,
                lambda: pick(
                    [
                        None,
                        dahl,
                        _core.LuGreFriction(sigma0=[1.0], sigma1=[1.0], sigma2=[1.0], fc=[1.0], fs=[1.0], vs=[1.0]),
                    ]
                ),
            ),
            "torque_limit": (lambda: None, lambda: hostile_array(2)),
        },
    ),
    "plant.rhs": (plant_d.rhs, {"q_d": ARR2, "x": ARR6, "tau": ARR2, "w": ARR6}),
    "plant_l.rhs": (plant_l.rhs, {"q_d": ARR2, "x": ARR6, "tau": ARR2, "w": ARR6}),
    "plant.step": (plant_d.step, {"q_d": ARR2, "x": ARR6, "tau": ARR2, "w": ARR6, "dt": SCALAR_DT}),
    "plant_l.step": (plant_l.step, {"q_d": ARR2, "x": ARR6, "tau": ARR2, "w": ARR6, "dt": SCALAR_DT}),
    "plant.stored_energy": (plant_d.stored_energy, {"q_d": ARR2, "x": ARR6}),
    "HinfRegulator": (
        _core.TwoLinkDahlHinfRegulator,
        {
            "nominal": (lambda: plant_d, lambda: pick([None, plant_l, arm, 1.0])),
            "P": MAT6,
            "Z": MAT6,
            "gamma": (lambda: 10.0, lambda: pick(SCALARS)),
            "q_d": ARR2,
        },
    ),
    "PDGravity": (
        _core.TwoLinkPDGravity,
        {
            "arm": (lambda: arm, lambda: pick([None, plant_d, 1.0])),
            "q_d": ARR2,
            "kp": per_joint(),
            "kd": per_joint(),
            "tf": (lambda: np.full(2, 0.01), lambda: hostile_array(2)),
            "torque_limit": (lambda: None, lambda: hostile_array(2)),
        },
    ),
}

ALLOWED = (TypeError, ValueError, ArithmeticError, MemoryError)
# pybind11's own message for an argument of a bound class type: it lists the signature (names)
DISPATCH = ("incompatible function arguments", "incompatible constructor arguments")
violations, raised, calls = [], Counter(), 0


def check(name, fn, kwargs, hostile, finite_result=False):
    """Run one call under the rule; record what it raised."""
    global calls
    calls += 1
    log.write(f"{name} hostile={sorted(hostile)} " + ", ".join(f"{k}={_brief(v)}" for k, v in kwargs.items()) + "\n")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            out = fn(**kwargs)
        for w in caught:
            violations.append(f"{name} ({sorted(hostile)}): a warning leaked: {w.category.__name__}: {w.message}")
    except ALLOWED as exc:
        raised[type(exc).__name__] += 1
        message = str(exc)
        named = any(k in message for k in hostile) or any(d in message for d in DISPATCH)
        if not hostile and not isinstance(exc, (ArithmeticError, MemoryError)):
            violations.append(f"{name}: valid arguments refused: {type(exc).__name__}: {message[:200]}")
        elif not named and not isinstance(exc, (ArithmeticError, MemoryError)):
            violations.append(f"{name} ({sorted(hostile)}): message names no argument: {message[:200]}")
        if len(message) > 2000:
            violations.append(f"{name}: message of {len(message)} characters")
        return None
    except BaseException as exc:  # noqa: BLE001 - the rule is about what else can come out
        violations.append(f"{name} ({sorted(hostile)}): {type(exc).__name__}: {str(exc)[:200]}")
        return None
    raised["ok"] += 1
    if finite_result:
        arrays = [out[k] for k in ("t", "x", "c", "u", "tau")] if isinstance(out, dict) else [out]
        if isinstance(out, dict) and "diverged" in out:  # a batch: a diverged run's later rows are NaN
            arrays = [a[~out["diverged"]] for a in arrays[1:]]
        for a in arrays:
            if isinstance(a, np.ndarray) and a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                violations.append(f"{name} ({sorted(hostile)}): returned non-finite values")
    return out


def _brief(v):
    text = repr(v) if not isinstance(v, np.ndarray) else f"<array {v.dtype} {v.shape}>"
    return text[:60]


def random_call():
    name = pick(list(CALLS) + ["simulate", "simulate_batch", "controller"] * 4)
    if name == "simulate":
        return simulate_call()
    if name == "simulate_batch":
        return batch_call()
    if name == "controller":
        return controller_calls()
    fn, spec = CALLS[name]
    hostile = sample(spec, 3)
    kwargs = {k: (bad() if k in hostile else good()) for k, (good, bad) in spec.items()}
    check(name, fn, kwargs, hostile)


def simulate_call():
    spec = {
        "plant": PLANT,
        "controller": CONTROLLER,
        "x0": ARR6,
        "dt": SCALAR_DT,
        "steps": STEPS,
        "control_every": EVERY,
        "state_bound": (lambda: 1e6, lambda: pick(SCALARS)),
        "controller_state0": (lambda: None, lambda: hostile_array(6)),
    }
    hostile = sample(list(spec) + ["disturbance"], 2)
    kwargs = {k: (bad() if k in hostile else good()) for k, (good, bad) in spec.items()}
    steps = kwargs["steps"] if type(kwargs["steps"]) is int and 0 <= kwargs["steps"] < 100 else 5
    kwargs["disturbance"] = disturbance(steps) if "disturbance" in hostile else None
    check("simulate", _core.simulate, kwargs, hostile, finite_result=True)


def batch_call():
    runs = int(rng.integers(1, 4))
    spec = {
        "plants": (
            lambda: [plant_d] * runs,
            lambda: pick(
                [[], [plant_d, plant_l], [None], "ab", [plant_d] * (runs + 1), (plant_d,) * runs, LyingLength()]
            ),
        ),
        "controller": CONTROLLER,
        "x0": (lambda: np.zeros((runs, 6)), lambda: hostile_array(6, runs)),
        "dt": SCALAR_DT,
        "steps": STEPS,
        "control_every": EVERY,
        "state_bound": (lambda: 1e6, lambda: pick(SCALARS)),
        "threads": (lambda: int(rng.integers(0, 3)), lambda: pick([-1, 4097, 2**63, True, 1.5, None])),
        "controller_state0": (lambda: None, lambda: hostile_array(6, runs)),
    }
    hostile = sample(list(spec) + ["disturbances"], 2)
    kwargs = {k: (bad() if k in hostile else good()) for k, (good, bad) in spec.items()}
    steps = kwargs["steps"] if type(kwargs["steps"]) is int and 0 <= kwargs["steps"] < 100 else 5
    kwargs["disturbances"] = (
        pick([[disturbance(steps)] * runs, [None] * (runs + 1), "w", disturbance(steps)])
        if "disturbances" in hostile
        else None
    )
    check("simulate_batch", _core.simulate_batch, kwargs, hostile, finite_result=True)


def controller_calls():
    """A sequence of real-time calls on one controller: whatever comes in, the torque it returns
    is finite, a fault leaves its state unchanged, and a good measurement still works after."""
    c = pick([regulator, lambda: regulator(plant_l), pd])()
    for _ in range(int(rng.integers(1, 8))):
        what = rng.integers(6)
        before = c.state.copy()
        if what < 3:
            hostile = sample(["y", "dt"], 2)
            kwargs = {
                "y": hostile_array(2) if "y" in hostile else Q_D + rng.normal(size=2) * 10.0 ** rng.integers(-3, 8),
                "dt": pick(SCALARS) if "dt" in hostile else 1e-3,
            }
            out = check("controller.step", c.step, kwargs, hostile, finite_result=True)
            if out is None and not np.array_equal(c.state, before, equal_nan=True):
                violations.append("controller.step: a refused step changed the state")
        elif what == 3:
            check("controller.set_state", c.set_state, {"state": hostile_array(len(before))}, {"state"})
        elif what == 4:
            check("controller.reset", c.reset, {"y0": pick([None, Q_D, hostile_array(2)])}, {"y0"})
        else:
            check(
                "controller.state_bound",
                lambda state_bound: setattr(c, "state_bound", state_bound),
                {"state_bound": pick(SCALARS)},
                {"state_bound"},
            )
        c.state_bound = 1e6
    check("controller.step (after)", c.step, {"y": Q_D, "dt": 1e-3}, set(), finite_result=True)


def known_crashers():
    """The issue's class 5 and what this suite found: each must be a clean, named error."""
    reg = regulator()
    empty = _core.DahlFriction.__new__(_core.DahlFriction)  # not initialized: pybind11 must refuse it
    cases = [
        (
            "simulate steps=2**63-1",
            _core.simulate,
            dict(plant=plant_d, controller=reg, x0=V6, dt=1e-3, steps=2**63 - 1),
        ),
        (
            "simulate control_every=2**31",
            _core.simulate,
            dict(plant=plant_d, controller=reg, x0=V6, dt=1e-3, steps=10, control_every=2**31),
        ),
        ("simulate dt=1e-320", _core.simulate, dict(plant=plant_d, controller=reg, x0=V6, dt=1e-320, steps=10)),
        ("simulate dt='a'", _core.simulate, dict(plant=plant_d, controller=reg, x0=V6, dt="a", steps=10)),
        ("simulate dt=None", _core.simulate, dict(plant=plant_d, controller=reg, x0=V6, dt=None, steps=10)),
        (
            "simulate 0-row disturbance",
            _core.simulate,
            dict(plant=plant_d, controller=reg, x0=V6, dt=1e-3, steps=0, disturbance=np.zeros((0, 6))),
        ),
        (
            "batch 0-row disturbance",
            _core.simulate_batch,
            dict(
                plants=[plant_d], controller=reg, x0=np.zeros((1, 6)), dt=1e-3, steps=0, disturbances=[np.zeros((0, 6))]
            ),
        ),
        (
            "Dahl plant of 3 joints",
            _core.TwoLinkDahlPlant,
            dict(arm=arm, friction=_core.DahlFriction(fv=[1.0] * 3, sigma1=[1.0] * 3, fc=[1.0] * 3)),
        ),
        (
            "LuGre plant of 1 joint",
            _core.TwoLinkLuGrePlant,
            dict(
                arm=arm,
                friction=_core.LuGreFriction(sigma0=[1.0], sigma1=[1.0], sigma2=[1.0], fc=[1.0], fs=[1.0], vs=[1.0]),
            ),
        ),
        ("DahlFriction of 0 joints", _core.DahlFriction, dict(fv=[], sigma1=[], fc=[])),
        ("plant of an uninitialized friction", _core.TwoLinkDahlPlant, dict(arm=arm, friction=empty)),
        ("step y=(1e300, 1e300)", reg.step, dict(y=np.array([1e300, 1e300]), dt=1e-3)),
        ("step y=nan", reg.step, dict(y=np.array([np.nan, 0.0]), dt=1e-3)),
        ("step dt=True", reg.step, dict(y=Q_D, dt=True)),
    ]
    for name, fn, kwargs in cases:
        hostile = {"steps", "control_every", "dt", "disturbance", "friction", "fv", "y"} & set(kwargs) or set(kwargs)
        check(name, fn, kwargs, hostile, finite_result=True)
    # more than this machine's memory (up to 2**38 bytes, 256 GB): refused by name before anything is allocated
    memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    too_big = [
        ("simulate steps=2**31", _core.simulate, dict(plant=plant_d, controller=reg, x0=V6, dt=1e-3, steps=2**31)),
        ("simulate steps=2**28", _core.simulate, dict(plant=plant_d, controller=reg, x0=V6, dt=1e-3, steps=2**28)),
        (
            "batch steps=2**26 x 64 runs",
            _core.simulate_batch,
            dict(plants=[plant_d] * 64, controller=reg, x0=np.zeros((64, 6)), dt=1e-3, steps=2**26),
        ),
    ]
    for name, fn, kwargs in too_big if memory < 2**38 else []:
        try:
            fn(**kwargs)
            violations.append(f"{name}: ran")
        except ValueError as exc:
            if "memory" not in str(exc) or "steps" not in str(exc):
                violations.append(f"{name}: not refused for memory by name: {exc}")
        except BaseException as exc:  # noqa: BLE001
            violations.append(f"{name}: {type(exc).__name__}: {exc}")


if seed == "known":
    known_crashers()
else:
    for _ in range(count):
        random_call()
log.close()
if violations:
    print("\n".join(dict.fromkeys(violations)))
    sys.exit(3)
print(json.dumps({"calls": calls, **raised}))
