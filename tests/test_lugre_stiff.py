"""Stiff LuGre bristles (σ0 up to 1e8) at 1 ms: the plant's sub-stepped split step against an
independent stiff reference, refusals with the limit named, and every controller family on the
default LuGre scenario (issue #19 item 6, #23 class 7; formulation §11).

"Critical bristle damping" here: σ1_i = 2√(σ0·m_i) with m_i = M_ii(q = 0), the joint's own
inertia at the pose the runs start from (9.79 and 0.62 kg m² on the paper arm; the spec's
"m ≈ 0.6 kg m²" is M22): damping ratio 1 of joint i's bristle spring with the other joint held.

The reference is scipy's Radau (implicit, L-stable: any stiffness) at rtol 1e-10 on the oracle's
numpy rhs (tests/oracle/reference.py, written from the equations, not from the core).
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import nlhinf
from nlhinf.errors import InfeasibleProblemError, ParameterError
from nlhinf.study.scenario import ScenarioError, scenario_from_dict
from oracle import lugre
from oracle import reference as ref

Q0 = np.zeros(2)  # the arm hangs at rest at q = 0 (q_d = 0: absolute coordinates)
DT = 1e-3
HORIZON = 2.0
M_JOINT = np.array([8.77 + 2 * 0.51, 0.62])  # M_ii(q = 0) of the paper arm [kg m²]
RK4_LIMIT = 2.785  # |λ dt| beyond which classic RK4 amplifies a real decaying mode
AMPLITUDE, PERIOD, PHASE = np.array([20.0, 3.0]), 2.0, np.array([0.0, 1.0])


def torque(t):
    """Joint 1 swings ±0.6 rad sliding most of the time; joint 2 (|τ2| ≤ 3 N m against FS = 1.5
    N m and gravity) sticks for long stretches and breaks away again: stick–slip on both."""
    return AMPLITUDE * np.sin(2 * np.pi * t / PERIOD + PHASE)


def critical(sigma0, vs=1e-3):
    s1 = 2.0 * np.sqrt(sigma0 * M_JOINT)
    return nlhinf.LuGreFriction(sigma0=(sigma0, sigma0), sigma1=tuple(s1), vs=(vs, vs))


def core_run(plant, horizon=HORIZON):
    """The core's plant step at 1 ms, the torque sampled at each step's mid-point and held (a
    zero-order hold whose error, O(dt³) per step in the impulse, is far below what is measured)."""
    x = np.zeros(6)
    out = [x]
    for k in range(int(round(horizon / DT))):
        x = plant.step(Q0, x, torque((k + 0.5) * DT), np.zeros(6), DT)
        out.append(x)
    return np.array(out)


_REFERENCES: dict = {}


def reference(sigma0):
    """Radau at rtol 1e-10 (atol 1e-12 on q, v; 1e-16 on z ~ 1e-7) on the oracle's rhs, sampled
    at the core's steps. Its own error is far below 1e-8 rad (halving rtol moves q by < 1e-9)."""
    if sigma0 not in _REFERENCES:
        plant = nlhinf.Plant(friction=critical(sigma0))
        t = DT * np.arange(int(round(HORIZON / DT)) + 1)
        sol = solve_ivp(
            lambda tt, s: ref.plant_rhs(plant, Q0, s, torque(tt), np.zeros(6)),
            (0.0, HORIZON),
            np.zeros(6),
            method="Radau",
            rtol=1e-10,
            atol=np.array([1e-12] * 4 + [1e-16] * 2),
            t_eval=t,
        )
        assert sol.success, sol.message
        _REFERENCES[sigma0] = (plant, sol.y.T)
    return _REFERENCES[sigma0]


def stick_slip(want, vs):
    """Joint 2 sticks (|v| < vs/10) for more than a fifth of the run, joint 1 at its reversals;
    both slide (|v| > 100 vs)."""
    stuck = np.mean(np.abs(want[:, 2:4]) < 0.1 * vs, axis=0)
    return stuck[1] > 0.2 and stuck[0] > 0.0 and np.all(np.max(np.abs(want[:, 2:4]), axis=0) > 100 * vs)


