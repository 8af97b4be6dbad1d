"""The tuning families' search boxes scaled by the arm (issue #20).

- The weighted H∞ family's weights per joint (:func:`nlhinf.control.hinf_kinds.arm_scaled_weights`):
  the identity on the paper's arm at 1 ms (the committed tuned designs keep their meaning); the
  claimed invariance checked against an independent LQR/Kalman construction of the joint's
  linear double integrator; measured on the UR5, the box's centre is no longer too fast for 1 ms.
- The friction-observer family's ω floor (:func:`nlhinf.control.friction_observer.joint_omegas`):
  the identity on the paper's arm; on the Panda's true (sigmoid) plant a point that left joint 7
  off target now comes to rest.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

import nlhinf
from nlhinf.control.friction_observer import FLOOR_PERIOD, OMEGA_PERIOD_LIMIT, REST_STIFFNESS_FACTOR, joint_omegas
from nlhinf.control.hinf_kinds import REFERENCE_INERTIA, REFERENCE_PERIOD, arm_scaled_weights
from nlhinf.control.registry import KINDS, OMEGA, joint_inertia, modal_gains, read_params
from nlhinf.tuning import get_family

Q_D = (0.1, 0.3)
ROBOTS = Path(__file__).resolve().parents[1] / "docs" / "robots"  # whatever the working folder
POINT = {"u": 0.005, "e": 40.0, "v": 2.0, "i": 10.0, "noise": 2e-3, "friction": 100.0, "torque": 1.0}


# ----------------------------------------------------------------------------- weighted H∞


def test_the_scaling_is_the_identity_on_the_paper_arm_at_1_ms():
    plant = nlhinf.Plant(torque_limit=40.0)
    search = KINDS["hinf_weighted"].search
    for q_d in (Q_D, (0.0, 0.0), (1.0, 3.0), (-2.0, -1.5)):
        params = search.params({k: POINT[k] for k in POINT if k != "torque"}, plant, q_d, period=REFERENCE_PERIOD)
        assert {k: params[k] for k in POINT} == POINT  # the same floats, not per-joint tuples


def _lqr_poles(m, wu, we, wv, wi):
    """Closed-loop poles of the LQR of σ̇ = e, ė = v, m v̇ = u with ∫ W_i²σ² + W_e²e² + W_v²v² + W_u²u² dt."""
    a = np.array([[0, 1, 0], [0, 0, 1], [0, 0, 0]], dtype=float)
    b = np.array([[0.0], [0.0], [1.0 / m]])
    q = np.diag([wi**2, we**2, wv**2])
    r = np.array([[wu**2]])
    p = sla.solve_continuous_are(a, b, q, r)
    return np.sort_complex(np.linalg.eigvals(a - b @ np.linalg.solve(r, b.T @ p)))


def _kalman_poles(m, wn, wd, wf):
    """Poles of the stationary Kalman filter of ė = v, m v̇ = −s + W_d w1, ṡ = W_f w2, y = e + W_n w0."""
    a = np.array([[0, 1, 0], [0, 0, -1.0 / m], [0, 0, 0]], dtype=float)
    g = np.array([[0.0, 0.0], [wd / m, 0.0], [0.0, wf]])
    c = np.array([[1.0, 0.0, 0.0]])
    s = sla.solve_continuous_are(a.T, c.T, g @ g.T, np.array([[wn**2]]))
    return np.sort_complex(np.linalg.eigvals(a - s @ c.T @ c / wn**2))


@pytest.mark.parametrize("inertia", [0.0067, 0.079, 1.0, 30.0])
@pytest.mark.parametrize("period", [0.5e-3, 1e-3, 4e-3])
def test_a_scaled_joint_is_the_reference_joint_slowed_by_the_period_ratio(inertia, period):
    # the reference joint is the nearest one inside REFERENCE_INERTIA at 1 ms (the rule stated in
    # arm_scaled_weights); its LQR and Kalman poles, divided by c = T/T_ref, are the scaled
    # joint's. The Riccati solutions are well conditioned here (cond ≲ 1e8 at W_u = 5e-3), so 1e-6.
    c = period / REFERENCE_PERIOD
    m_ref = float(np.clip(inertia / c**2, *REFERENCE_INERTIA))
    w = arm_scaled_weights(POINT, [inertia], period)
    one = {k: (v[0] if isinstance(v, tuple) else v) for k, v in w.items()}
    ref = _lqr_poles(m_ref, POINT["u"], POINT["e"], POINT["v"], POINT["i"])
    got = _lqr_poles(inertia, one["u"], one["e"], one["v"], one["i"])
    np.testing.assert_allclose(got, ref / c, rtol=1e-6)
    ref = _kalman_poles(m_ref, POINT["noise"], POINT["torque"], POINT["friction"])
    got = _kalman_poles(inertia, one["noise"], one["torque"], one["friction"])
    np.testing.assert_allclose(got, ref / c, rtol=1e-6)


def test_per_joint_weights_are_accepted_as_controller_keys():
    kind = KINDS["hinf_weighted"]
    params = read_params(kind, {"u": [0.003, 0.01], "torque": [1.0, 0.5]}, 2)
    assert params["u"] == (0.003, 0.01) and params["torque"] == (1.0, 0.5)
    ctrl = kind.make(nlhinf.Plant(torque_limit=40.0), Q_D, params)
    np.testing.assert_array_equal(ctrl.design.weights.u, [0.003, 0.01])


@pytest.fixture(scope="module")
def ur5_spec():
    from nlhinf.tuning.spec import load_spec

    return load_spec(ROBOTS / "ur5_spec.toml").checked()


def test_on_the_ur5_the_box_centre_is_no_longer_too_fast_for_1_ms(ur5_spec, monkeypatch):
    # measured (issue #20): with the paper arm's weights unscaled, the centre of the box gives a
    # regulator 17× too fast for 1 ms on the UR5; scaled, it builds with |λ|·T ≈ 1.0 (≤ 2)
    from nlhinf.control import hinf_kinds
    from nlhinf.tuning.tune import design_context

    family = get_family("hinf_weighted")
    centre = family.params_at([0.5] * family.dim)
    ctrl = family.make(centre, design_context(ur5_spec))
    assert ctrl.design.regulator_speed * ur5_spec.period <= 2.0
    monkeypatch.setattr(hinf_kinds, "REFERENCE_INERTIA", (1e-9, 1e9))  # no joint scaled
    with pytest.raises(nlhinf.errors.RegulatorTooFastError):
        family.make(centre, design_context(ur5_spec))


# ----------------------------------------------------------------------------- friction observer


def test_the_friction_observer_floor_is_the_identity_on_the_paper_arm():
    plant = nlhinf.Plant(torque_limit=40.0)
    m = joint_inertia(plant, Q_D)
    np.testing.assert_array_equal(joint_omegas(OMEGA.low, m, plant.friction), [OMEGA.low, OMEGA.low])
    point = {"omega": 3.0, "zeta": 0.7, "alpha_ratio": 0.2, "tf": 0.01}
    params = KINDS["friction_observer"].search.params(point, plant, Q_D)
    g = modal_gains(m, 3.0, 0.7, 0.6)
    np.testing.assert_array_equal(params["kp"], g["kp"])
    np.testing.assert_array_equal(params["kd"], g["kd"])


@pytest.fixture(scope="module")
def panda_spec():
    from nlhinf.tuning.spec import load_spec

    return load_spec(ROBOTS / "panda_spec.toml").checked()


def test_on_the_panda_the_floored_friction_observer_comes_to_rest(panda_spec):
    # A PD-like point (α = 0) of the shared box: with the plain modal gains joint 7's Kp = 2.9 N m/rad
    # is below its Dahl observer's at-rest spring σ1 = 88 N m/rad, and the joint is left 0.076 rad
    # off (F̂ latched at FC = 0.23 N m: FC/Kp = 0.079, measured). With the floor every joint
    # settles on the sigmoid true plant. Each joint's Kp is at least REST_STIFFNESS_FACTOR·σ1 (every
    # floor is within the 1 ms loop's reach here: the largest, joint 7's, is 162 rad/s).
    from nlhinf.tuning import evaluate
    from nlhinf.tuning.tune import design_context

    spec = panda_spec
    point = {"omega": 20.96, "zeta": 0.56, "alpha_ratio": 0.0, "tf": 0.005}
    family = get_family("friction_observer")
    floored = family.make(point, design_context(spec))
    m = joint_inertia(spec.plant, spec.q_d)
    sigma1 = np.asarray(spec.plant.friction.sigma1)
    assert np.all(np.sqrt(REST_STIFFNESS_FACTOR * sigma1 / m) * FLOOR_PERIOD <= OMEGA_PERIOD_LIMIT)
    assert np.all(floored.kp >= REST_STIFFNESS_FACTOR * sigma1 * (1 - 1e-12))
    g = modal_gains(m, point["omega"], point["zeta"])
    plain = nlhinf.FrictionObserverPD(spec.plant, spec.q_d, kp=g["kp"], kd=g["kd"], tf=0.005)
    assert evaluate(floored, spec, point).values["stable"] == 1.0
    assert evaluate(plain, spec, point).values["stable"] == 0.0


# ----------------------------------------------------------------------------- the committed robot files


@pytest.mark.parametrize("robot", ["ur5", "panda"])
@pytest.mark.parametrize("family", ["hinf_weighted", "friction_observer"])
def test_the_committed_robot_designs_re_evaluate_to_their_margins(robot, family):
    # docs/robots/<robot>_tuned.json (nlhinf tune, budget 150, seed 0) was written with the scaled
    # boxes: each scaled family's design, rebuilt from its parameters and scored now, has the
    # margins the file states (the same deterministic runs: to rounding)
    import math

    from nlhinf.tuning import build, evaluate
    from nlhinf.tuning.record import load_tuned

    spec, params, record = load_tuned(ROBOTS / f"{robot}_tuned.json")
    entry = record["families"][family]
    assert entry["evaluations"] == spec.budget == 150 and entry["seed"] == 0
    ev = evaluate(build(family, params[family], spec), spec, params[family])
    assert ev.meets_spec == entry["meets_spec"]
    for k, v in entry["margins"].items():
        assert (v is None and ev.margins[k] == -math.inf) or ev.margins[k] == pytest.approx(v, rel=1e-9, abs=1e-12), k


def test_a_box_edge_is_inside_the_box():
    # exp(log(1.01) + (log 10 − log 1.01)) is 10.000000000000002 in floating point: a tuner point at
    # the edge must still be a point a tuned file may hold (load_tuned checks the box)
    from nlhinf.control.registry import Parameter

    for p in (Parameter("gamma_ratio", 1.01, 10.0), Parameter("rho", 0.1, 1e4), Parameter("v", 0.0, 10.0, log=False)):
        assert p.value(1.0) == p.high  # at the edge, not past it (exp(log 0.1) = 0.10000000000000002 is inside)
        assert all(p.low <= p.value(u) <= p.high for u in np.linspace(0.0, 1.0, 1001))
