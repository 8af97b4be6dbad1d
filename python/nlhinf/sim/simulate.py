"""Closed-loop simulation of a plant and any controller in the C++ core: one run or a batch.

Both run the same C++ loop (``cpp/include/nlhinf/sim/simulate.hpp``): RK4 plant steps of dt (the
split exponential step for stiff friction), the controller every ``control_every`` steps with its
torque held, clipped to the plant's limits. A batch runs on C++ threads with the GIL released;
run i is bit-identical to :func:`simulate` with the same arguments, whatever the thread count.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .. import _core
from .. import _validate as check
from ..control.base import Controller
from ..errors import DivergenceError, ParameterError
from ..models.plant import Plant
from . import limits
from .disturbance import disturbance_samples, held_rows, steps_for
from .implementation import Implementation, implementation_arg
from .result import SimulationResult

#: The loop's parameters that :func:`simulate` and :func:`simulate_batch` share, described once:
#: a ``{name}`` line in their docstrings stands for the entry (see :func:`_shared_parameters`).
LOOP_PARAMETERS = {
    "sampling": """horizon, dt : float
    Simulated time and plant step [s], > 0; horizon a whole multiple of dt (≤ 1e7 steps).
control_every : int
    Controller period in plant steps, ≥ 1.""",
    "state_bound": """state_bound : float
    The run stops with :class:`~nlhinf.DivergenceError` when any state leaves ±state_bound.""",
    "rediscretize": """rediscretize : bool
    A controller built for a period (``controller.period``, e.g. an exponential-integrator
    :class:`~nlhinf.HinfRegulator`) other than dt·control_every is refused (default False), or
    re-built for dt·control_every (True; the controller given is not changed).""",
    "implementation": """implementation : Implementation or dict, optional
    Implementation effects (computation delay, encoder quantization, sensor noise, tick
    jitter; :mod:`nlhinf.sim.implementation` states their exact semantics). Default: none.""",
}


def _shared_parameters(function):
    """The function with each docstring line ``{name}`` replaced by LOOP_PARAMETERS[name], indented as the line."""
    if function.__doc__ is None:  # python -OO
        return function
    lines = []
    for line in function.__doc__.split("\n"):
        key = line.strip()
        if key.startswith("{") and key.endswith("}") and key[1:-1] in LOOP_PARAMETERS:
            indent = line[: len(line) - len(line.lstrip())]
            lines += [indent + entry for entry in LOOP_PARAMETERS[key[1:-1]].split("\n")]
        else:
            lines.append(line)
    function.__doc__ = "\n".join(lines)
    return function


def _module(plant: Plant):
    """The extension module that runs this plant's closed loop (nlhinf._urdf for a URDF arm)."""
    return getattr(plant.arm, "core_module", None) or _core


def _controller(controller) -> Controller:
    if not isinstance(controller, Controller):
        raise TypeError(f"controller={controller!r}: must be a controller (HinfRegulator, PDGravity, ...)")
    return controller


def _at_period(controller: Controller, dt: float, control_every: int, rediscretize) -> Controller:
    """The controller for the control period dt·control_every: itself when it has no period or is
    built for this one; re-built for it with ``rediscretize=True``; else a ParameterError."""
    from ..control.hinf import PERIOD_RTOL

    if not isinstance(rediscretize, (bool, np.bool_)):
        raise TypeError(f"rediscretize={rediscretize!r}: must be True or False")
    period = getattr(controller, "period", None)
    tc = float(dt) * control_every
    limit = getattr(controller, "rk4_dt_limit", math.inf)
    if period is None and tc > limit:
        raise ParameterError(
            "dt*control_every",
            tc,
            f"the RK4 regulator turns a decaying mode into a growing one beyond dt = {limit:.4g} s (supported: "
            f"dt*control_every <= {limit:.4g}); build it with integrator='exponential', period={tc:g}, or "
            "shorten the control period",
        )
    if period is None or abs(tc - period) <= PERIOD_RTOL * period:
        return controller
    if rediscretize:
        return controller.at_period(tc)  # type: ignore[attr-defined]  # a period: an HinfRegulator
    raise ParameterError(
        "dt*control_every",
        tc,
        f"the controller is built for the period T = {period:g} s (supported: |dt*control_every - T| <= "
        f"{PERIOD_RTOL:g} T); simulate with dt*control_every = {period:g}, or pass rediscretize=True "
        f"(or use controller.at_period({tc:g})) to re-build it for {tc:g} s",
    )