def test_stuck_bristles_at_1e7_are_beyond_rk4_at_1ms():
    # Why the plant sub-steps: a stuck joint is m q̈ = −σ0 q − σ1 q̇ (formulation §11); its modes
    # λ² m + λ σ1 + σ0 = 0 at critical damping are a double root −√(σ0/m), |λ|·dt = 4.0 for joint 2
    # at σ0 = 1e7 — beyond RK4's 2.785 — and plain RK4 on the full state (the oracle's step) blows
    # up from rest under a constant torque below the static level (the joints stay stuck), while
    # the core's step holds them within their bristle deflection τ/σ0.
    fr = critical(1e7)
    lam = np.sqrt(1e7 / M_JOINT)
    assert lam[1] * DT > RK4_LIMIT
    plant = nlhinf.Plant(friction=fr)
    tau = 0.5 * np.array(fr.fc)  # below FC = (5, 1) N m: no gross sliding
    x, y = np.zeros(6), np.zeros(6)
    blew_up = False
    with np.errstate(over="ignore", invalid="ignore"):
        for _ in range(300):
            y = plant.step(Q0, y, tau, np.zeros(6), DT)
            if not blew_up:
                x = ref.plant_rk4_step(plant, Q0, x, tau, np.zeros(6), DT)
                blew_up = not np.all(np.abs(x) < 1e6)
    assert blew_up, "plain RK4 stayed bounded"
    # the core: at rest after 0.3 s, displaced by the quasi-static bristle deflection of a slow
    # push (−(FS/σ0) ln(1 − τ/FS), about τ/σ0; the step load's overshoot relaxes at critical damping)
    fs = np.array(fr.fs)
    quasi_static = -(fs / 1e7) * np.log1p(-tau / fs)
    assert np.all(np.abs(y[2:4]) < 1e-6)
    assert np.all(np.abs(y[0:2]) > 0.5 * tau / 1e7) and np.all(np.abs(y[0:2]) < 3 * quasi_static)


def test_sigma0_1e7_critical_stick_slip_matches_a_stiff_reference():
    # The target: σ0 = 1e7, vs = 1e-3, critical σ1, 2 s of stick–slip at 1 ms within 1e-5
    # rad of the stiff reference (measured 1.1e-6 rad; ERRORS).
    plant, want = reference(1e7)
    assert stick_slip(want, 1e-3)
    got = core_run(plant)
    err = np.abs(got - want)
    assert np.max(err[:, 0:2]) < 1e-5  # positions [rad]: the target
    tol_q, tol_v, tol_f = ERRORS[1e7]
    assert np.max(err[:, 0:2]) < tol_q  # and what was measured
    assert np.max(err[:, 2:4]) < tol_v  # velocities [rad/s]
    assert np.max(1e7 * err[:, 4:6]) < tol_f  # bristle force σ0 z [N m] (FS = 6 and 1.5)


# Tolerances: the measured maxima over the run (positions rad, velocities rad/s, bristle force
# σ0 z N m) times about 3. The errors come from the stick–slip transitions, where any fixed step
# is first order (the kink of |v|); measured: 1e5: 1.5e-6, 4.1e-4, 0.039; 1e6: 4.9e-7, 1.2e-4,
# 0.035; 1e7: 1.1e-6, 1.1e-5, 0.0055; 1e8: 1.6e-6, 1.2e-5, 0.016.
ERRORS = {
    1e5: (5e-6, 1.5e-3, 0.12),
    1e6: (1.5e-6, 4e-4, 0.1),
    1e7: (4e-6, 4e-5, 0.02),
    1e8: (5e-6, 4e-5, 0.05),
}


@pytest.mark.parametrize("sigma0", [1e5, 1e6, 1e8])
def test_stiff_bristles_stay_finite_bounded_and_close_to_the_reference(sigma0):
    plant, want = reference(sigma0)
    assert stick_slip(want, 1e-3)
    got = core_run(plant)
    assert np.all(np.isfinite(got))
    # bounded: never beyond the reference's own range of q and v by more than the tolerance, and
    # the bristles within their bound |z| ≤ FS/σ0 (the update is a convex combination, the spring
    # sub-stepped within RK4's region)
    err = np.abs(got - want)
    tol_q, tol_v, tol_f = ERRORS[sigma0]
    assert np.max(err[:, 0:2]) < tol_q
    assert np.max(err[:, 2:4]) < tol_v
    assert np.max(sigma0 * err[:, 4:6]) < tol_f
    fs = np.array(plant.friction.fs)
    assert np.all(np.abs(sigma0 * got[:, 4:6]) <= 1.5 * fs)


