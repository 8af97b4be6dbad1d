// The controllers of the core without Python: the H∞ regulator (33)–(34), PD + gravity, the
// type-erased AnyController and the checked real-time step. Expected values are worked by hand
// from the formulation, or stored values of the independent numpy oracle (reference_values.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "allocation_counter.hpp"
#include "nlhinf/control/tracking.hpp"
#include "nlhinf/nlhinf.hpp"
#include "reference_values.hpp"

namespace {

using namespace nlhinf;
using DahlPlant = Plant<TwoLinkArm, DahlFriction<2>>;
using LuGrePlant = Plant<TwoLinkArm, LuGreFriction<2>>;
using Hinf = HinfRegulator<DahlPlant>;
using HinfLuGre = HinfRegulator<LuGrePlant>;
using PD = PdGravity<TwoLinkArm>;
const Vec2 kTarget(0.1, 0.3);

Mat<6> spd(double diag, double off) {
  Mat<6> A = Mat<6>::Constant(off);
  A.diagonal().setConstant(diag);
  return A;
}

DahlPlant paper_plant() { return {TwoLinkArm(), paper_friction()}; }

LuGrePlant soft_lugre_plant() {  // soft bristles: an observer on this model is not stiff
  return {TwoLinkArm(), LuGreFriction<2>(Vec2(20.0, 10.0), Vec2(3.0, 2.0), Vec2(1.0, 1.2), Vec2(5.0, 1.0),
                                         Vec2(6.0, 1.5), Vec2(0.1, 0.1))};
}

// ------------------------------------------------------------------------------ H∞ regulator

TEST(HinfRegulator, ZeroIsAnEquilibriumAndTheTorqueIsGravityAtTheTarget) {
  const Hinf reg(paper_plant(), spd(3.0, 0.1), spd(2.0, 0.2), 350.0, kTarget);
  auto d = reg.createData();
  Vec<6> dxi;
  reg.rhs(d, Vec<6>::Zero(), kTarget, dxi);
  EXPECT_EQ(dxi.norm(), 0.0) << "ξ = 0, y = q_d is an equilibrium of (33)";
  EXPECT_EQ(reg.control(d, Vec<6>::Zero()).norm(), 0.0);
  auto ad = TwoLinkArm().createData();
  const Vec2 G = TwoLinkArm().gravity(ad, kTarget);
  EXPECT_EQ(reg.equilibrium_torque(), G);
  reg.reset(d, Vec2(0.5, -0.5));  // ξ(0) = 0 whatever y(0) (the paper's choice)
  EXPECT_EQ(reg.state(d), Vec<6>::Zero());
  EXPECT_EQ(reg.step(d, kTarget, 1e-3), G);
}

TEST(HinfRegulator, ControlIsMinusMinvTimesTheVelocityBlockOfPXi) {
  // (34): u = −g2ᵀ P ξ = −M⁻¹(q_d + ê) (Pξ)_v, worked with the 2×2 inverse written out.
  const Mat<6> P = spd(3.0, 0.1);
  const Hinf reg(paper_plant(), P, spd(2.0, 0.2), 350.0, kTarget);
  auto d = reg.createData();
  Vec<6> xi;
  xi << 0.2, -0.1, 0.3, 0.05, -0.4, 0.6;
  const Vec<6> s = P * xi;
  const double c2 = std::cos(kTarget[1] + xi[1]);
  const double m11 = 8.77 + 1.02 * c2, m12 = 0.76 + 0.51 * c2, m22 = 0.62, det = m11 * m22 - m12 * m12;
  const Vec2 u = reg.control(d, xi);
  EXPECT_NEAR(u[0], -(m22 * s[2] - m12 * s[3]) / det, 1e-13);
  EXPECT_NEAR(u[1], -(-m12 * s[2] + m11 * s[3]) / det, 1e-13);
}

TEST(HinfRegulator, RhsAgreesWithTheOracleAwayFromZeroAndNearGammaOne) {
  ASSERT_FALSE(reference::hinf_cases.empty());
  for (const auto& c : reference::hinf_cases) {
    const Hinf reg(paper_plant(), Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(c.P),
                   Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(c.Z), c.gamma, Vec2(c.q_d));
    auto d = reg.createData();
    const Vec<6> xi = Eigen::Map<const Vec<6>>(c.xi);
    Vec<6> dxi;
    Vec2 u;
    reg.rhs(d, xi, Vec2(c.y), dxi, &u);
    const Vec<6> want = Eigen::Map<const Vec<6>>(c.rhs);
    EXPECT_LT((dxi - want).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, want.cwiseAbs().maxCoeff())) << c.name;
    EXPECT_LT((u - Vec2(c.u)).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, Vec2(c.u).cwiseAbs().maxCoeff())) << c.name;
    // one step: τ from ξ_k, then ξ advanced by RK4 over dt with y held
    reg.set_state(d, xi);
    const Vec2 tau = reg.step(d, Vec2(c.y), c.dt);
    EXPECT_LT((tau - Vec2(c.tau)).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, Vec2(c.tau).cwiseAbs().maxCoeff()));
    const Vec<6> want_next = Eigen::Map<const Vec<6>>(c.xi_next);
    EXPECT_LT((reg.state(d) - want_next).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, want_next.cwiseAbs().maxCoeff()))
        << c.name;
  }
}