def _initial(plant: Plant, q_d, q0, v0, s0, state_bound):
    n = plant.dof
    q0 = np.zeros(n) if q0 is None else check.vector(q0, "q0", n)
    v0 = np.zeros(n) if v0 is None else check.vector(v0, "v0", n)
    s0 = np.zeros(n) if s0 is None else check.vector(s0, "s0", n)
    x0 = np.concatenate([q0 - q_d, v0, s0])
    for name, value in (("q0", q0 - q_d), ("v0", v0), ("s0", s0)):
        if np.max(np.abs(value)) > state_bound:
            raise ParameterError(name, value, f"must lie within state_bound={state_bound:g} (as q0 - q_d for q0)")
    return x0


def _labels(plant: Plant, controller: Controller) -> dict:
    return dict(
        joint_names=tuple(plant.joint_names),
        friction_state=plant.friction.state_name,
        controller_labels=tuple(controller.state_labels),
        rho=controller.rho,
    )


def _state0(controller, state0, state_bound):
    if state0 is None:
        return None
    s = check.vector(state0, "controller_state0", len(controller.state_labels))
    if np.max(np.abs(s), initial=0.0) > state_bound:
        raise ParameterError("controller_state0", s, f"must lie within state_bound={state_bound:g}")
    return s


@_shared_parameters
def simulate(
    plant: Plant,
    controller: Controller,
    *,
    horizon: float = 20.0,
    dt: float = 1e-3,
    control_every: int = 1,
    q0=None,
    v0=None,
    s0=None,
    controller_state0=None,
    disturbance=None,
    state_bound: float = 1e6,
    joint_limits: str = "raise",
    rediscretize: bool = False,
    implementation: Implementation | dict | None = None,
) -> SimulationResult:
    """Simulate the sampled-data closed loop in C++ (zero-order-held torque).

    Parameters
    ----------
    plant : Plant
        The true plant.
    controller : Controller
        Any controller (:class:`~nlhinf.HinfRegulator`, :class:`~nlhinf.PDGravity`, ...). It is not
        changed: the run uses a fresh copy started at the first measurement.
    {sampling}
    q0, v0, s0 : array_like, shape (n,), optional
        Initial absolute position [rad], velocity [rad/s] and friction state (Dahl: Fd; LuGre: z);
        default 0.
    controller_state0 : array_like, optional
        The controller's initial state (default: its reset at the first measurement).
    disturbance : None, array_like (3n,), array_like (steps, 3n), or callable
        w = (w0, w1, w2): none, constant, one row per plant step, or a function of t returning
        (3n,), sampled at t_k and held over each step.
    {state_bound}
    joint_limits : {"raise", "ignore"}
        For an arm with joint limits (:class:`~nlhinf.UrdfArm`): "raise" (default) refuses a start
        outside them and raises :class:`~nlhinf.JointLimitError` when the run leaves them.
    {rediscretize}
    {implementation}

    Returns
    -------
    SimulationResult
        ``y`` holds the measurements the controller received; under jitter ``sample_time`` the
        real sample times.

    Raises
    ------
    TypeError, ParameterError
        A bad argument (the message names it).
    DivergenceError
        The state became non-finite or exceeded ``state_bound``; says when and which component.
    JointLimitError
        A joint left its position range or exceeded its velocity limit (the run is in ``.result``).
    """
    if not isinstance(plant, Plant):
        raise TypeError(f"plant={plant!r}: must be a Plant")
    controller, fx = _controller(controller), implementation_arg(implementation)
    if controller.model.dof != plant.dof:
        raise ParameterError(
            "controller", controller, f"is for {controller.model.dof} joints, the plant has {plant.dof}"
        )
    controller, steps, control_every, state_bound = _loop(
        controller, horizon, dt, control_every, rediscretize, state_bound
    )
    x0, check_limits = _start(plant, controller.q_d, (q0, v0, s0), state_bound, joint_limits)
    w = disturbance_samples(disturbance, steps, dt, 3 * plant.dof)
    c0 = _state0(controller, controller_state0, state_bound)
    result = _run(plant, controller, fx, x0, w, c0, (steps, dt, control_every, state_bound))
    if check_limits:
        limits.raise_if_violated(plant.arm, result)
    return result


