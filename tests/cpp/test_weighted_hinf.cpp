// The weighted H∞ regulator of the core (control/hinf_regulator.hpp): integral action, input
// weights, friction compensation, torque limits with conditional integration. Expected values
// are worked by hand from the header's formulas; the Python tests compare it with the numpy
// oracle (tests/oracle/weighted_hinf.py).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <utility>

#include "allocation_counter.hpp"
#include "nlhinf/nlhinf.hpp"

namespace {

using namespace nlhinf;
using DahlPlant = Plant<TwoLinkArm, DahlFriction<2>>;
using Hinf = HinfRegulator<DahlPlant>;
const Vec2 kTarget(0.1, 0.3);

DahlPlant paper_plant() { return {TwoLinkArm(), paper_friction()}; }

Eigen::MatrixXd spd(int n, double diag, double off) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Constant(n, n, off);
  A.diagonal().setConstant(diag);
  return A;
}

Hinf::Options weighted_options(double limit) {
  auto o = Hinf::Options::paper(2);
  o.u_weight = Vec2(0.5, 0.25);
  o.noise_weight = Vec2(0.1, 0.2);
  o.torque_weight = Vec2(2.0, 3.0);
  o.friction_weight = Vec2(0.5, 1.5);
  o.torque_limit = Vec2::Constant(limit);
  return o;
}

Mat2 mass(const Vec2& q) {  // formulation §1
  Mat2 M;
  M << 8.77 + 1.02 * std::cos(q[1]), 0.76 + 0.51 * std::cos(q[1]), 0.76 + 0.51 * std::cos(q[1]), 0.62;
  return M;
}

Vec2 gravity(const Vec2& q) {
  return Vec2(74.48 * std::sin(q[0]) + 6.174 * std::sin(q[0] + q[1]), 6.174 * std::sin(q[0] + q[1]));
}

TEST(WeightedHinf, TorqueIsTheWeightedLawCompensatedAndClipped) {
  const Eigen::MatrixXd P = spd(8, 3.0, 0.1), Z = spd(8, 2.0, 0.2);
  auto o = weighted_options(std::numeric_limits<double>::infinity());
  o.friction_compensation = true;
  const Hinf reg(paper_plant(), P, Z, 30.0, kTarget, o);
  auto d = reg.createData();
  Hinf::State xi(8);
  xi << 0.01, -0.02, 0.03, 0.04, 0.2, -0.1, 0.05, -0.03;
  // u = −W_u⁻² M⁻¹(q_d + ê)(Pξ)_v, τ = G(q_d) + u + fv v̂ + F̂
  const Eigen::VectorXd s = P * xi;
  const Vec2 a = mass(kTarget + xi.head<2>()).inverse() * s.segment<2>(2);
  const Vec2 u(-a[0] / 0.25, -a[1] / 0.0625);
  const Vec2 F(1.0 * xi[2] + xi[4], 1.2 * xi[3] + xi[5]);
  const Vec2 want = gravity(kTarget) + u + F;
  const Vec2 got = reg.torque(d, xi);
  EXPECT_NEAR(got[0], want[0], 1e-12 * want.cwiseAbs().maxCoeff());
  EXPECT_NEAR(got[1], want[1], 1e-12 * want.cwiseAbs().maxCoeff());
  const Vec2 law = reg.control(d, xi);
  EXPECT_NEAR(law[0], u[0], 1e-12 * u.cwiseAbs().maxCoeff());
  // clipped: the same state with a limit below |τ|
  auto o2 = o;
  o2.torque_limit = Vec2::Constant(0.5 * want.cwiseAbs().minCoeff());
  const Hinf lim(paper_plant(), P, Z, 30.0, kTarget, o2);
  auto d2 = lim.createData();
  const Vec2 clipped = lim.torque(d2, xi);
  EXPECT_EQ(clipped.cwiseAbs(), o2.torque_limit);
  EXPECT_EQ(clipped.cwiseSign(), want.cwiseSign());
}

