"""Arms from URDF files (issue #11): Pinocchio's dynamics against hand derivations, against the
hand-written TwoLinkArm, against Pinocchio's own Python bindings, and against physics
(Ṁ − 2C skew-symmetric, power balance, energy); the synthesis and the C++ closed loop for the
UR5 (6 joints) and the Panda (7 joints, fingers locked); limits, errors, scenario files.

The tests need nlhinf's optional URDF part (nlhinf._urdf) and example-robot-data. Without them
they are skipped, unless NLHINF_REQUIRE_URDF=1 (scripts/test.sh sets it, so CI cannot skip them).
The one test of the missing extra's message runs always.
"""

from __future__ import annotations

import math
import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import nlhinf
from nlhinf.models.urdf import UrdfArm, UrdfSupportError, example_robot_path, urdf_module


def _available() -> bool:
    try:
        urdf_module()
        example_robot_path("ur5")
        return True
    except (UrdfSupportError, nlhinf.ParameterError):
        return False


needs_urdf = pytest.mark.skipif(
    not _available() and os.environ.get("NLHINF_REQUIRE_URDF") != "1",
    reason="nlhinf was built without its URDF part (nlhinf._urdf) or example-robot-data is missing",
)

DATA = Path(__file__).parent / "data"
TWO_LINK = DATA / "two_link_arm.urdf"
G = 9.81
# The URDF's numbers (tests/data/two_link_arm.urdf), and the TwoLinkArm coefficients they imply,
# derived by hand for a planar 2-link chain (l1 joint-to-joint, lc centre-of-mass distances,
# I inertias about the joint axis through the centres of mass):
M1, LC1, I1, L1 = 8.0, 0.25, 0.2, 0.5
M2, LC2, I2 = 2.5, 0.2, 0.05
HAND = dict(
    m11=I1 + M1 * LC1**2 + I2 + M2 * (L1**2 + LC2**2),
    m12=I2 + M2 * LC2**2,
    m22=I2 + M2 * LC2**2,
    b=M2 * L1 * LC2,
    g1=(M1 * LC1 + M2 * L1) * G,
    g2=M2 * LC2 * G,
)

UR5_FRICTION = dict(
    fv=[2.0, 2.0, 1.5, 0.5, 0.5, 0.5], sigma1=[50.0] * 3 + [20.0] * 3, fc=[5.0, 5.0, 3.0, 1.0, 1.0, 1.0]
)
UR5_Q_D = (0.4, -0.6, 0.8, -0.5, 0.4, 0.3)
PANDA_READY = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
PANDA_Q_D = tuple(PANDA_READY + np.array([0.3, 0.2, -0.2, 0.3, 0.3, -0.2, 0.3]))
PANDA_FRICTION = dict(fv=[1.0] * 4 + [0.5] * 3, sigma1=[50.0] * 4 + [20.0] * 3, fc=[2.0] * 4 + [0.5] * 3)


def ur5():
    return UrdfArm.example("ur5")


def panda():
    return UrdfArm.example("panda")


def rand_states(rng, arm, count):
    lo = np.maximum(arm.lower_limit, -3.0)
    hi = np.minimum(arm.upper_limit, 3.0)
    for _ in range(count):
        yield rng.uniform(lo, hi), rng.uniform(-2.0, 2.0, arm.dof)


# ------------------------------------------------------------------ without the optional part


def test_missing_extra_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "nlhinf._urdf", None)  # as if nlhinf was built without it
    with pytest.raises(UrdfSupportError) as info:
        UrdfArm.from_urdf(TWO_LINK)
    message = str(info.value)
    assert "nlhinf._urdf" in message and "bootstrap.sh urdf" in message and "pip install" in message
    assert isinstance(info.value, ImportError)
    # the built-in arm needs none of it
    assert nlhinf.Plant().dof == 2


# ------------------------------------------------------------ the 2-link URDF vs TwoLinkArm