def _loop(controller: Controller, horizon, dt, control_every, rediscretize, state_bound):
    """(controller at the control period, steps, control_every, state_bound), checked."""
    steps = steps_for(horizon, dt)
    control_every = check.integer(control_every, "control_every", minimum=1, maximum=2**31 - 1)
    controller = _at_period(controller, dt, control_every, rediscretize)
    return controller, steps, control_every, check.positive(state_bound, "state_bound")


def _start(plant: Plant, q_d, q0_v0_s0, state_bound: float, joint_limits: str):
    """(x0 in deviation coordinates, whether the run checks the joint limits), the start within them."""
    q0, v0, s0 = q0_v0_s0
    x0 = _initial(plant, q_d, q0, v0, s0, state_bound)
    check_limits = limits.check_mode(joint_limits) == "raise" and limits.has_limits(plant)
    if check_limits:
        limits.check_initial(plant, x0[: plant.dof] + q_d, x0[plant.dof : 2 * plant.dof])
    return x0, check_limits


def _run(plant: Plant, controller: Controller, fx: Implementation, x0, w, c0, loop) -> SimulationResult:
    """One closed loop run in C++ and its result; loop = (steps, dt, control_every, state_bound)."""
    steps, dt, control_every, state_bound = loop
    nw = 3 * plant.dof
    core = (plant._core, controller._core, x0, dt, steps, control_every, w, state_bound, c0, fx.core_args())
    raw = _module(plant).simulate(*core)
    return SimulationResult(
        t=raw["t"] if not fx.jitter else np.arange(steps + 1) * float(dt),
        y=raw["y"],
        sample_time=raw["t"] if fx.jitter else None,
        meta=_meta(fx),
        x=raw["x"],
        controller_state=raw["c"],
        u=raw["u"],
        tau=raw["tau"],
        w=held_rows(w, steps, nw),
        q_d=controller.q_d,
        dt=float(dt),
        control_every=control_every,
        plants=[plant],
        **_labels(plant, controller),
    )