TEST(WeightedHinf, TheObserverIsDrivenByTheAppliedTorque) {
  // ξ̇ with compensation or clipping minus ξ̇ without is g2 (τ_a − G(q_d) − u) = [0; M⁻¹(q_d + ê)(τ_a −
  // τ_law); 0], τ_law = G(q_d) + u: M⁻¹F̂ when compensating, M⁻¹(τ_a − τ_law) when clipped.
  const Eigen::MatrixXd P = spd(6, 3.0, 0.1), Z = spd(6, 2.0, 0.2);
  Hinf::State xi(6);
  xi << 0.01, -0.02, 0.3, 0.4, 0.2, -0.1;
  const Vec2 y = kTarget + Vec2(0.02, -0.01);
  const Mat2 Minv = mass(kTarget + xi.head<2>()).inverse();
  const auto rhs_of = [&](const Hinf::Options& o) {
    const Hinf reg(paper_plant(), P, Z, 30.0, kTarget, o);
    auto d = reg.createData();
    Hinf::State dxi(6);
    reg.rhs(d, xi, y, dxi);
    return std::pair<Hinf::State, Vec2>(dxi, reg.torque(d, xi));
  };
  const auto plain = weighted_options(std::numeric_limits<double>::infinity());
  const auto [f0, tau_law] = rhs_of(plain);
  auto comp = plain;
  comp.friction_compensation = true;
  const Vec2 F(1.0 * xi[2] + xi[4], 1.2 * xi[3] + xi[5]);  // fv v̂ + ŝ
  const Vec2 dv_comp = Minv * F;
  const Hinf::State f1 = rhs_of(comp).first;
  auto clip = plain;
  clip.torque_limit = Vec2::Constant(0.5 * tau_law.cwiseAbs().minCoeff());
  const auto [f2, tau_a] = rhs_of(clip);
  ASSERT_GT((tau_a - tau_law).cwiseAbs().minCoeff(), 1.0);
  const Vec2 dv_clip = Minv * (tau_a - tau_law);
  for (int i = 0; i < 6; ++i) {
    const bool v_row = i == 2 || i == 3;
    const double want_comp = v_row ? dv_comp[i - 2] : 0.0, want_clip = v_row ? dv_clip[i - 2] : 0.0;
    EXPECT_NEAR(f1[i] - f0[i], want_comp, 1e-12 * (1.0 + std::abs(f0[i]))) << i;
    EXPECT_NEAR(f2[i] - f0[i], want_clip, 1e-12 * (1.0 + std::abs(f0[i]))) << i;
  }
}

TEST(WeightedHinf, IntegratorFreezesOnlyWhenItWouldPushAClippedJointFurther) {
  // P = I + c (E_{v1,σ1} + E_{σ1,v1}): ∂u/∂σ1 = −W_u⁻² M⁻¹ e1 c, so ∂u1/∂σ1 < 0 for c > 0, and σ2
  // acts on no torque. A large negative v̂1 makes τ1 exceed its limit (excess > 0).
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(8, 8);
  P(2, 6) = P(6, 2) = 0.5;
  const Eigen::MatrixXd Z = spd(8, 2.0, 0.1);
  auto o = weighted_options(5.0);
  const Hinf reg(paper_plant(), P, Z, 30.0, kTarget, o);
  auto d = reg.createData();
  Hinf::State xi = Hinf::State::Zero(8), dxi(8);
  xi[2] = -20.0;
  const Vec2 tau = reg.torque(d, xi);
  ASSERT_EQ(tau[0], 5.0);
  for (double err1 : {-0.01, 0.01}) {
    const Vec2 y = kTarget + Vec2(err1, 0.02);
    reg.rhs(d, xi, y, dxi);
    // err1 < 0: excess1·(∂u1/∂σ1)·err1 = (+)(−)(−) > 0 → frozen; err1 > 0 → integrates
    const Vec2 err = y - kTarget;  // σ̇ = y − q_d exactly
    EXPECT_EQ(dxi[6], err1 < 0 ? 0.0 : err[0]);
    EXPECT_EQ(dxi[7], err[1]);  // σ2 acts on no torque: never frozen
  }
  // without anti-windup it always integrates
  o.anti_windup = false;
  const Hinf plain(paper_plant(), P, Z, 30.0, kTarget, o);
  auto dp = plain.createData();
  const Vec2 y = kTarget + Vec2(-0.01, 0.02);
  plain.rhs(dp, xi, y, dxi);
  EXPECT_EQ(dxi[6], y[0] - kTarget[0]);
}

TEST(WeightedHinf, StateSizeLabelsAndInitialEstimate) {
  auto o = weighted_options(40.0);
  o.initial_estimate = Hinf::InitialEstimate::measurement;
  const Hinf reg(paper_plant(), spd(8, 3.0, 0.1), spd(8, 2.0, 0.2), 30.0, kTarget, o);
  EXPECT_TRUE(reg.integral());
  EXPECT_EQ(reg.state_size(), 8);
  EXPECT_EQ(reg.state_label(5), "xi_F2");
  EXPECT_EQ(reg.state_label(6), "xi_sigma1");
  EXPECT_EQ(reg.state_label(7), "xi_sigma2");
  auto d = reg.createData();
  reg.reset(d, Vec2(0.0, 0.1));
  EXPECT_EQ(reg.state(d).head<2>(), Vec2(0.0, 0.1) - kTarget);
  EXPECT_TRUE(reg.state(d).tail<6>().isZero());
  const Hinf paper(paper_plant(), spd(6, 3.0, 0.1), spd(6, 2.0, 0.2), 350.0, kTarget);
  EXPECT_FALSE(paper.integral());
  EXPECT_EQ(paper.state_size(), 6);
  auto dp = paper.createData();
  paper.reset(dp, Vec2(0.0, 0.1));
  EXPECT_TRUE(paper.state(dp).isZero());
}

TEST(WeightedHinf, ObserverGainIsTheYColumnsOfZOverTheSquaredNoiseWeight) {
  const Eigen::MatrixXd Z = spd(8, 2.0, 0.2);
  const Hinf reg(paper_plant(), spd(8, 3.0, 0.1), Z, 30.0, kTarget, weighted_options(40.0));
  const auto& L = reg.observer_gain();
  for (int i = 0; i < 6; ++i) {
    EXPECT_DOUBLE_EQ(L(i, 0), Z(i, 0) / 0.01);
    EXPECT_DOUBLE_EQ(L(i, 1), Z(i, 1) / 0.04);
  }
}