def test_a_joint_breaking_away_within_a_step_takes_the_exponential_update():
    # A large torque from rest (what an unlimited stiff PID commands): the joints are at rest at the
    # step's start (a = 0) and slide at 0.3 rad/s by its end (a·dt ≈ 5 at σ0 = 1e5, beyond RK4).
    # The fast-sliding rule looks at the velocity the first stage predicts for the end too, so
    # those joints take the exponential update: three steps agree with the stiff reference to
    # 1.5e-5 rad and 4e-4 rad/s (measured 4.7e-6 and 1.3e-4, about 3 times less; on the start
    # velocity alone the first step was off by 6.6 rad/s and a PID loop diverged in 3 ms).
    plant = nlhinf.Plant(friction=nlhinf.LuGreFriction())
    q_d, x0 = np.array([0.1, 0.3]), np.array([-0.1, -0.3, 0.0, 0.0, 0.0, 0.0])
    tau = np.array([2300.0, 150.0])
    sol = solve_ivp(
        lambda t, s: ref.plant_rhs(plant, q_d, s, tau, np.zeros(6)),
        (0.0, 3 * DT),
        x0,
        method="Radau",
        rtol=1e-10,
        atol=np.array([1e-12] * 4 + [1e-16] * 2),
        t_eval=DT * np.arange(1, 4),
    )
    x = x0
    for k in range(3):
        x = plant.step(q_d, x, tau, np.zeros(6), DT)
        assert np.max(np.abs(x[0:2] - sol.y[0:2, k])) < 1.5e-5
        assert np.max(np.abs(x[2:4] - sol.y[2:4, k])) < 4e-4
    assert np.all(lugre.decay(plant.friction, sol.y[2:4, 0]) * DT > RK4_LIMIT)


def test_bristles_beyond_the_substep_cap_are_refused_by_the_step_naming_dt():
    # σ0 = 1e14: the stuck-bristle mode bound is ≈ 1e7 1/s, 5000 sub-steps at 1 ms — beyond the
    # core's 256. The step refuses (ParameterError naming dt and the largest dt it takes), never
    # returns a state.
    plant = nlhinf.Plant(friction=critical(1e14))
    with pytest.raises(ParameterError, match="dt") as info:
        plant.step(Q0, np.zeros(6), np.zeros(2), np.zeros(6), DT)
    assert "bristles" in info.value.rule and "dt <=" in info.value.rule
    # and the largest dt it names is taken
    limit = float(info.value.rule.split("dt <= ")[1].split(" s")[0])
    assert 1e-7 < limit < DT
    assert np.all(np.isfinite(plant.step(Q0, np.zeros(6), np.zeros(2), np.zeros(6), 0.9 * limit)))


def test_a_regulator_whose_own_bristles_are_beyond_its_period_is_refused_at_load():
    # The paper's design (an RK4 regulator) on a critically damped σ0 = 1e6 model: its observer
    # carries the model's bristle spring, whose RK4 steps are stable only up to 0.94 ms (measured).
    # Refused at load naming [friction] sigma0, the period and the regulator's RK4 limit — not when
    # the run starts. (At σ0 = 1e7 the paper's synthesis itself fails, its mode test finding the
    # bristle states undetectable at working precision: a SynthesisError when the design is made.)
    s1 = [float(v) for v in 2.0 * np.sqrt(1e6 * M_JOINT)]
    table = {"friction": {"model": "lugre", "sigma0": [1e6, 1e6], "sigma1": s1, "vs": [1e-3, 1e-3]}}
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(table)
    message = str(info.value)
    assert message.startswith("[friction] sigma0: [1000000.0, 1000000.0]")
    assert "controller period 0.001 s" in message and "stable for dt <=" in message
    limit = float(message.split("stable for dt <= ")[1].split(" s")[0])
    assert 2.0**-11 < limit < 1e-3
    # at a dt within that limit the same scenario loads (binary fractions: the horizon a whole multiple)
    scenario_from_dict({**table, "simulation": {"dt": 2.0**-11, "horizon": 2.0**-7}})
    # the refusal is the bristles': the default σ0 = 1e5 with the same damping ratio loads
    soft = [float(v) for v in 2.0 * np.sqrt(1e5 * M_JOINT)]
    scenario_from_dict({"friction": {"model": "lugre", "sigma1": soft, "vs": [1e-3, 1e-3]}})


def test_a_scenario_beyond_the_plant_step_is_refused_at_load():
    # #23 class 7: refused when the scenario is read, naming the user's key, its value and the
    # limit — not after the run has started.
    s1 = 2.0 * np.sqrt(1e14 * 0.62)
    friction = {"model": "lugre", "sigma0": [1e14, 1e14], "sigma1": [s1, s1]}
    table = {"friction": friction, "controller": {"type": "pd_gravity", "kp": 100.0, "kd": 10.0}}
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(table)
    message = str(info.value)
    assert message.startswith("[friction] sigma0: [1e+14, 1e+14]") or "[friction] sigma0" in message
    assert "[simulation] dt = 0.001" in message and "dt <=" in message
    # the same bristles at a dt within reach load (binary fractions: the horizon a whole multiple)
    limit = float(message.split("dt <= ")[1].split(" s")[0])
    assert 2.0**-18 < limit
    scenario_from_dict({**table, "simulation": {"dt": 2.0**-18, "horizon": 2.0**-12}})