@_shared_parameters
def simulate_batch(
    plants,
    controller: Controller,
    *,
    horizon: float = 20.0,
    dt: float = 1e-3,
    control_every: int = 1,
    q0=None,
    v0=None,
    s0=None,
    controller_state0=None,
    disturbances=None,
    state_bound: float = 1e6,
    threads: int | None = None,
    rediscretize: bool = False,
    implementation: Implementation | dict | None = None,
    seeds=None,
) -> SimulationResult:
    """Simulate N sampled-data closed loops in C++ on several threads (same algorithm as simulate).

    Parameters
    ----------
    plants : sequence of Plant
        The true plant of each run (N ≥ 1 runs, all of the same arm and friction model), e.g.
        ``[nominal.varied("random", seed=s) for s in range(100)]``.
    controller : Controller
        The controller shared by all runs; each run starts a fresh copy (the controller itself is
        not changed).
    {sampling}
    q0, v0, s0 : None, array_like (n,) or array_like (N, n)
        Initial absolute position [rad], velocity, friction state: default 0, one for all runs,
        or one row per run.
    controller_state0 : None, array_like (nc,) or (N, nc)
        The controller's initial state (default: its reset at each run's first measurement).
    disturbances : None, array_like, callable, or list
        w = (w0, w1, w2). None: no disturbance; a (3n,) array, a (steps, 3n) array or a callable
        of t: the same for every run; a list or tuple (or an (N, steps, 3n) array): one entry per
        run, each None, (3n,), (steps, 3n) or a callable.
    {state_bound}
    threads : int, optional
        Worker threads (≥ 1); default: every core this process may use; never more than N.
    {rediscretize}
    {implementation}
        Run i's noise and jitter are drawn with ``seeds[i]``.
    seeds : sequence of int, optional
        One noise/jitter seed (≥ 0) per run; default ``implementation.seed + i``.

    Returns
    -------
    SimulationResult
        With a run axis; ``diverged``, ``rows`` and ``errors`` per run. A run that diverges does
        not stop the others: its rows after the last finite sample are NaN and ``result[i]``
        raises its DivergenceError (``raise_if_diverged()`` raises the first).

    Raises
    ------
    TypeError, ParameterError
        A bad argument (the message names it, e.g. ``disturbances[3]``).
    """
    plants = _batch_plants(plants)
    controller, fx = _controller(controller), implementation_arg(implementation)
    runs = len(plants)
    seeds = _seeds(seeds, runs)
    controller, steps, control_every, state_bound = _loop(
        controller, horizon, dt, control_every, rediscretize, state_bound
    )
    threads = _threads(threads, runs)
    nc = len(controller.state_labels)
    x0, c0 = _batch_initial(controller.q_d, (q0, v0, s0), controller_state0, nc, runs, state_bound)
    w = _disturbances(disturbances, runs, steps, dt, 3 * plants[0].dof)
    cores = [p._core for p in plants]
    loop = (x0, dt, steps, control_every, w, state_bound, threads, c0, fx.core_args(), seeds)
    raw = _module(plants[0]).simulate_batch(cores, controller._core, *loop)
    result = _batch_result(raw, plants, controller, fx, w, (steps, dt, control_every))
    if limits.has_limits(plants[0]):  # reported per run, not raised: one run must not hide the others
        result.meta["joint_limit_violations"] = limits.batch_violations(result)
    return result


def _seeds(seeds, runs: int):
    """The batch's noise/jitter seeds: None (the implementation's) or one integer ≥ 0 per run."""
    if seeds is None:
        return None
    if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__len__"):
        raise TypeError(f"seeds={seeds!r}: must be a sequence of one integer per run")
    if len(seeds) != runs:
        raise ParameterError("seeds", f"<{len(seeds)} entries>", f"needs one seed per run ({runs})")
    return [check.integer(s, f"seeds[{i}]", minimum=0, maximum=2**63 - 1) for i, s in enumerate(seeds)]


def _batch_result(raw: dict, plants: list, controller: Controller, fx: Implementation, w: list, loop):
    """The batch's SimulationResult from the module's arrays; loop = (steps, dt, control_every)."""
    steps, dt, control_every = loop
    runs, nw = len(plants), 3 * plants[0].dof
    if all(wi is w[0] for wi in w):  # one disturbance for all runs: a view, not runs copies
        w_rows = np.broadcast_to(held_rows(w[0], steps, nw), (runs, steps + 1, nw))
    elif steps and all(wi is None or wi.ndim == 1 for wi in w):  # constant in each run: a view too (#22)
        levels = np.stack([np.zeros(nw) if wi is None else wi for wi in w])
        w_rows = np.broadcast_to(levels[:, None, :], (runs, steps + 1, nw))
    else:
        w_rows = np.stack([held_rows(wi, steps, nw) for wi in w])
    return SimulationResult(
        t=raw["t"],
        x=raw["x"],
        controller_state=raw["c"],
        u=raw["u"],
        tau=raw["tau"],
        w=w_rows,
        q_d=controller.q_d,
        dt=float(dt),
        control_every=control_every,
        batch=True,
        diverged=raw["diverged"],
        rows=raw["rows"],
        errors=_run_errors(raw["errors"]),
        plants=plants,
        threads=int(raw["threads"]),
        y=raw["y"],
        sample_time=raw.get("t_runs"),
        meta=_meta(fx),
        **_labels(plants[0], controller),
    )