std::string name_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ArgumentError& e) {
    return e.name();
  }
  return "";
}

TEST(WeightedHinf, RefusesBadArgumentsNamingThem) {
  const auto P8 = spd(8, 3.0, 0.1), Z8 = spd(8, 2.0, 0.2);
  const auto o = weighted_options(40.0);
  EXPECT_EQ(name_of([&] { Hinf(paper_plant(), spd(7, 3.0, 0.1), spd(7, 2.0, 0.2), 30.0, kTarget, o); }), "P");
  EXPECT_EQ(name_of([&] { Hinf(paper_plant(), P8, spd(6, 2.0, 0.2), 30.0, kTarget, o); }), "Z");
  auto bad = o;
  bad.u_weight = Vec2(0.0, 1.0);
  EXPECT_EQ(name_of([&] { Hinf(paper_plant(), P8, Z8, 30.0, kTarget, bad); }), "u_weight");
  bad = o;
  bad.noise_weight = Vec2(1.0, -1.0);
  EXPECT_EQ(name_of([&] { Hinf(paper_plant(), P8, Z8, 30.0, kTarget, bad); }), "noise_weight");
  bad = o;
  bad.friction_weight = Vec2(NAN, 1.0);
  EXPECT_EQ(name_of([&] { Hinf(paper_plant(), P8, Z8, 30.0, kTarget, bad); }), "friction_weight");
  bad = o;
  bad.torque_limit = Vec2(-1.0, 1.0);
  EXPECT_EQ(name_of([&] { Hinf(paper_plant(), P8, Z8, 30.0, kTarget, bad); }), "torque_limit");
}

TEST(WeightedHinf, StepAllocatesNothingWithIntegratorCompensationAndLimits) {
  auto o = weighted_options(5.0);
  o.friction_compensation = true;
  o.initial_estimate = Hinf::InitialEstimate::measurement;
  Eigen::MatrixXd P = spd(8, 3.0, 0.1);
  P(2, 6) = P(6, 2) = 1.0;
  const auto reg = std::make_shared<const Hinf>(paper_plant(), P, spd(8, 2.0, 0.2), 30.0, kTarget, o);
  const AnyController<2> any(reg);
  auto d = reg->createData();
  auto da = any.createData();
  Eigen::VectorXd saved(8);
  reg->reset(d, Vec2::Zero());
  any.reset(da, Vec2::Zero());
  int clipped = 0;
  const test::CountAllocations count;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 100; ++k) {
    const Vec2 y(0.001 * k, -0.002 * k);
    const Vec2& tau = reg->step(d, y, 1e-3);
    clipped += tau.cwiseAbs().maxCoeff() == 5.0;
    any.step(da, y, 1e-3);
    checked_step(*reg, d, saved, y, 1e-3, 1e6);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(count.count(), 0);
  EXPECT_GT(clipped, 0);
}

}  // namespace

namespace {

// The exponential integrator (formulation §11): allocation-free in both branches (unclipped: the
// ETD2 step; clipped: RK4 stages), built for its period and refusing any other dt.
TEST(ExponentialHinf, StepAllocatesNothingAndRefusesAnotherPeriod) {
  auto o = weighted_options(10.0);
  o.torque_limit = Vec2(10.0, 2.5);  // just above G(q_d) ≈ (9.84, 2.40) N m
  o.integrator = Hinf::Integrator::exponential;
  o.period = 1e-3;
  Eigen::MatrixXd P = spd(8, 3.0, 0.1);
  const auto reg = std::make_shared<const Hinf>(paper_plant(), P, spd(8, 2.0, 0.2), 30.0, kTarget, o);
  auto d = reg->createData();
  reg->reset(d, kTarget);  // at rest at q_d: unclipped until the measurement jumps at k = 50
  int clipped = 0, free = 0;
  const test::CountAllocations count;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 100; ++k) {
    const Vec2 y(kTarget[0] + 0.001 * std::sin(0.1 * k), kTarget[1] + (k < 50 ? 0.0 : 2.0));
    const Vec2& tau = reg->step(d, y, 1e-3 * (1.0 + 1e-12));  // within the period's tolerance
    ((tau.cwiseAbs() - o.torque_limit).maxCoeff() == 0.0 ? clipped : free) += 1;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(count.count(), 0);
  EXPECT_GT(clipped, 0);
  EXPECT_GT(free, 0);
  EXPECT_TRUE(reg->state(d).allFinite());
  try {
    reg->step(d, kTarget, 2e-3);
    ADD_FAILURE() << "a step of another period was accepted";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("dt"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("0.001"), std::string::npos);
  }
  auto no_period = o;
  no_period.period = 0.0;
  EXPECT_THROW(Hinf(paper_plant(), P, spd(8, 2.0, 0.2), 30.0, kTarget, no_period), ArgumentError);
}

}  // namespace