# ------------------------------------------------------------------------------ every family


def lugre_scenario(kind):
    """The default LuGre scenario (``[friction] model = "lugre"``, everything else default) with the
    controller of ``kind``: "hinf" designed from the scenario's [design] (the paper's design on the
    LuGre plant), every other family at its committed tuned parameters (the tuned-designs file)."""
    from dataclasses import replace

    from nlhinf.control.registry import KINDS
    from nlhinf.tuning.record import load_tuned

    base = scenario_from_dict({"friction": {"model": "lugre"}})
    if kind == "hinf":
        return base
    _, tuned, _ = load_tuned()
    params = KINDS[kind].search.params(tuned[kind], base.plant, tuple(base.q_d))
    return replace(base, controller=kind, controller_params=params)


NOT_ON_LUGRE = pytest.mark.xfail(
    strict=True,
    raises=InfeasibleProblemError,
    reason="the weighted synthesis (integral action) finds the stiff LuGre model not stabilizable at working "
    "precision; a scenario file asking for it is refused at load (test below)",
)
FAMILIES = ["hinf", "hinf_paper", pytest.param("hinf_weighted", marks=NOT_ON_LUGRE)]
FAMILIES += ["pd_gravity", "pid", "friction_observer", "adrc"]


@pytest.mark.parametrize("kind", FAMILIES)
def test_every_controller_family_runs_the_default_lugre_scenario(kind):
    # The last requirement: today's paper design diverged after 6 ms (xi_e1 = −1.9e11,
    # its observer's LuGre copy on plain RK4 while v̂ slides). Each family's run over the
    # scenario's 20 s stays finite and bounded (simulate raises DivergenceError otherwise), its
    # controller state included, and regulates: the final error is at most a third of the initial
    # 0.3 rad (LuGre's static friction leaves designs without integral action stuck short of the
    # target: the paper's design ends 0.043 rad off on joint 2).
    from nlhinf.control.registry import KINDS
    from nlhinf.study.paper import run_case

    assert set(KINDS) == {"hinf", "hinf_paper", "hinf_weighted", "pd_gravity", "pid", "friction_observer", "adrc"}
    scenario = lugre_scenario(kind)
    case = run_case(scenario)
    r = case.result
    assert np.all(np.isfinite(r.x)) and np.all(np.isfinite(r.controller_state))
    assert case.summary["max_abs_final_error"] < 0.1


def test_the_regulators_own_lugre_copy_stays_bounded_while_it_slides():
    # The paper's design on the default LuGre plant, its observer stepped by RK4 or by the
    # exponential (ETD2RK) step: ŝ' = v̂ − a(v̂) ŝ + … reaches a·dt ≈ 60 while v̂ slides, beyond
    # both integrators' explicit part; the fast-sliding joints' ŝ on the exponential update keeps ξ
    # bounded (before: xi_e1 = −1.9e11 after 6 ms). The two integrators differ only in how they
    # step the slow part, so their runs agree: positions within 1e-4 rad over the 20 s (measured
    # 3.3e-5).
    from nlhinf.study.paper import run_case

    scenario = scenario_from_dict({"friction": {"model": "lugre"}})
    design = scenario.design()
    runs = {}
    for integrator in ("rk4", "exponential"):
        controller = nlhinf.HinfRegulator(design, integrator=integrator, period=DT)
        case = run_case(scenario, controller)
        xi = case.result.controller_state
        assert np.all(np.isfinite(xi)) and np.max(np.abs(xi)) < 10.0
        assert np.max(lugre.decay(scenario.plant.friction, xi[:, 2:4]) * DT) > 10 * RK4_LIMIT
        runs[integrator] = case.result.x[:, 0:2]
    assert np.max(np.abs(runs["rk4"] - runs["exponential"])) < 1e-4


def test_a_weighted_design_the_lugre_model_defeats_is_refused_at_load():
    # #23 class 7 for the design: the weighted family's synthesis on the default LuGre model fails
    # (above); a scenario file asking for it is refused when read, naming the controller type, the
    # friction model and the synthesis's reason — not when the run starts.
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"friction": {"model": "lugre"}, "controller": {"type": "hinf_weighted"}})
    message = str(info.value)
    assert message.startswith("[controller] type = 'hinf_weighted' on [friction] model = 'lugre': its H∞ design fails")
    assert "not stabilizable" in message
    # the same family on the Dahl plant loads
    scenario_from_dict({"controller": {"type": "hinf_weighted"}})