def _batch_plants(plants) -> list:
    """The batch's plants as a list, all of one arm and friction type (the module runs one)."""
    if isinstance(plants, (Plant, str, bytes)) or not hasattr(plants, "__len__"):
        raise TypeError(f"plants={plants!r}: must be a sequence (list) of Plant, one per run")
    plants = list(plants)
    if not plants:
        raise ParameterError("plants", plants, "must hold at least one Plant")
    for i, p in enumerate(plants):
        if not isinstance(p, Plant):
            raise TypeError(f"plants[{i}]={p!r}: must be a Plant")
        if type(p.arm) is not type(plants[0].arm) or type(p.friction) is not type(plants[0].friction):
            raise TypeError(
                f"plants[{i}]: must have the arm and friction model of plants[0] "
                f"({type(plants[0].arm).__name__}, {type(plants[0].friction).__name__})"
            )
    return plants


def _threads(threads, runs: int) -> int:
    """Threads of a batch: the given count (≥ 1) or every core this process may use, at most one a run."""
    if threads is None:
        threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    else:
        threads = check.integer(threads, "threads", minimum=1, maximum=4096)
    return int(min(threads, runs))


def _run_errors(raw_errors) -> list:
    """The module's per-run (message, time, component, last state) as DivergenceError or None."""
    errors: list[DivergenceError | None] = []
    for i, err in enumerate(raw_errors):
        if err is None:
            errors.append(None)
            continue
        message, time, component, last_state = err
        exc = DivergenceError(f"run {i}: {message}", time, component, last_state)
        exc.run = i
        errors.append(exc)
    return errors


def _batch_initial(q_d, q0_v0_s0, controller_state0, nc: int, runs: int, state_bound: float):
    """(x0, c0): the plant's initial states (runs, 3n) in deviation coordinates and the
    controller's (runs, nc) or None, each within the state bound."""
    n = len(q_d)
    q0, v0, s0 = (_per_run(a, name, runs, n) for a, name in zip(q0_v0_s0, ("q0", "v0", "s0")))
    x0 = np.ascontiguousarray(np.concatenate([q0 - q_d, v0, s0], axis=1))
    if np.max(np.abs(x0)) > state_bound:
        raise ParameterError("q0/v0/s0", "<initial states>", f"must lie within state_bound={state_bound:g}")
    c0 = None
    if controller_state0 is not None:
        c0 = _per_run(controller_state0, "controller_state0", runs, nc)
        if np.max(np.abs(c0), initial=0.0) > state_bound:
            raise ParameterError("controller_state0", "<states>", f"must lie within state_bound={state_bound:g}")
    return x0, c0


def _meta(fx: Implementation) -> dict:
    """The result's meta entry of the implementation effects (none: no entry, as before)."""
    return {} if fx.ideal else {"implementation": fx.to_dict()}


def _per_run(value, name: str, runs: int, n: int) -> np.ndarray:
    """None (zeros), one (n,) vector for all runs, or (runs, n): as a (runs, n) float array."""
    if value is None:
        return np.zeros((runs, n))
    if check.ndim(value) == 1:
        return np.tile(check.vector(value, name, n), (runs, 1))
    return check.array(value, name, (runs, n))


def _disturbances(disturbances, runs: int, steps: int, dt: float, nw: int) -> list:
    """One checked entry per run (None, (nw,) or (steps, nw)); a shared entry is the same object."""
    if disturbances is None:
        return [None] * runs
    per_run = isinstance(disturbances, (list, tuple)) or (
        isinstance(disturbances, np.ndarray) and disturbances.ndim == 3
    )
    if not per_run:
        return [disturbance_samples(disturbances, steps, dt, nw, "disturbances")] * runs
    if len(disturbances) != runs:
        raise ParameterError(
            "disturbances",
            f"<{len(disturbances)} entries>",
            f"a list needs one entry per run ({runs}); pass an array for one shared disturbance",
        )
    return [disturbance_samples(d, steps, dt, nw, f"disturbances[{i}]") for i, d in enumerate(disturbances)]