@needs_urdf
def test_two_link_urdf_matches_the_hand_written_arm():
    """M, C, G, ∂G/∂q, U and the bias of Pinocchio on the URDF equal TwoLinkArm's with the
    hand-derived coefficients, to 1e-12 (they agree to rounding: 1e-14 here)."""
    urdf = UrdfArm.from_urdf(TWO_LINK)
    hand = nlhinf.TwoLinkArm(**HAND)
    assert urdf.joint_names == ("shoulder", "elbow")
    assert HAND["m12"] == HAND["m22"]  # a rigid serial chain; the paper's arm (0.76 > 0.62) is not one
    rng = np.random.default_rng(11)
    for q, v in rand_states(rng, urdf, 50):
        np.testing.assert_allclose(urdf.mass(q), hand.mass(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(urdf.coriolis(q, v), hand.coriolis(q, v), rtol=0, atol=1e-12)
        np.testing.assert_allclose(urdf.gravity(q), hand.gravity(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(urdf.gravity_jacobian(q), hand.gravity_jacobian(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(urdf.bias(q, v), hand.bias(q, v), rtol=0, atol=1e-12)
        assert urdf.potential_energy(q) == pytest.approx(hand.potential_energy(q), abs=1e-12)


@needs_urdf
def test_two_link_closed_loop_matches_over_20_s():
    """The same regulator (P, Z, γ) on the URDF plant and on TwoLinkArm's: a 20 s disturbed
    closed loop agrees to 1e-9 in every state and torque."""
    friction = nlhinf.DahlFriction()
    hand_plant = nlhinf.Plant(nlhinf.TwoLinkArm(**HAND), friction)
    urdf_plant = nlhinf.Plant(UrdfArm.from_urdf(TWO_LINK), friction, torque_limit=math.inf)
    q_d = (0.1, 0.3)
    design = nlhinf.Problem(hand_plant, q_d).synthesize(gamma=350.0)
    runs = []
    for plant in (hand_plant, urdf_plant):
        reg = nlhinf.HinfRegulator.from_matrices(plant, q_d, design.P, design.Z, design.gamma)
        runs.append(nlhinf.simulate(plant, reg, horizon=20.0, dt=1e-3, disturbance=np.full(6, 0.1)))
    a, b = runs
    assert np.max(np.abs(a.x - b.x)) <= 1e-9
    assert np.max(np.abs(a.xi - b.xi)) <= 1e-9
    assert np.max(np.abs(a.tau - b.tau)) <= 1e-9
    assert np.max(np.abs(a.x)) > 0.1  # (the runs move: the comparison is not of two rests)


# ------------------------------------------------------ against Pinocchio's Python bindings


@needs_urdf
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_matches_pinocchio_python(name):
    """The C++ arm against Pinocchio's own Python bindings on the same file with the same joints
    locked (buildReducedModel): M, C, G, ∂G/∂q, nle, U to 1e-12 relative."""
    pin = pytest.importorskip("pinocchio")
    arm = ur5() if name == "ur5" else panda()
    full = pin.buildModelFromUrdf(arm.path)
    lock = [full.getJointId(j) for j, _ in arm.locked]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    data = model.createData()
    assert tuple(model.names[1:]) == arm.joint_names
    rng = np.random.default_rng(3)
    for q, v in rand_states(rng, arm, 20):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        scale = np.max(np.abs(M))
        np.testing.assert_allclose(arm.mass(q), M, rtol=0, atol=1e-12 * scale)
        nle = pin.nonLinearEffects(model, data, q, v)
        np.testing.assert_allclose(arm.bias(q, v), nle, rtol=0, atol=1e-12 * np.max(np.abs(nle)))
        C = pin.computeCoriolisMatrix(model, data, q, v)
        np.testing.assert_allclose(arm.coriolis(q, v), C, rtol=0, atol=1e-12 * max(1.0, np.max(np.abs(C))))
        g = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(arm.gravity(q), g, rtol=0, atol=1e-12 * np.max(np.abs(g)))
        dg = pin.computeGeneralizedGravityDerivatives(model, data, q)
        np.testing.assert_allclose(arm.gravity_jacobian(q), dg, rtol=0, atol=1e-12 * max(1.0, np.max(np.abs(dg))))
        assert arm.potential_energy(q) == pytest.approx(
            pin.computePotentialEnergy(model, data, q), rel=1e-12, abs=1e-12
        )


# --------------------------------------------------------------------------------- physics


def _mdot(arm, q, v, h=1e-6):
    return (arm.mass(q + h * v) - arm.mass(q - h * v)) / (2 * h)


@needs_urdf
@pytest.mark.parametrize("name", ["ur5", "panda", "continuous"])
def test_skew_symmetry_gradients_and_power_balance(name, tmp_path):
    """Ṁ − 2C skew-symmetric; G = ∂U/∂q and ∂G/∂q by central differences; the power balance
    d/dt(T + U) = vᵀ(τ − F) along the plant's own rhs."""
    arm = {"ur5": ur5, "panda": panda, "continuous": lambda: _continuous_arm(tmp_path)}[name]()
    n = arm.dof
    plant = nlhinf.Plant(arm, nlhinf.DahlFriction(fv=[0.7] * n, sigma1=[30.0] * n, fc=[2.0] * n), torque_limit=math.inf)
    rng = np.random.default_rng(5)
    h = 1e-6
    for q, v in rand_states(rng, arm, 10):
        Md = _mdot(arm, q, v)
        N = Md - 2.0 * arm.coriolis(q, v)
        assert np.max(np.abs(N + N.T)) <= 1e-7 * max(1.0, np.max(np.abs(Md)))
        eye = np.eye(n)
        grad_U = np.array(
            [(arm.potential_energy(q + h * eye[i]) - arm.potential_energy(q - h * eye[i])) / (2 * h) for i in range(n)]
        )
        np.testing.assert_allclose(arm.gravity(q), grad_U, rtol=0, atol=1e-6 * max(1.0, np.max(np.abs(grad_U))))
        dG = np.column_stack([(arm.gravity(q + h * eye[i]) - arm.gravity(q - h * eye[i])) / (2 * h) for i in range(n)])
        np.testing.assert_allclose(arm.gravity_jacobian(q), dG, rtol=0, atol=1e-6 * max(1.0, np.max(np.abs(dG))))
        # power balance at a state (q, v, s) with a torque τ: T = ½vᵀMv, U; F = fv v + s
        s = rng.uniform(-1, 1, n)
        tau = rng.uniform(-5, 5, n)
        x = np.concatenate([q, v, s])
        vdot = plant.rhs(np.zeros(n), x, tau, np.zeros(3 * n))[n : 2 * n]
        dE = v @ arm.mass(q) @ vdot + 0.5 * v @ Md @ v + arm.gravity(q) @ v
        F = 0.7 * v + s
        assert dE == pytest.approx(v @ (tau - F), abs=1e-6 * max(1.0, abs(v @ tau)))


@needs_urdf
def test_energy_never_increases_without_torque():
    """UR5 released from rest at the zero configuration (horizontal) with τ = 0: T + U + Σ Fd²/2σ1
    never grows (dE/dt = −fv v² − |v| Fd²/FC ≤ 0), to the RK4 step's error (1e-7 J a step)."""
    arm = ur5()
    plant = nlhinf.Plant(arm, nlhinf.DahlFriction(**UR5_FRICTION), torque_limit=math.inf)
    n = arm.dof
    q_d = np.zeros(n)
    x = np.zeros(3 * n)
    zero_tau, zero_w = np.zeros(n), np.zeros(3 * n)
    energies = [plant.stored_energy(q_d, x)]
    for _ in range(1500):
        x = plant.step(q_d, x, zero_tau, zero_w, 1e-3)
        energies.append(plant.stored_energy(q_d, x))
    energies = np.array(energies)
    assert np.max(np.diff(energies)) <= 1e-7
    assert energies[-1] < energies[0] - 1.0  # it fell and dissipated


# ------------------------------------------------------------ synthesis and closed loop, n > 2


@needs_urdf
def test_ur5_synthesis_and_regulation():
    """UR5, Dahl friction on every joint: γ-iteration, a verified design, and a 20 s closed loop
    in C++ from the zero configuration that ends within 0.05 rad of q_d (stiction leaves a small
    offset: no integral action) without leaving the URDF limits."""
    plant = nlhinf.Plant(ur5(), nlhinf.DahlFriction(**UR5_FRICTION))
    assert plant.torque_limit == (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)  # the URDF's effort limits
    problem = nlhinf.Problem(plant, UR5_Q_D, rho=200.0, v_bar=0.5)
    search = problem.gamma_iteration()
    assert search.converged and np.isfinite(search.gamma_star)
    design = problem.synthesize(1.5 * search.gamma_star)
    assert design.P.shape == (18, 18)
    assert design.residual_P < 1e-9 and design.residual_Z < 1e-9
    assert np.all(design.closed_loop_eigenvalues.real < 0)
    run = nlhinf.simulate(plant, nlhinf.HinfRegulator(design), horizon=20.0, dt=1e-3)  # q0 = 0
    assert np.max(np.abs(run.e[0])) == pytest.approx(0.8)
    assert np.max(np.abs(run.e[-1])) < 0.05
    assert np.all(np.abs(run.tau) <= np.array(plant.torque_limit) + 1e-12)
    assert run.labels()["q"][0] == "q[shoulder_pan_joint]"


@needs_urdf
def test_panda_synthesis_and_closed_loop():
    """Panda (7 joints, fingers locked): the design exists; the closed loop from the ready pose
    brings every joint closer to q_d (the error at least halves) within 20 s — it does not reach
    it: with the unit weights of (28)–(29) the observer trusts a 1 rad measurement noise as much
    as a 1 N m torque disturbance, so its position estimate is slow, and stiction holds the rest."""
    arm = panda()
    assert arm.dof == 7 and "panda_finger_joint1" not in arm.joint_names
    plant = nlhinf.Plant(arm, nlhinf.DahlFriction(**PANDA_FRICTION))
    problem = nlhinf.Problem(plant, PANDA_Q_D, rho=100.0, v_bar=0.5)
    search = problem.gamma_iteration()
    design = problem.synthesize(1.5 * search.gamma_star)
    assert design.residual_P < 1e-9 and design.residual_Z < 1e-9
    run = nlhinf.simulate(plant, nlhinf.HinfRegulator(design), horizon=20.0, dt=1e-3, q0=PANDA_READY)
    assert np.max(np.abs(run.e[-1])) < 0.5 * np.max(np.abs(run.e[0]))


@needs_urdf
def test_literal_problem_names_every_joint():
    """v̄ = 0 (the literal paper) is infeasible for any n: the diagnosis names the conserved
    Dahl quantity of each of the six joints."""
    plant = nlhinf.Plant(ur5(), nlhinf.DahlFriction(**UR5_FRICTION))
    with pytest.raises(nlhinf.InfeasibleProblemError) as info:
        nlhinf.Problem(plant, UR5_Q_D, v_bar=0.0).gamma_iteration()
    assert "joint(s) 1, 2, 3, 4, 5, 6" in str(info.value)


@needs_urdf
def test_batch_is_the_single_run_and_variations_scale_the_inertias():
    arm = ur5()
    nominal = nlhinf.Plant(arm, nlhinf.DahlFriction(**UR5_FRICTION))
    up = nominal.varied("+5%")
    q = np.array(UR5_Q_D)
    # every body's inertia (and the friction) × 1.05: M and G scale exactly by 1.05
    np.testing.assert_allclose(up.arm.mass(q), 1.05 * arm.mass(q), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(up.arm.gravity(q), 1.05 * arm.gravity(q), rtol=1e-13, atol=1e-13)
    assert set(nominal.coefficients()) >= {f"arm.inertia_scale[{j}]" for j in arm.joint_names}
    plants = [nominal.varied("random", seed=s) for s in range(3)]
    reg = nlhinf.HinfRegulator(nlhinf.Problem(nominal, UR5_Q_D, rho=200.0, v_bar=0.5).synthesize(400.0))
    batch = nlhinf.simulate_batch(plants, reg, horizon=0.5, dt=1e-3, threads=2)
    assert batch.meta["joint_limit_violations"] == [None] * 3
    for i, p in enumerate(plants):
        single = nlhinf.simulate(p, reg, horizon=0.5, dt=1e-3)
        assert np.array_equal(batch[i].x, single.x) and np.array_equal(batch[i].tau, single.tau)


@needs_urdf
def test_pd_gravity_on_a_urdf_arm_holds_the_arm():
    """PD + gravity from the URDF's G: the UR5 held near q_d (gravity exactly compensated at q_d)."""
    plant = nlhinf.Plant(ur5(), nlhinf.DahlFriction(**UR5_FRICTION))
    pd = nlhinf.PDGravity(plant, UR5_Q_D, kp=[400.0] * 3 + [50.0] * 3, kd=[60.0] * 3 + [5.0] * 3)
    np.testing.assert_allclose(pd.equilibrium_torque, plant.arm.gravity(np.array(UR5_Q_D)), rtol=1e-14, atol=1e-12)
    run = nlhinf.simulate(plant, pd, horizon=5.0, dt=1e-3, q0=UR5_Q_D)
    assert np.max(np.abs(run.e)) < 1e-6  # it starts at q_d at rest: nothing moves


# ------------------------------------------------------------------------ limits from the URDF


def _urdf_limits(path, names):
    root = ET.parse(path).getroot()
    out = {}
    for j in root.iter("joint"):
        lim = j.find("limit")
        if j.get("name") in names and lim is not None:
            out[j.get("name")] = {k: float(lim.get(k)) for k in ("lower", "upper", "effort", "velocity")}
    return [out[n] for n in names]


@needs_urdf
@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_limits_are_the_files(name):
    """Limits read by Pinocchio equal the numbers in the file (read here with ElementTree)."""
    arm = ur5() if name == "ur5" else panda()
    lim = _urdf_limits(arm.path, arm.joint_names)
    for key, got in (
        ("lower", arm.lower_limit),
        ("upper", arm.upper_limit),
        ("effort", arm.effort_limit),
        ("velocity", arm.velocity_limit),
    ):
        np.testing.assert_array_equal(got, [entry[key] for entry in lim])


@needs_urdf
def test_a_run_that_leaves_the_joint_limits_raises():
    """PD pushing the 2-link URDF arm's shoulder beyond ±3.1416 rad: JointLimitError naming the
    joint; joint_limits="ignore" lets the run finish; a start outside the limits is refused."""
    plant = nlhinf.Plant(UrdfArm.from_urdf(TWO_LINK), nlhinf.DahlFriction())
    pd = nlhinf.PDGravity(plant, (3.3, 0.0), kp=50.0, kd=40.0)
    with pytest.raises(nlhinf.JointLimitError) as info:
        nlhinf.simulate(plant, pd, horizon=3.0, dt=1e-3)
    assert info.value.joint == "shoulder" and info.value.kind == "position" and info.value.limit == 3.1416
    assert info.value.result.q.shape == (3001, 2)
    nlhinf.simulate(plant, pd, horizon=3.0, dt=1e-3, joint_limits="ignore")
    with pytest.raises(nlhinf.ParameterError, match="outside its limits"):
        nlhinf.simulate(plant, pd, horizon=1.0, q0=(4.0, 0.0))
    with pytest.raises(nlhinf.ParameterError) as bad:
        nlhinf.simulate(plant, pd, horizon=1.0, joint_limits="warn")
    assert bad.value.name == "joint_limits"


# ----------------------------------------------------------------------------------- errors


def _write(tmp_path, name, body):
    path = tmp_path / name
    path.write_text(f'<?xml version="1.0"?>\n<robot name="t">\n{body}\n</robot>\n')
    return path


def _link(name, mass=1.0, inertia=0.01, com="0 0 -0.2"):
    if mass is None:
        return f'<link name="{name}"/>'
    return (
        f'<link name="{name}"><inertial><origin xyz="{com}"/><mass value="{mass}"/>'
        f'<inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial></link>'
    )


def _joint(name, parent, child, kind="revolute", extra='<limit lower="-2" upper="2" effort="10" velocity="3"/>'):
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/>{extra}</joint>'
    )


def _continuous_arm(tmp_path):
    body = "\n".join(
        [
            _link("base", None),
            _link("a"),
            _link("b"),
            _joint("j1", "base", "a"),
            _joint("j2", "a", "b", kind="continuous", extra=""),
        ]
    )
    return UrdfArm.from_urdf(_write(tmp_path, "continuous.urdf", body))


@needs_urdf
def test_a_continuous_joint_is_an_angle(tmp_path):
    """A continuous joint (Pinocchio's (cos θ, sin θ)) has coordinate θ: the dynamics equal the
    same arm with a revolute joint, and its limits are ±inf."""
    cont = _continuous_arm(tmp_path)
    body = "\n".join(
        [
            _link("base", None),
            _link("a"),
            _link("b"),
            _joint("j1", "base", "a"),
            _joint("j2", "a", "b", extra='<limit lower="-100" upper="100" effort="10" velocity="3"/>'),
        ]
    )
    rev = UrdfArm.from_urdf(_write(tmp_path, "revolute.urdf", body))
    assert cont.lower_limit[1] == -math.inf and cont.upper_limit[1] == math.inf
    rng = np.random.default_rng(1)
    for q, v in rand_states(rng, rev, 10):
        q[1] = rng.uniform(-7, 7)
        np.testing.assert_allclose(cont.mass(q), rev.mass(q), rtol=0, atol=1e-14)
        np.testing.assert_allclose(cont.bias(q, v), rev.bias(q, v), rtol=0, atol=1e-13)
        np.testing.assert_allclose(cont.gravity_jacobian(q), rev.gravity_jacobian(q), rtol=0, atol=1e-13)


@needs_urdf
def test_bad_inputs_are_named(tmp_path):
    def raises(name, **kwargs):
        with pytest.raises(nlhinf.ParameterError) as info:
            UrdfArm.from_urdf(**kwargs)
        assert info.value.name == name, info.value
        return str(info.value)

    assert "no such file" in raises("path", path=tmp_path / "missing.urdf")
    assert "directory" in raises("path", path=tmp_path)
    garbage = tmp_path / "garbage.urdf"
    garbage.write_text("this is not xml")
    assert "not a URDF" in raises("path", path=garbage)
    assert "no such joint" in raises("joints", path=TWO_LINK, joints=["shoulder", "wrist"])
    assert "kinematic order" in raises("joints", path=TWO_LINK, joints=["elbow", "shoulder"])
    assert "twice" in raises("joints", path=TWO_LINK, joints=["shoulder", "shoulder"])
    assert "limits" in raises("locked[elbow]", path=TWO_LINK, locked={"elbow": 4.0})
    assert "also in joints" in raises("locked", path=TWO_LINK, joints=["shoulder", "elbow"], locked={"elbow": 0.0})
    assert "no such joint" in raises("locked", path=TWO_LINK, locked={"wrist": 0.0})
    assert "no joint" in raises("joints", path=TWO_LINK, locked={"shoulder": 0.0, "elbow": 0.0})
    assert raises("gravity", path=TWO_LINK, gravity=(0.0, -9.81))
    floating = _write(
        tmp_path,
        "floating.urdf",
        "\n".join(
            [
                _link("base", None),
                _link("a"),
                _link("b"),
                _joint("free", "base", "a", kind="floating", extra=""),
                _joint("j", "a", "b"),
            ]
        ),
    )
    message = raises("joints", path=floating)
    assert "free" in message and "revolute, continuous or prismatic" in message
    # locking the floating joint at its neutral configuration leaves a valid 1-joint arm
    assert UrdfArm.from_urdf(floating, joints=["j"]).dof == 1
    massless = _write(
        tmp_path,
        "massless.urdf",
        "\n".join(
            [_link("base", None), _link("a"), _link("tip", None), _joint("j1", "base", "a"), _joint("j2", "a", "tip")]
        ),
    )
    assert "not positive definite" in raises("arm", path=massless)
    with pytest.raises(TypeError):
        UrdfArm.from_urdf(3)
    with pytest.raises(TypeError):
        UrdfArm.from_urdf(TWO_LINK, joints="shoulder")
    with pytest.raises(TypeError):
        UrdfArm.from_urdf(TWO_LINK, locked={"elbow": "zero"})
    arm = UrdfArm.from_urdf(TWO_LINK)
    with pytest.raises(nlhinf.ParameterError) as info:
        arm.mass(np.zeros(3))
    assert info.value.name == "q"
    with pytest.raises(nlhinf.ParameterError) as info:
        nlhinf.Plant(arm, nlhinf.DahlFriction(fv=[1.0] * 3, sigma1=[1.0] * 3, fc=[1.0] * 3))
    assert info.value.name == "friction"


@needs_urdf
def test_pickle_round_trip():
    import pickle

    plant = nlhinf.Plant(panda(), nlhinf.DahlFriction(**PANDA_FRICTION))
    again = pickle.loads(pickle.dumps(plant))
    q = np.array(PANDA_Q_D)
    np.testing.assert_array_equal(again.arm.mass(q), plant.arm.mass(q))
    assert again.arm.joint_names == plant.arm.joint_names and again.torque_limit == plant.torque_limit


# ------------------------------------------------------------------------------ scenario files

UR5_SCENARIO = """
[robot]
urdf = "example-robot-data:ur5"

[friction]
model = "dahl"
fv = [9.0, 2.0, 1.5, 0.5, 0.5, 0.5]
sigma1 = [50.0, 50.0, 50.0, 20.0, 20.0, 20.0]
fc = 1.0

[friction.shoulder_pan_joint]
fv = 2.0
fc = 5.0

[friction.shoulder_lift_joint]
fc = 5.0

[friction.elbow_joint]
fc = 3.0

[design]
rho = 200.0
gamma = 380.0
v_bar = 0.5

[target.q_d]
shoulder_pan_joint = 0.4
shoulder_lift_joint = -0.6
elbow_joint = 0.8
wrist_1_joint = -0.5
wrist_2_joint = 0.4
wrist_3_joint = 0.3

[initial]
q = { elbow_joint = 0.1 }

[simulation]
horizon = 0.5
"""


@needs_urdf
def test_scenario_with_a_urdf_robot(tmp_path):
    path = tmp_path / "ur5.toml"
    path.write_text(UR5_SCENARIO)
    s = nlhinf.load_scenario(path)
    assert s.plant.dof == 6 and s.plant.arm.joint_names[0] == "shoulder_pan_joint"
    assert s.plant.friction == nlhinf.DahlFriction(**UR5_FRICTION)  # the tables override the lists
    assert s.q_d == UR5_Q_D and s.q0 == (0.0, 0.0, 0.1, 0.0, 0.0, 0.0)
    assert s.plant.torque_limit == (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
    again = nlhinf.study.scenario.scenario_from_dict(
        __import__("tomllib").loads(nlhinf.study.scenario.scenario_to_toml(s))
    )
    assert again.plant.arm.path == s.plant.arm.path and again.plant.friction == s.plant.friction
    assert again.q_d == s.q_d and again.plant.torque_limit == s.plant.torque_limit

    from nlhinf.cli import main

    out = tmp_path / "out"
    assert main(["simulate", str(path), "--out", str(out)]) == 0
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert "q[shoulder_pan_joint]" in header and "tau[wrist_3_joint]" in header


@needs_urdf
def test_synthesize_command_on_a_urdf_scenario(tmp_path, capsys):
    """`nlhinf synthesize --plant` with a URDF scenario designs for its 6 joints: q_d from the file's
    [target] unless --q-d gives 6 values; a wrong count is one line naming --q-d, exit code 2."""
    import json

    from nlhinf.cli import main

    path = tmp_path / "ur5.toml"
    path.write_text(UR5_SCENARIO)
    common = ["synthesize", "--plant", str(path), "--rho", "200", "--v-bar", "0.5", "--gamma", "377", "--no-gamma-star"]
    assert main(common + ["--out", str(tmp_path / "a.json")]) == 0
    design = json.loads((tmp_path / "a.json").read_text())
    assert design["q_d"] == list(UR5_Q_D) and np.shape(design["P"]) == (18, 18)
    q_d = ["0.1", "0.2", "0.3", "0.0", "0.0", "0.0"]
    assert main(common + ["--q-d", *q_d, "--out", str(tmp_path / "b.json")]) == 0
    assert json.loads((tmp_path / "b.json").read_text())["q_d"] == [float(v) for v in q_d]
    capsys.readouterr()
    assert main(common + ["--q-d", "0.1", "0.3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--q-d" in err[0] and "(6,)" in err[0]


@needs_urdf
@pytest.mark.parametrize(
    "change, message",
    [
        ("[friction.wrist_9_joint]\nfv = 1.0", "[friction.wrist_9_joint]"),
        ("[friction.wrist_1_joint]\nsigma0 = 1.0", "not a parameter of the dahl model"),
        ("", None),
    ],
)
def test_scenario_errors_name_the_key(tmp_path, change, message):
    text = UR5_SCENARIO + "\n" + change
    if message is None:  # q_d is required for a URDF arm
        text = text[: text.index("[target.q_d]")] + text[text.index("[initial]") :]
        message = "[target] q_d: required"
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(nlhinf.ScenarioError) as info:
        nlhinf.load_scenario(path)
    assert message in str(info.value)


@needs_urdf
def test_scenario_relative_urdf_path_and_bad_robot_keys(tmp_path):
    (tmp_path / "arm.urdf").write_text(TWO_LINK.read_text())
    path = tmp_path / "two.toml"
    path.write_text(
        '[robot]\nurdf = "arm.urdf"\n\n[friction]\nfv = 1.0\nsigma1 = 1.0\nfc = 1.0\n\n[target]\nq_d = [0.1, 0.3]\n'
    )
    assert nlhinf.load_scenario(path).plant.arm.joint_names == ("shoulder", "elbow")
    path.write_text('[robot]\nurdf = "arm.urdf"\nm11 = 3.0\n\n[target]\nq_d = [0.1, 0.3]\n')
    with pytest.raises(nlhinf.ScenarioError, match=r"\[robot\] m11"):
        nlhinf.load_scenario(path)
    path.write_text('[robot]\nurdf = "nowhere.urdf"\n\n[target]\nq_d = [0.1, 0.3]\n')
    with pytest.raises(nlhinf.ScenarioError, match=r"\[robot\] urdf: no such file"):
        nlhinf.load_scenario(path)
    path.write_text('[robot]\njoints = ["a"]\n')
    with pytest.raises(nlhinf.ScenarioError, match=r"\[robot\] joints: only for a URDF arm"):
        nlhinf.load_scenario(path)


@needs_urdf
def test_lugre_friction_on_a_urdf_arm():
    """LuGre friction per joint on the UR5, the regulator designed on the Dahl model (the stiff
    bristles stay out of the observer, formulation §5): 1 s at a 0.1 ms plant step (the UR5's
    light wrist makes σ1/M of the bristle damping stiff for a 1 ms explicit step), controller at
    1 kHz; the run stays bounded and moves towards q_d."""
    n = 6
    lugre = nlhinf.LuGreFriction(
        sigma0=[1e4] * n,
        sigma1=[100.0] * n,
        sigma2=UR5_FRICTION["fv"],
        fc=UR5_FRICTION["fc"],
        fs=[1.2 * f for f in UR5_FRICTION["fc"]],
        vs=[0.05] * n,
    )
    true = nlhinf.Plant(ur5(), lugre)
    nominal = nlhinf.Plant(ur5(), nlhinf.DahlFriction(**UR5_FRICTION))
    reg = nlhinf.HinfRegulator(nlhinf.Problem(nominal, UR5_Q_D, rho=200.0, v_bar=0.5).synthesize(377.0))
    run = nlhinf.simulate(true, reg, horizon=1.0, dt=1e-4, control_every=10)
    assert run.friction_state == "z" and run.labels()["s"][0] == "z[shoulder_pan_joint]"
    assert np.max(np.abs(run.e[-1])) < 0.6 * np.max(np.abs(run.e[0]))


@needs_urdf
@pytest.mark.parametrize("family", ["pd", "pid", "friction_observer"])
def test_baselines_regulate_a_urdf_arm(family):
    """The baselines of issue #10 run on a URDF arm's plant through the same C++ loop: the UR5 with
    Dahl friction, noise-free, from the zero configuration to q_d with gains of a 4 rad/s loop per
    joint (kp = 16 M_ii, kd = 8 M_ii at q_d), inside the URDF's velocity and effort limits. At rest
    PD + gravity balances kp e against a Dahl force of at most FC, so |e_i| <= FC_i / kp_i; the
    integral of the PID removes most of that offset, the friction observer's F-hat nearly all."""
    arm = ur5()
    plant = nlhinf.Plant(arm, nlhinf.DahlFriction(**UR5_FRICTION))
    n = arm.dof
    m = np.diag(arm.mass(np.array(UR5_Q_D)))
    kp, kd = 16.0 * m, 8.0 * m
    controller = {
        "pd": lambda: nlhinf.PDGravity(plant, UR5_Q_D, kp=kp, kd=kd),
        "pid": lambda: nlhinf.PID(plant, UR5_Q_D, kp=kp, ki=3.0 * kp, kd=kd),
        "friction_observer": lambda: nlhinf.FrictionObserverPD(plant, UR5_Q_D, kp=kp, kd=kd),
    }[family]()
    np.testing.assert_array_equal(controller.torque_limit, arm.effort_limit)
    result = nlhinf.simulate(plant, controller, horizon=10.0, q0=np.zeros(n))  # raises beyond a URDF limit
    result.raise_if_diverged()
    offset_bound = np.array(UR5_FRICTION["fc"]) / kp
    final = np.abs(result.e[-1])
    if family == "pd":
        assert np.all(final <= offset_bound + 1e-6)
        assert np.all(final >= 0.05 * offset_bound)  # the friction really holds it off q_d
    elif family == "pid":
        assert np.all(final <= 0.5 * offset_bound)
    else:
        assert np.all(final <= 2e-3)
    assert np.all(np.abs(result.tau) <= arm.effort_limit + 1e-9)