TEST(HinfRegulator, WorstCaseTermCarriesGammaToTheMinusTwo) {
  // With the exact estimate (y = q_d + ê) the innovation vanishes, so ξ̇ − (nominal plant rhs at
  // τ = G(q_d) + u) is the worst-case disturbance term γ⁻² g1g1ᵀPξ (formulation §7): for Dahl
  // [0; γ⁻² M⁻² s_v; γ⁻² s_F]. Checked at γ = 1.2, where it is of order one.
  const Mat<6> P = spd(3.0, 0.4);
  const double gamma = 1.2;
  const DahlPlant plant = paper_plant();
  const Hinf reg(plant, P, spd(2.0, 0.2), gamma, kTarget);
  auto d = reg.createData();
  Vec<6> xi;
  xi << 0.2, -0.1, 0.3, 0.05, -0.4, 0.6;
  Vec<6> dxi;
  Vec2 u;
  reg.rhs(d, xi, kTarget + xi.head<2>(), dxi, &u);
  auto pd = plant.createData();
  auto ad = plant.arm().createData();
  Vec<6> f;
  plant.rhs(pd, kTarget, xi, plant.arm().gravity(ad, kTarget) + u, DahlPlant::Disturbance::Zero(), f);
  const Vec<6> s = P * xi;
  const Mat2 Minv = plant.arm().mass(ad, kTarget + xi.head<2>()).inverse();
  Vec<6> worst;
  worst << 0.0, 0.0, (Minv * Minv * s.segment<2>(2)) / (gamma * gamma), s.tail<2>() / (gamma * gamma);
  EXPECT_LT((dxi - f - worst).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(worst.norm(), 0.5);
}

TEST(HinfRegulator, ThePaperFormPathEqualsTheGeneralEvaluation) {
  // Without integrator, limit or compensation and with uniform W_u, W_d, step() and rhs() take a
  // branch-free path (eval_paper_form); a torque limit far above any torque sends the same
  // regulator through the general eval(), which then clips nothing: both must give the same bits.
  // At γ = 1.2 (γ⁻² terms of order one), with the paper's weights and with uniform weights ≠ 1.
  using Options = Hinf::Options;
  Options weighted = Options::paper(2);
  weighted.u_weight = Vec2(2.0, 2.0);
  weighted.torque_weight = Vec2(0.5, 0.5);
  weighted.friction_weight = Vec2(0.3, 2.0);
  weighted.noise_weight = Vec2(0.1, 0.2);
  for (const Options& fast : {Options::paper(2), weighted}) {
    Options general = fast;
    general.torque_limit = Vec2(1e300, 1e300);
    const Hinf a(paper_plant(), spd(3.0, 0.4), spd(2.0, 0.2), 1.2, kTarget, fast);
    const Hinf b(paper_plant(), spd(3.0, 0.4), spd(2.0, 0.2), 1.2, kTarget, general);
    auto da = a.createData();
    auto db = b.createData();
    Vec<6> xi;
    xi << 0.2, -0.1, 0.3, 0.05, -0.4, 0.6;
    const Vec2 y = kTarget + Vec2(0.25, -0.15);
    Vec<6> fa, fb;
    Vec2 ua, ub;
    a.rhs(da, xi, y, fa, &ua);
    b.rhs(db, xi, y, fb, &ub);
    EXPECT_EQ(fa, fb);
    EXPECT_EQ(ua, ub);
    EXPECT_GT(fa.norm(), 1.0);
    a.set_state(da, xi);
    b.set_state(db, xi);
    for (int k = 0; k < 20; ++k) {
      const Vec2 yk = y + Vec2(0.01 * k, -0.02 * k);
      EXPECT_EQ(a.step(da, yk, 1e-3), b.step(db, yk, 1e-3)) << "step " << k;
      EXPECT_EQ(a.state(da), b.state(db)) << "step " << k;
    }
    EXPECT_EQ(a.torque(da, a.state(da)), b.torque(db, b.state(db)));
  }
}

TEST(HinfRegulator, ATorqueLimitClipsTheStepsTorqueWithThePaperWeights) {
  // The paper's weights with a finite limit: step() returns τ(ξ_k) clipped to ±limit (and its
  // observer sees the clipped torque), so it must leave the paper-form path.
  Hinf::Options o = Hinf::Options::paper(2);
  const Hinf free(paper_plant(), spd(3.0, 0.4), spd(2.0, 0.2), 50.0, kTarget, o);
  auto df = free.createData();
  Vec<6> xi;
  xi << 0.2, -0.1, 0.3, 0.05, -0.4, 0.6;
  free.set_state(df, xi);
  const Vec2 y = kTarget + Vec2(0.25, -0.15);
  const Vec2 tau = free.step(df, y, 1e-3);
  o.torque_limit = 0.5 * tau.cwiseAbs();
  const Hinf limited(paper_plant(), spd(3.0, 0.4), spd(2.0, 0.2), 50.0, kTarget, o);
  auto dl = limited.createData();
  limited.set_state(dl, xi);
  const Vec2 clipped = limited.step(dl, y, 1e-3);
  EXPECT_EQ(clipped, Vec2(0.5 * tau.cwiseAbs().cwiseProduct(tau.cwiseSign())));
  EXPECT_GT((limited.state(dl) - free.state(df)).cwiseAbs().maxCoeff(), 1e-9) << "the observer saw the clip";
}

TEST(HinfRegulator, LuGreModelUsesItsInputMapsG1AndG2) {
  // Same check with LuGre friction in the model: w2 is a force rate, ż gets w2/σ0, so g1 has
  // 1/σ0 in the ż row and −M⁻¹σ1/σ0 in the v̇ row of the w2 column; the worst-case term is g1 w*
  // with w* = γ⁻² g1ᵀ P ξ written out here.
  const LuGrePlant plant = soft_lugre_plant();
  const Mat<6> P = spd(3.0, 0.4);
  const double gamma = 1.5;
  const HinfLuGre reg(plant, P, spd(2.0, 0.2), gamma, kTarget);
  auto d = reg.createData();
  Vec<6> xi;
  xi << 0.1, 0.2, -0.3, 0.1, 0.01, -0.02;
  Vec<6> dxi;
  Vec2 u;
  reg.rhs(d, xi, kTarget + xi.head<2>(), dxi, &u);
  auto pd = plant.createData();
  auto ad = plant.arm().createData();
  Vec<6> f;
  plant.rhs(pd, kTarget, xi, plant.arm().gravity(ad, kTarget) + u, LuGrePlant::Disturbance::Zero(), f);
  const Vec<6> s = P * xi;
  const Mat2 Minv = plant.arm().mass(ad, kTarget + xi.head<2>()).inverse();
  const Mat2 D = Vec2(3.0 / 20.0, 2.0 / 10.0).asDiagonal();  // σ1/σ0
  Mat<6> g1 = Mat<6>::Zero();                                // columns w0, w1, w2
  g1.block<2, 2>(2, 2) = Minv;
  g1.block<2, 2>(2, 4) = -Minv * D;
  g1.block<2, 2>(4, 4) = Vec2(1.0 / 20.0, 1.0 / 10.0).asDiagonal();
  const Vec<6> w_star = g1.transpose() * s / (gamma * gamma);
  EXPECT_LT((dxi - f - g1 * w_star).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT((g1 * w_star).norm(), 0.01);
}

TEST(HinfRegulator, RefusesBadArgumentsNamingThem) {
  Mat<6> asym = Mat<6>::Identity();
  asym(0, 1) = 1.0;
  auto name_of = [](auto make) -> std::string {
    try {
      make();
    } catch (const ArgumentError& e) {
      return e.name();
    }
    return "";
  };
  EXPECT_EQ(name_of([&] { Hinf(paper_plant(), asym, Mat<6>::Identity(), 10.0, kTarget); }), "P");
  EXPECT_EQ(name_of([&] { Hinf(paper_plant(), Mat<6>::Identity(), asym, 10.0, kTarget); }), "Z");
  EXPECT_EQ(name_of([&] { Hinf(paper_plant(), Mat<6>::Identity(), Mat<6>::Identity(), 0.0, kTarget); }), "gamma");
  EXPECT_EQ(name_of([&] { Hinf(paper_plant(), Mat<6>::Identity(), Mat<6>::Identity(), 1e300, kTarget); }), "gamma");
  EXPECT_EQ(name_of([&] { Hinf(paper_plant(), Mat<6>::Identity(), Mat<6>::Identity(), 10.0, Vec2(NAN, 0.0)); }), "q_d");
}

// ------------------------------------------------------------------------------ PD + gravity

TEST(PdGravity, TorqueAndFilterAtWorkedSteps) {
  const Vec2 kp(200.0, 50.0), kd(20.0, 5.0), tf(0.01, 0.02);
  const PD pd(TwoLinkArm(), kTarget, kp, kd, tf, Vec2::Constant(INFINITY));
  auto d = pd.createData();
  auto ad = TwoLinkArm().createData();
  const Vec2 y0(0.0, 0.05);
  pd.reset(d, y0);
  EXPECT_EQ(pd.state(d), y0) << "the filter starts at y(0)";
  // first step at y(0): v̂ = 0, no derivative kick: τ = G(y) + Kp (q_d − y)
  const Vec2 tau0 = pd.step(d, y0, 1e-3);
  const Vec2 G0 = TwoLinkArm().gravity(ad, y0);
  EXPECT_NEAR(tau0[0], G0[0] + 200.0 * 0.1, 1e-12);
  EXPECT_NEAR(tau0[1], G0[1] + 50.0 * 0.25, 1e-12);
  // second step at y1: v̂ = (y1 − y_f)/T_f with y_f still y0 (the filter held y0 exactly)
  const Vec2 y1(0.001, 0.052);
  const Vec2 tau1 = pd.step(d, y1, 1e-3);
  const Vec2 G1 = TwoLinkArm().gravity(ad, y1);
  EXPECT_NEAR(tau1[0], G1[0] + 200.0 * (0.1 - 0.001) - 20.0 * (0.001 / 0.01), 1e-12);
  EXPECT_NEAR(tau1[1], G1[1] + 50.0 * (0.3 - 0.052) - 5.0 * (0.002 / 0.02), 1e-12);
  // y_f ← y + (y_f − y) e^{−dt/T_f}: the exact zero-order-hold update
  EXPECT_NEAR(pd.state(d)[0], 0.001 + (0.0 - 0.001) * std::exp(-0.1), 1e-16);
  EXPECT_NEAR(pd.state(d)[1], 0.052 + (0.05 - 0.052) * std::exp(-0.05), 1e-16);
}

TEST(PdGravity, ClipsToItsTorqueLimit) {
  const PD pd(TwoLinkArm(), kTarget, Vec2(1e4, 1e4), Vec2::Zero(), Vec2::Constant(0.01), Vec2(40.0, 10.0));
  auto d = pd.createData();
  pd.reset(d, Vec2(-1.0, 2.0));
  const Vec2 tau = pd.step(d, Vec2(-1.0, 2.0), 1e-3);
  EXPECT_EQ(tau[0], 40.0);
  EXPECT_EQ(tau[1], -10.0);
}

TEST(PdGravity, RefusesBadGainsNamingThem) {
  const Vec2 one = Vec2::Ones(), inf = Vec2::Constant(INFINITY);
  try {
    PD(TwoLinkArm(), kTarget, Vec2(-1.0, 1.0), one, one, inf);
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.name(), "kp");
  }
  EXPECT_THROW(PD(TwoLinkArm(), kTarget, one, one, Vec2(0.0, 1.0), inf), ArgumentError);
  EXPECT_THROW(PD(TwoLinkArm(), kTarget, one, one, one, Vec2(-1.0, 1.0)), ArgumentError);
}

// ------------------------------------------------------------------------------ type erasure, checked step

TEST(AnyController, BehavesExactlyLikeTheControllerItWraps) {
  auto reg = std::make_shared<const Hinf>(paper_plant(), spd(3.0, 0.1), spd(2.0, 0.2), 50.0, kTarget);
  const AnyController<2> any(reg);
  auto d1 = reg->createData();
  auto d2 = any.createData();
  reg->reset(d1, Vec2::Zero());
  any.reset(d2, Vec2::Zero());
  EXPECT_EQ(any.state_size(), 6);
  EXPECT_EQ(any.state_label(4), "xi_F1");
  EXPECT_EQ(any.target(), kTarget);
  for (int k = 0; k < 50; ++k) {
    const Vec2 y(0.01 * k, -0.02 * k);
    const Vec2 a = reg->step(d1, y, 1e-3);
    const Vec2 b = any.step(d2, y, 1e-3);
    ASSERT_EQ(a, b);
  }
  EXPECT_EQ(Vec<6>(any.state(d2)), reg->state(d1));
  auto copy = d2;  // a copy of the data is independent
  any.step(copy, Vec2(1.0, 1.0), 1e-3);
  EXPECT_EQ(Vec<6>(any.state(d2)), reg->state(d1));
}

TEST(CheckedStep, RefusesABadMeasurementAndUndoesABlownUpStepLeavingTheStateAsItWas) {
  const Hinf reg(paper_plant(), spd(3.0, 0.1), spd(2.0, 0.2), 350.0, kTarget);
  auto d = reg.createData();
  Eigen::VectorXd saved(6);
  reg.reset(d, Vec2::Zero());
  for (int k = 0; k < 10; ++k) checked_step(reg, d, saved, Vec2(0.01, 0.02), 1e-3, 1e6);
  const Vec<6> before = reg.state(d);
  EXPECT_THROW(checked_step(reg, d, saved, Vec2(NAN, 0.0), 1e-3, 1e6), ControllerFault);
  EXPECT_EQ(reg.state(d), before);
  // y = (1e300, 1e300) is finite but beyond the bound
  EXPECT_THROW(checked_step(reg, d, saved, Vec2(1e300, 1e300), 1e-3, 1e6), ControllerFault);
  EXPECT_EQ(reg.state(d), before);
  // a dt beyond the regulator's RK4 stability limit is refused by name before the step
  EXPECT_THROW(checked_step(reg, d, saved, Vec2(9e5, -9e5), 10.0, 1e6), ArgumentError);
  EXPECT_EQ(reg.state(d), before);
  // a measurement within the bound whose step leaves it: undone. Within its stable dt the
  // regulator's step moves ξ by less than y, so the PID (any dt) makes the step that leaves it:
  // 10 s of integral action on an error of 9e5 rad.
  const double inf = std::numeric_limits<double>::infinity();
  const Pid<TwoLinkArm> pid(TwoLinkArm(), kTarget, Vec2(1.0, 1.0), Vec2(1.0, 1.0), Vec2(1.0, 1.0), Vec2(0.01, 0.01),
                            Vec2::Constant(inf), AntiWindup::none, Vec2::Constant(inf), GravityCompensation::none);
  auto dp = pid.createData();
  Eigen::VectorXd saved_pid(4);
  pid.reset(dp, Vec2::Zero());
  checked_step(pid, dp, saved_pid, Vec2(0.01, 0.02), 1e-3, 1e6);
  const Eigen::VectorXd pid_before = pid.state(dp);
  EXPECT_THROW(checked_step(pid, dp, saved_pid, Vec2(9e5, -9e5), 10.0, 1e6), ControllerFault);
  EXPECT_EQ(Eigen::VectorXd(pid.state(dp)), pid_before);
  const Vec2 tau = checked_step(reg, d, saved, Vec2(0.01, 0.02), 1e-3, 1e6);
  EXPECT_TRUE(tau.allFinite());
}

TEST(Controllers, StepAllocatesNothing) {
  const Hinf reg(paper_plant(), spd(3.0, 0.1), spd(2.0, 0.2), 350.0, kTarget);
  const PD pd(TwoLinkArm(), kTarget, Vec2(200.0, 50.0), Vec2(20.0, 5.0), Vec2::Constant(0.01), Vec2::Constant(40.0));
  const AnyController<2> any(std::make_shared<const Hinf>(reg));
  auto dr = reg.createData();
  auto dp = pd.createData();
  auto da = any.createData();
  Eigen::VectorXd saved(6);
  reg.reset(dr, Vec2::Zero());
  pd.reset(dp, Vec2::Zero());
  any.reset(da, Vec2::Zero());
  const test::CountAllocations count;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 100; ++k) {
    const Vec2 y(0.001 * k, 0.002 * k);
    reg.step(dr, y, 1e-3);
    pd.step(dp, y, 1e-3);
    any.step(da, y, 1e-3);
    checked_step(reg, dr, saved, y, 1e-3, 1e6);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(count.count(), 0);
}

// ------------------------------------------------------------------------------ tracking

TEST(Tracking, AfterTheMoveItIsTheInnerRegulatorAndItsStepAllocatesNothing) {
  using Track = Tracking<TwoLinkArm, PD>;
  const PD pd(TwoLinkArm(), kTarget, Vec2(200.0, 50.0), Vec2(20.0, 5.0), Vec2::Constant(0.01), Vec2::Constant(40.0));
  const double T = 0.05;  // 50 steps of 1 ms
  const Track track(pd, TwoLinkArm(), Vec2::Zero(), T, true, Vec2(1.0, 1.2), Vec2(5.0, 1.0), Vec2::Constant(40.0));
  auto dt_ = track.createData();
  track.reset(dt_, Vec2::Zero());
  const test::CountAllocations count;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 60; ++k) track.step(dt_, Vec2(0.001 * k, 0.004 * k), 1e-3);  // through the move
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(count.count(), 0);
  // past T: r = q_d, no feed-forward, y_in = y: the inner law exactly, from the same inner state
  auto dp = pd.createData();
  pd.set_state(dp, track.state(dt_).head(2));
  for (int k = 0; k < 20; ++k) {
    const Vec2 y(0.1 + 0.001 * k, 0.3 - 0.002 * k);
    const Vec2 want = pd.step(dp, y, 1e-3);
    const Vec2 got = track.step(dt_, y, 1e-3);
    // y_in = (y − q_d) + q_d rounds y by at most an ulp (~6e-17): times Kp = 200, ~1e-14 N m
    EXPECT_NEAR(got[0], want[0], 1e-12);
    EXPECT_NEAR(got[1], want[1], 1e-12);
  }
  EXPECT_NEAR(track.state(dt_)[2], 0.08, 1e-12);  // the clock: 80 steps of 1 ms
}

TEST(Tracking, RefusesBadArgumentsNamingThem) {
  const PD pd(TwoLinkArm(), kTarget, Vec2(200.0, 50.0), Vec2(20.0, 5.0), Vec2::Constant(0.01), Vec2::Constant(40.0));
  using Track = Tracking<TwoLinkArm, PD>;
  const Vec2 z = Vec2::Zero(), lim = Vec2::Constant(40.0);
  EXPECT_THROW(Track(pd, TwoLinkArm(), z, 0.0, true, z, z, lim), ArgumentError);
  EXPECT_THROW(Track(pd, TwoLinkArm(), z, 1.0, true, Vec2(-1.0, 0.0), z, lim), ArgumentError);
  EXPECT_THROW(Track(pd, TwoLinkArm(), Vec2(NAN, 0.0), 1.0, true, z, z, lim), ArgumentError);
}

}  // namespace
