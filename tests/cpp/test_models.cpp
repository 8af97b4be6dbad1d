// The models of the core without Python: the two-link arm, Dahl and LuGre friction, the plant.
// Expected values are worked by hand from the formulation (written as arithmetic of the paper's
// numbers), stored values of the independent numpy oracle (reference_values.hpp), finite
// differences, or physical identities; never the code under test.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "allocation_counter.hpp"
#include "nlhinf/nlhinf.hpp"
#include "reference_values.hpp"

namespace {

using namespace nlhinf;
using DahlPlant = Plant<TwoLinkArm, DahlFriction<2>>;
using LuGrePlant = Plant<TwoLinkArm, LuGreFriction<2>>;
const double kPi = std::acos(-1.0);

LuGreFriction<2> stiff_lugre(double sigma1 = 316.0) {
  return {Vec2::Constant(1e5), Vec2::Constant(sigma1), Vec2(1.0, 1.2),
          Vec2(5.0, 1.0),      Vec2(6.0, 1.5),         Vec2::Constant(0.01)};
}

// ------------------------------------------------------------------------------ the arm

TEST(TwoLinkArm, MassAtKnownAngles) {
  const TwoLinkArm arm;
  auto d = arm.createData();
  // cos q2 = 1, 0, −1: M11 = 8.77 + 2·0.51 cos q2, M12 = 0.76 + 0.51 cos q2, M22 = 0.62
  const Mat2 M0 = arm.mass(d, Vec2(0.3, 0.0));
  EXPECT_NEAR(M0(0, 0), 9.79, 1e-14);
  EXPECT_NEAR(M0(0, 1), 1.27, 1e-14);
  EXPECT_NEAR(M0(1, 0), 1.27, 1e-14);
  EXPECT_NEAR(M0(1, 1), 0.62, 1e-14);
  const Mat2 M90 = arm.mass(d, Vec2(-1.0, kPi / 2));
  EXPECT_NEAR(M90(0, 0), 8.77, 1e-14);
  EXPECT_NEAR(M90(0, 1), 0.76, 1e-14);
  const Mat2 M180 = arm.mass(d, Vec2(2.0, kPi));
  EXPECT_NEAR(M180(0, 0), 7.75, 1e-14);
  EXPECT_NEAR(M180(1, 0), 0.25, 1e-14);
}

TEST(TwoLinkArm, GravityCoriolisAndJacobianAtKnownStates) {
  const TwoLinkArm arm;
  auto d = arm.createData();
  const Vec2 G = arm.gravity(d, Vec2(kPi / 2, 0.0));  // both links horizontal
  EXPECT_NEAR(G[0], 74.48 + 6.174, 1e-12);
  EXPECT_NEAR(G[1], 6.174, 1e-12);
  const Vec2 G2 = arm.gravity(d, Vec2(0.0, kPi / 2));
  EXPECT_NEAR(G2[0], 6.174, 1e-12);
  EXPECT_NEAR(G2[1], 6.174, 1e-12);
  // C = b sin q2 [[−v2, −(v1 + v2)], [v1, 0]] at q2 = π/2, v = (1, 2)
  const Mat2 C = arm.coriolis(d, Vec2(0.4, kPi / 2), Vec2(1.0, 2.0));
  EXPECT_NEAR(C(0, 0), -0.51 * 2.0, 1e-14);
  EXPECT_NEAR(C(0, 1), -0.51 * 3.0, 1e-14);
  EXPECT_NEAR(C(1, 0), 0.51 * 1.0, 1e-14);
  EXPECT_EQ(C(1, 1), 0.0);
  const Vec2 h = arm.bias(d, Vec2(0.4, kPi / 2), Vec2(1.0, 2.0));  // C v + G
  EXPECT_NEAR(h[0], -0.51 * 2.0 * 1.0 - 0.51 * 3.0 * 2.0 + 74.48 * std::sin(0.4) + 6.174 * std::sin(0.4 + kPi / 2),
              1e-12);
  EXPECT_NEAR(h[1], 0.51 * 1.0 + 6.174 * std::sin(0.4 + kPi / 2), 1e-12);
  const Mat2 K = arm.gravity_jacobian(d, Vec2(0.0, 0.0));
  EXPECT_NEAR(K(0, 0), 74.48 + 6.174, 1e-12);
  EXPECT_NEAR(K(0, 1), 6.174, 1e-12);
  EXPECT_NEAR(K(1, 0), 6.174, 1e-12);
  EXPECT_NEAR(K(1, 1), 6.174, 1e-12);
  EXPECT_NEAR(arm.potential_energy(d, Vec2(0.0, 0.0)), -(74.48 + 6.174), 1e-12);
}

TEST(TwoLinkArm, MassIsSpdAndCoriolisIsItsChristoffelMatrix) {
  const TwoLinkArm arm;
  auto d = arm.createData();
  const double h = 1e-6;
  for (double q2 = -3.0; q2 <= 3.0; q2 += 0.5) {
    const Vec2 q(0.3, q2), v(0.7, -1.1);
    const Mat2 M = arm.mass(d, q);
    EXPECT_EQ((M - M.transpose()).norm(), 0.0);
    EXPECT_GT(M(0, 0), 0.0);
    EXPECT_GT(M.determinant(), 0.0);
    // (each result lives in d until the next call: copy it before the next one)
    const Mat2 M_plus = arm.mass(d, q + h * v), M_minus = arm.mass(d, q - h * v);
    const Mat2 Mdot = (M_plus - M_minus) / (2 * h);
    const Mat2 N = Mdot - 2.0 * arm.coriolis(d, q, v);
    EXPECT_LT((N + N.transpose()).norm(), 1e-8) << "Ṁ − 2C skew-symmetric at q2 = " << q2;
    Mat2 K;
    for (int j = 0; j < 2; ++j) {
      Vec2 dq = Vec2::Zero();
      dq[j] = h;
      const Vec2 G_plus = arm.gravity(d, q + dq), G_minus = arm.gravity(d, q - dq);
      K.col(j) = (G_plus - G_minus) / (2 * h);
      EXPECT_NEAR(arm.gravity(d, q)[j], (arm.potential_energy(d, q + dq) - arm.potential_energy(d, q - dq)) / (2 * h),
                  1e-6);
    }
    EXPECT_LT((K - arm.gravity_jacobian(d, q)).norm(), 1e-6);
  }
}

TEST(TwoLinkArm, RefusesAMassMatrixThatIsNotPositiveDefinite) {
  try {
    TwoLinkArm(1.0, 5.0, 1.0, 0.5, 1.0, 1.0);
    FAIL() << "accepted an arm whose M(q) is indefinite";
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.name(), "arm");
    EXPECT_NE(std::string(e.what()).find("positive definite"), std::string::npos);
  }
  EXPECT_THROW(TwoLinkArm(-1.0, 0.0, 1.0, 0.0, 1.0, 1.0), ArgumentError);
  EXPECT_THROW(TwoLinkArm(NAN, 0.0, 1.0, 0.0, 1.0, 1.0), ArgumentError);
  // b = 0.6, m11 = 1 makes M11 = 1 − 1.2 < 0 at cos q2 = −1 only: the check must look at both ends.
  EXPECT_THROW(TwoLinkArm(1.0, 0.0, 1.0, 0.6, 1.0, 1.0), ArgumentError);
  // M11 > 0 at both ends (4 and 2) but det M = 4·1 − 5.5² < 0 at cos q2 = +1: the determinant decides.
  EXPECT_THROW(TwoLinkArm(3.0, 5.0, 1.0, 0.5, 1.0, 1.0), ArgumentError);
}

// ------------------------------------------------------------------------------ friction

TEST(DahlFriction, RateAndTorqueAtAWorkedState) {
  const auto f = paper_friction();  // fv = (1, 1.2), σ1 = (1, 1), FC = (5, 1)
  Vec2 s_dot, F;
  f.evaluate(Vec2(2.0, -1.0), Vec2(1.0, 0.5), Vec2(0.1, 0.2), s_dot, F);
  EXPECT_NEAR(s_dot[0], 1.0 * (2.0 - 2.0 * 1.0 / 5.0) + 0.1, 1e-15);
  EXPECT_NEAR(s_dot[1], 1.0 * (-1.0 - 1.0 * 0.5 / 1.0) + 0.2, 1e-15);
  EXPECT_NEAR(F[0], 1.0 * 2.0 + 1.0, 1e-15);
  EXPECT_NEAR(F[1], 1.2 * -1.0 + 0.5, 1e-15);
  const auto b = f.linear_blocks(Vec2(0.05, 0.05));  // Λ = σ1 v̄ / FC
  EXPECT_NEAR(b.rate_s[0], -0.05 / 5.0, 1e-17);
  EXPECT_NEAR(b.rate_s[1], -0.05 / 1.0, 1e-17);
  EXPECT_EQ(b.rate_v, Vec2(1.0, 1.0));
  EXPECT_EQ(b.torque_v, Vec2(1.0, 1.2));
  EXPECT_EQ(b.torque_s, Vec2(1.0, 1.0));
  EXPECT_EQ(b.torque_w2, Vec2::Zero());
}

TEST(DahlFriction, LinearBlocksScaleWithSigma1) {
  // σ1 ≠ 1, so that Λ = σ1 v̄ / FC and the rate's v-block σ1 are not confused with v̄ / FC and 1
  // (the paper's σ1 = (1, 1) cannot tell them apart).
  const DahlFriction<2> f(Vec2(1.0, 1.2), Vec2(3.0, 0.5), Vec2(5.0, 2.0));  // fv, σ1, FC
  const auto b = f.linear_blocks(Vec2(0.05, 0.2));
  EXPECT_NEAR(b.rate_s[0], -3.0 * 0.05 / 5.0, 1e-17);
  EXPECT_NEAR(b.rate_s[1], -0.5 * 0.2 / 2.0, 1e-17);
  EXPECT_EQ(b.rate_v, Vec2(3.0, 0.5));
  EXPECT_EQ(b.torque_v, Vec2(1.0, 1.2));
  EXPECT_EQ(b.torque_s, Vec2(1.0, 1.0));
  EXPECT_EQ(b.torque_w2, Vec2::Zero());
}

TEST(DahlFriction, StoredEnergyIsHalfTheSquaredStateOverSigma1) {
  // Σ s_i² / (2 σ1_i): the spring storage of the energy checks, worked at σ1 = (3, 0.5), s = (2, 1).
  const DahlFriction<2> f(Vec2(1.0, 1.2), Vec2(3.0, 0.5), Vec2(5.0, 2.0));
  EXPECT_NEAR(f.stored_energy(Vec2(2.0, 1.0)), 0.5 * (4.0 / 3.0 + 1.0 / 0.5), 1e-15);
}

TEST(DahlFriction, RefusesBadCoefficientsNamingThem) {
  try {
    DahlFriction<2>(Vec2(1.0, 1.0), Vec2(1.0, 1.0), Vec2(5.0, 0.0));  // FC = 0: ṡ would divide by zero
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.name(), "fc");
  }
  try {
    DahlFriction<2>(Vec2(1.0, 1.0), Vec2(1.0, 0.0), Vec2(5.0, 1.0));
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.name(), "sigma1");
  }
  try {
    DahlFriction<Dynamic>(Eigen::VectorXd::Ones(3), Eigen::VectorXd::Ones(2), Eigen::VectorXd::Ones(3));
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.name(), "sigma1");  // the size mismatch names the argument that disagrees with fv
  }
  EXPECT_THROW(DahlFriction<2>(Vec2(-1.0, 1.0), Vec2::Ones(), Vec2::Ones()), ArgumentError);
}

TEST(LuGreFriction, RateAndTorqueAtAWorkedState) {
  const LuGreFriction<2> f(Vec2(100.0, 50.0), Vec2(2.0, 0.0), Vec2(0.5, 0.1), Vec2(1.0, 2.0), Vec2(2.0, 2.0),
                           Vec2(1.0, 0.5));
  Vec2 z_dot, F;
  f.evaluate(Vec2(1.0, -0.25), Vec2(0.01, -0.02), Vec2(0.0, 0.3), z_dot, F);
  const double g1 = 1.0 + (2.0 - 1.0) * std::exp(-1.0);  // g(v) = FC + (FS − FC) exp(−(v/vs)²)
  const double zd1 = 1.0 - 100.0 * 1.0 / g1 * 0.01;
  EXPECT_NEAR(z_dot[0], zd1, 1e-14);
  EXPECT_NEAR(F[0], 100.0 * 0.01 + 2.0 * zd1 + 0.5 * 1.0, 1e-13);
  const double zd2 = -0.25 - 50.0 * 0.25 / 2.0 * -0.02 + 0.3 / 50.0;  // FS = FC: g = 2; w2/σ0
  EXPECT_NEAR(z_dot[1], zd2, 1e-14);
  EXPECT_NEAR(F[1], 50.0 * -0.02 + 0.0 + 0.1 * -0.25, 1e-13);
  const auto b = f.linear_blocks(Vec2(0.1, 0.0));  // Λ = σ0 v̄ / g(v̄)
  const double leak = 100.0 * 0.1 / (1.0 + std::exp(-0.01));
  EXPECT_NEAR(b.rate_s[0], -leak, 1e-12);
  EXPECT_EQ(b.rate_s[1], 0.0);
  EXPECT_NEAR(b.torque_s[0], 100.0 - 2.0 * leak, 1e-12);
  EXPECT_EQ(b.torque_v, Vec2(2.5, 0.1));
  EXPECT_EQ(b.torque_w2, Vec2(2.0 / 100.0, 0.0));       // σ1/σ0
  EXPECT_EQ(b.rate_w2, Vec2(1.0 / 100.0, 1.0 / 50.0));  // 1/σ0
}

TEST(LuGreFriction, RefusesBadCoefficientsNamingThem) {
  auto name_of = [](auto make) -> std::string {
    try {
      make();
    } catch (const ArgumentError& e) {
      return e.name();
    }
    return "";
  };
  const Vec2 one = Vec2::Ones();
  EXPECT_EQ(name_of([&] { LuGreFriction<2>(Vec2(0.0, 1.0), one, one, one, one, one); }), "sigma0");
  EXPECT_EQ(name_of([&] { LuGreFriction<2>(one, Vec2(-1.0, 0.0), one, one, one, one); }), "sigma1");
  EXPECT_EQ(name_of([&] { LuGreFriction<2>(one, one, one, Vec2(2.0, 1.0), one, one); }), "fs");  // fs < fc
  EXPECT_EQ(name_of([&] { LuGreFriction<2>(one, one, one, one, one, Vec2(0.0, 1.0)); }), "vs");
}

// z after h from the closed form of ż = v − a z + r with v, r constant: e^{−ah} z + (1 − e^{−ah})(v + r)/a
// (1 − e^{−ah} written with expm1 so that it stays accurate for small a·h).
double constant_v_solution(double a, double z, double v, double w2, double h) {
  return std::exp(-a * h) * z - std::expm1(-a * h) * (v + w2) / a;
}

TEST(LuGreFriction, ExponentialUpdateIsExactForConstantVelocity) {
  const LuGreFriction<1> f(Vec<1>::Constant(1e5), Vec<1>::Zero(), Vec<1>::Zero(), Vec<1>::Constant(2.0),
                           Vec<1>::Constant(3.0), Vec<1>::Constant(0.1));
  for (double v : {1e-9, 1e-6, 1e-4, 1e-3, 0.05, 1.0, -2.0}) {  // a·h from 5e-11 (series) to 50 (exp)
    for (double h : {1e-3, 1e-4}) {
      const double g = 2.0 + 1.0 * std::exp(-(v / 0.1) * (v / 0.1));
      const double a = 1e5 * std::abs(v) / g;
      Vec<1> z = Vec<1>::Constant(3e-5);
      f.advance(Vec<1>::Constant(v), Vec<1>::Constant(v), Vec<1>::Constant(0.01), h, z);
      EXPECT_NEAR(z[0], constant_v_solution(a, 3e-5, v, 0.01 / 1e5, h), 1e-14 + 1e-12 * std::abs(z[0]))  // w2/σ0
          << "v = " << v << ", h = " << h << ", a h = " << a * h;
    }
  }
}

TEST(LuGreFriction, ExponentialUpdateIsExactWhileAJointSlidesWithLinearVelocity) {
  // With FS = FC (g constant) and w2 = 0, ż = |v|(sign v − σ0 z / FC) is linear with constant
  // coefficients in the distance travelled, so for v(t) linear without a sign change the
  // update at the mid-point velocity is exact. Reference: the true ODE (a(v(t)) varying) by
  // 1e5 tiny RK4 steps.
  const LuGreFriction<1> f(Vec<1>::Constant(2e3), Vec<1>::Zero(), Vec<1>::Zero(), Vec<1>::Constant(1.5),
                           Vec<1>::Constant(1.5), Vec<1>::Constant(0.05));
  for (const auto& [v0, v1] : {std::pair{1e-4, 2e-3}, {0.2, 0.1}, {1.0, 1.5}, {-0.3, -0.29}}) {
    const double h = 1e-3;
    auto rate = [&](double t, double z) {
      const double v = v0 + (v1 - v0) * t / h;
      return v - 2e3 * std::abs(v) / 1.5 * z;
    };
    double z = -4e-4;
    const int substeps = 100000;
    const double k = h / substeps;
    for (int i = 0; i < substeps; ++i) {
      const double t = i * k;
      const double k1 = rate(t, z), k2 = rate(t + k / 2, z + k / 2 * k1), k3 = rate(t + k / 2, z + k / 2 * k2),
                   k4 = rate(t + k, z + k * k3);
      z += k / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    Vec<1> zu = Vec<1>::Constant(-4e-4);
    f.advance(Vec<1>::Constant(v0), Vec<1>::Constant(v1), Vec<1>::Zero(), h, zu);
    EXPECT_NEAR(zu[0], z, 1e-14 + 1e-10 * std::abs(z)) << "v0 = " << v0 << ", v1 = " << v1;
  }
}

TEST(LuGreFriction, ExponentialUpdateLimits) {
  const Vec<1> zero = Vec<1>::Zero();
  // a → 0 (the mid-point velocity is 0): z + h ((v0 + v1)/2 + w2/σ0).
  const LuGreFriction<1> f(Vec<1>::Constant(1e5), zero, zero, Vec<1>::Constant(1.0), Vec<1>::Constant(1.0),
                           Vec<1>::Constant(0.01));
  Vec<1> z = Vec<1>::Constant(1e-5);
  f.advance(Vec<1>::Constant(-0.3), Vec<1>::Constant(0.3), Vec<1>::Constant(0.1), 1e-3, z);
  EXPECT_NEAR(z[0], 1e-5 + 1e-3 * 0.1 / 1e5, 1e-18);
  // a → ∞ (a h = 1e5): z → v/a (the steady deflection), whatever z was.
  z = Vec<1>::Constant(0.5);
  f.advance(Vec<1>::Constant(1.0), Vec<1>::Constant(1.0), zero, 1.0, z);
  EXPECT_NEAR(z[0], 1.0 / 1e5, 1e-15);
  // either side of a h = 0.1, where the update switches from its series to the closed form, it
  // matches the exact solution for a constant v
  for (double x : {0.1 * (1 - 1e-9), 0.1 * (1 + 1e-9), 0.05, 0.2}) {
    const double v = x / (1e5 * 1e-3);  // a = σ0 |v| / FC (FS = FC)
    Vec<1> zz = Vec<1>::Constant(2e-6);
    f.advance(Vec<1>::Constant(v), Vec<1>::Constant(v), zero, 1e-3, zz);
    EXPECT_NEAR(zz[0], constant_v_solution(1e5 * v, 2e-6, v, 0.0, 1e-3), 1e-14 * std::abs(zz[0])) << "a h = " << x;
  }
}

// ------------------------------------------------------------------------------ the plant

TEST(Plant, RhsAtAWorkedState) {
  // q = q_d = (0, π/2), v = 0, Fd = (1, 0.5), τ = (10, 2), w = 0 (formulation §2):
  // G = (6.174, 6.174), C v = 0, M = [[8.77, 0.76], [0.76, 0.62]], v̇ = M⁻¹ (τ − G − Fd).
  const DahlPlant plant(TwoLinkArm(), paper_friction());
  auto d = plant.createData();
  DahlPlant::State x, dx;
  x << 0.0, 0.0, 0.0, 0.0, 1.0, 0.5;
  plant.rhs(d, Vec2(0.0, kPi / 2), x, Vec2(10.0, 2.0), DahlPlant::Disturbance::Zero(), dx);
  const double r1 = 10.0 - 6.174 - 1.0, r2 = 2.0 - 6.174 - 0.5, det = 8.77 * 0.62 - 0.76 * 0.76;
  EXPECT_EQ(dx.head<2>(), Vec2::Zero());
  EXPECT_NEAR(dx[2], (0.62 * r1 - 0.76 * r2) / det, 1e-12);
  EXPECT_NEAR(dx[3], (-0.76 * r1 + 8.77 * r2) / det, 1e-12);
  EXPECT_EQ(dx.tail<2>(), Vec2::Zero());  // |v| = 0: the Dahl state holds
  // w1 adds to τ, w2 to ṡ, w0 does nothing
  DahlPlant::Disturbance w;
  w << 7.0, -7.0, 1.0, 2.0, 0.3, -0.4;
  plant.rhs(d, Vec2(0.0, kPi / 2), x, Vec2(10.0, 2.0), w, dx);
  EXPECT_NEAR(dx[2], (0.62 * (r1 + 1.0) - 0.76 * (r2 + 2.0)) / det, 1e-12);
  EXPECT_NEAR(dx[4], 0.3, 1e-15);
  EXPECT_NEAR(dx[5], -0.4, 1e-15);
}

TEST(Plant, RhsAndStepAgreeWithTheOracle) {
  for (const auto& c : reference::plant_cases) {
    const DahlPlant plant(TwoLinkArm(c.arm[0], c.arm[1], c.arm[2], c.arm[3], c.arm[4], c.arm[5]),
                          DahlFriction<2>(Vec2(c.fv), Vec2(c.sigma1), Vec2(c.fc)));
    auto d = plant.createData();
    const Vec2 q_d(c.q_d), tau(c.tau);
    const DahlPlant::State x = Eigen::Map<const DahlPlant::State>(c.x);
    const DahlPlant::Disturbance w = Eigen::Map<const DahlPlant::Disturbance>(c.w);
    DahlPlant::State dx;
    plant.rhs(d, q_d, x, tau, w, dx);
    const DahlPlant::State want = Eigen::Map<const DahlPlant::State>(c.rhs);
    EXPECT_LT((dx - want).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, want.cwiseAbs().maxCoeff())) << c.name;
    DahlPlant::State s = x;
    plant.step(d, q_d, s, tau, w, c.dt);
    const DahlPlant::State want_step = Eigen::Map<const DahlPlant::State>(c.step);
    EXPECT_LT((s - want_step).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, want_step.cwiseAbs().maxCoeff())) << c.name;
  }
}

TEST(Plant, LuGreStepAgreesWithTheOracle) {
  for (const auto& c : reference::lugre_cases) {
    const LuGrePlant plant(TwoLinkArm(), LuGreFriction<2>(Vec2(c.sigma0), Vec2(c.sigma1), Vec2(c.sigma2), Vec2(c.fc),
                                                          Vec2(c.fs), Vec2(c.vs)));
    auto d = plant.createData();
    const LuGrePlant::State x = Eigen::Map<const LuGrePlant::State>(c.x);
    const LuGrePlant::Disturbance w = Eigen::Map<const LuGrePlant::Disturbance>(c.w);
    LuGrePlant::State dx, s = x;
    plant.rhs(d, Vec2(c.q_d), x, Vec2(c.tau), w, dx);
    const LuGrePlant::State want = Eigen::Map<const LuGrePlant::State>(c.rhs);
    EXPECT_LT((dx - want).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, want.cwiseAbs().maxCoeff())) << c.name;
    plant.step(d, Vec2(c.q_d), s, Vec2(c.tau), w, c.dt);
    const LuGrePlant::State want_step = Eigen::Map<const LuGrePlant::State>(c.step);
    EXPECT_LT((s - want_step).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, want_step.cwiseAbs().maxCoeff())) << c.name;
  }
}

TEST(Plant, RefusesBadLimits) {
  // (a friction model of another joint count does not compile with a fixed-size arm)
  try {
    DahlPlant(TwoLinkArm(), paper_friction(), Vec2(40.0, 0.0));
    FAIL();
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.name(), "torque_limit");
  }
  const DahlPlant limited(TwoLinkArm(), paper_friction(), Vec2(40.0, 5.0));
  Vec2 tau(100.0, -100.0);
  limited.saturate(tau);
  EXPECT_EQ(tau, Vec2(40.0, -5.0));
  const DahlPlant unlimited(TwoLinkArm(), paper_friction());
  tau << 1e300, -1e300;
  unlimited.saturate(tau);
  EXPECT_EQ(tau, Vec2(1e300, -1e300));
}

template <class P>
void expect_unforced_plant_never_gains_storage(const P& plant, typename P::State x, double dt, int steps) {
  auto d = plant.createData();
  const Vec2 q_d(0.1, 0.3);
  const typename P::Disturbance w = P::Disturbance::Zero();
  double E = plant.stored_energy(d, q_d, x);
  for (int k = 0; k < steps; ++k) {
    plant.step(d, q_d, x, Vec2::Zero(), w, dt);
    const double E_next = plant.stored_energy(d, q_d, x);
    ASSERT_LE(E_next, E + 1e-10 * std::max(1.0, std::abs(E))) << "step " << k;
    E = E_next;
  }
}

TEST(Plant, UnforcedDahlPlantNeverGainsStorage) {
  DahlPlant::State x;
  x << 0.5, -0.4, 0.8, -1.5, 0.2, -0.1;
  expect_unforced_plant_never_gains_storage(DahlPlant(TwoLinkArm(), paper_friction()), x, 1e-3, 5000);
}

TEST(Plant, UnforcedLuGrePlantNeverGainsStorageWhileItIsPassive) {
  // LuGre is passive (F·v ≥ d/dt σ0 z²/2) while σ1|v| ≤ 4 g(v): with σ1 = 10 and FC ≥ 1 that
  // holds for |v| ≤ 0.4 rad/s. Start slow enough that it holds along the run (checked).
  const LuGrePlant plant(TwoLinkArm(), stiff_lugre(10.0));
  LuGrePlant::State x;
  x << 0.02, -0.03, 0.05, -0.08, 2e-5, -1e-5;
  auto d = plant.createData();
  LuGrePlant::State s = x;
  for (int k = 0; k < 3000; ++k) {
    plant.step(d, Vec2(0.1, 0.3), s, Vec2::Zero(), LuGrePlant::Disturbance::Zero(), 1e-3);
    ASSERT_LE(s.segment<2>(2).cwiseAbs().maxCoeff(), 0.4) << "left the passive region; the test's premise fails";
  }
  expect_unforced_plant_never_gains_storage(plant, x, 1e-3, 3000);
}

// The reference of the stiff test: plain RK4 on the full (e, v, z) ODE with tiny steps, where
// explicit integration is stable (a·dt ≤ σ0 |v| / FC · 1e-6 ≤ 0.2 here).
LuGrePlant::State fine_rk4(const LuGrePlant& plant, LuGrePlant::State x, const Vec2& q_d, const Vec2& tau,
                           double horizon, double dt) {
  auto d = plant.createData();
  Rk4<6> rk4;
  const LuGrePlant::Disturbance w = LuGrePlant::Disturbance::Zero();
  const long steps = std::lround(horizon / dt);
  for (long k = 0; k < steps; ++k)
    rk4.step([&](const LuGrePlant::State& s, LuGrePlant::State& ds) { plant.rhs(d, q_d, s, tau, w, ds); }, x, dt);
  return x;
}

TEST(Plant, StiffLuGreStepIsStableAndAccurateAtOneMillisecond) {
  const LuGrePlant plant(TwoLinkArm(), stiff_lugre());
  auto d = plant.createData();
  const Vec2 q_d(0.1, 0.3);
  auto ad = plant.arm().createData();
  // gravity held, plus a torque that makes joint 1 slide and leaves joint 2 stuck
  const Vec2 tau = plant.arm().gravity(ad, q_d) + Vec2(8.0, 0.5);
  LuGrePlant::State x = LuGrePlant::State::Zero();
  LuGrePlant::State ref = x;
  for (int segment = 0; segment < 5; ++segment) {  // compare every 0.1 s over 0.5 s
    for (int k = 0; k < 100; ++k) plant.step(d, q_d, x, tau, LuGrePlant::Disturbance::Zero(), 1e-3);
    ref = fine_rk4(plant, ref, q_d, tau, 0.1, 1e-6);
    ASSERT_TRUE(x.allFinite());
    EXPECT_LT((x.head<2>() - ref.head<2>()).cwiseAbs().maxCoeff(), 2e-4) << "positions at t = " << 0.1 * (segment + 1);
    EXPECT_LT((x.segment<2>(2) - ref.segment<2>(2)).cwiseAbs().maxCoeff(), 5e-3) << "velocities";
  }
  EXPECT_GT(std::abs(x[2]), 0.05) << "joint 1 slides";
}

TEST(Plant, StiffLuGreSlidingFastStaysAccurateWherePlainRk4BlowsUp) {
  // Sliding at 1 rad/s: the bristle decay rate a = σ0|v|/g reaches 2e4 1/s, a·dt = 20 at 1 ms.
  const LuGrePlant plant(TwoLinkArm(), stiff_lugre());
  auto d = plant.createData();
  auto ad = plant.arm().createData();
  const Vec2 q_d(0.1, 0.3);
  const Vec2 tau = plant.arm().gravity(ad, q_d);
  // the bristles start at their sliding deflection sign(v) g(v)/σ0 (unloaded bristles at 1 rad/s
  // would be an impulsive transient of 50 µs that no 1 ms step resolves)
  LuGrePlant::State x0;
  x0 << 0.0, 0.0, 1.0, -0.5, 5.0 / 1e5, -1.0 / 1e5;
  LuGrePlant::State x = x0;
  for (int k = 0; k < 300; ++k) plant.step(d, q_d, x, tau, LuGrePlant::Disturbance::Zero(), 1e-3);
  const LuGrePlant::State ref = fine_rk4(plant, x0, q_d, tau, 0.3, 1e-6);
  ASSERT_TRUE(x.allFinite());
  EXPECT_LT((x.head<2>() - ref.head<2>()).cwiseAbs().maxCoeff(), 2e-4);
  EXPECT_LT((x.segment<2>(2) - ref.segment<2>(2)).cwiseAbs().maxCoeff(), 5e-3);
  // plain RK4 at the same 1 ms on the full state blows up: why the exponential update exists
  LuGrePlant::State y = x0;
  Rk4<6> rk4;
  bool blew_up = false;
  for (int k = 0; k < 300 && !blew_up; ++k) {
    rk4.step([&](const LuGrePlant::State& s,
                 LuGrePlant::State& ds) { plant.rhs(d, q_d, s, tau, LuGrePlant::Disturbance::Zero(), ds); },
             y, 1e-3);
    blew_up = !y.allFinite() || y.cwiseAbs().maxCoeff() > 1e6;
  }
  EXPECT_TRUE(blew_up);
}

TEST(Plant, LuGreJointStaysStuckUnderASlowTorqueBelowCoulomb) {
  // A joint at rest with gravity compensated; a torque ramped slowly to 0.8 FC moves it only by
  // the bristle deflection τ/σ0, not by sliding.
  const LuGrePlant plant(TwoLinkArm(8.77, 0.76, 0.62, 0.51, 0.0, 0.0), stiff_lugre());
  auto d = plant.createData();
  LuGrePlant::State x = LuGrePlant::State::Zero();
  const double ramp_time = 2.0, tau_max = 0.8 * 1.0;  // joint 2: FC = 1
  for (int k = 0; k < 3000; ++k) {
    const double t = k * 1e-3;
    const Vec2 tau(0.0, tau_max * std::min(1.0, t / ramp_time));
    plant.step(d, Vec2::Zero(), x, tau, LuGrePlant::Disturbance::Zero(), 1e-3);
  }
  const double deflection = tau_max / 1e5;
  EXPECT_GT(std::abs(x[1]), 0.5 * deflection);
  EXPECT_LT(std::abs(x[1]), 3.0 * deflection) << "q2 moved " << x[1] << " rad, bristle deflection " << deflection;
  EXPECT_LT(std::abs(x[3]), 1e-4);
}

// Critical bristle damping σ1_i = 2√(σ0 M_ii(0)) (M_ii = 9.79, 0.62 kg m²), vs = 1e-3.
LuGreFriction<2> critical_lugre(double sigma0) {
  return {Vec2::Constant(sigma0), Vec2(2.0 * std::sqrt(sigma0 * 9.79), 2.0 * std::sqrt(sigma0 * 0.62)),
          Vec2(1.0, 1.2),         Vec2(5.0, 1.0),
          Vec2(6.0, 1.5),         Vec2::Constant(1e-3)};
}

TEST(Plant, StuckStiffBristlesStayAtTheirDeflectionAtOneMillisecond) {
  // σ0 = 1e6 … 1e8 with critical damping: a stuck joint is a spring of √(σ0/m) up to 1.3e4 rad/s,
  // beyond RK4 at 1 ms; the sub-stepped step holds both joints (no gravity) under a constant
  // torque of FC/2 at the quasi-static bristle deflection −(FS/σ0) ln(1 − τ/FS) (by hand, the
  // slow-push value; the sudden load's overshoot relaxes) within 20 %, at rest.
  for (const double sigma0 : {1e6, 1e7, 1e8}) {
    const LuGrePlant plant(TwoLinkArm(8.77, 0.76, 0.62, 0.51, 0.0, 0.0), critical_lugre(sigma0));
    auto d = plant.createData();
    LuGrePlant::State x = LuGrePlant::State::Zero();
    const Vec2 tau(2.5, 0.5), fs(6.0, 1.5);
    for (int k = 0; k < 500; ++k) plant.step(d, Vec2::Zero(), x, tau, LuGrePlant::Disturbance::Zero(), 1e-3);
    ASSERT_TRUE(x.allFinite()) << "sigma0 = " << sigma0;
    for (int i = 0; i < 2; ++i) {
      const double quasi_static = -(fs[i] / sigma0) * std::log1p(-tau[i] / fs[i]);
      EXPECT_NEAR(x[i], quasi_static, 0.2 * quasi_static) << "joint " << i << ", sigma0 = " << sigma0;
      EXPECT_LT(std::abs(x[2 + i]), 1e-6);
    }
  }
}

TEST(Plant, BristlesBeyondTheSubStepCapAreRefusedNamingDt) {
  const LuGrePlant plant(TwoLinkArm(), critical_lugre(1e14));
  auto d = plant.createData();
  LuGrePlant::State x = LuGrePlant::State::Zero();
  const LuGrePlant::State before = x;
  try {
    plant.step(d, Vec2::Zero(), x, Vec2::Zero(), LuGrePlant::Disturbance::Zero(), 1e-3);
    FAIL() << "accepted";
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.name(), "dt");
  }
  EXPECT_EQ(x, before);  // the state untouched
}

TEST(Plant, StepAllocatesNothing) {
  const DahlPlant dahl(TwoLinkArm(), paper_friction());
  const LuGrePlant lugre(TwoLinkArm(), stiff_lugre());
  const LuGrePlant stiffest(TwoLinkArm(), critical_lugre(1e8));  // sub-stepped
  auto dd = dahl.createData();
  auto ld = lugre.createData();
  auto sd = stiffest.createData();
  LuGrePlant::State zs = LuGrePlant::State::Constant(1e-8);
  DahlPlant::State x = DahlPlant::State::Constant(0.1);
  LuGrePlant::State z = LuGrePlant::State::Constant(1e-5);
  const test::CountAllocations count;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 100; ++k) {
    dahl.step(dd, Vec2(0.1, 0.3), x, Vec2(1.0, 2.0), DahlPlant::Disturbance::Zero(), 1e-3);
    lugre.step(ld, Vec2(0.1, 0.3), z, Vec2(1.0, 2.0), LuGrePlant::Disturbance::Zero(), 1e-3);
    stiffest.step(sd, Vec2(0.1, 0.3), zs, Vec2(1.0, 2.0), LuGrePlant::Disturbance::Zero(), 1e-3);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(count.count(), 0);
}

// The stateless sigmoid (friction/sigmoid.hpp): its plant step and a closed loop on it allocate
// nothing, and its friction-state slots stay exactly 0.
TEST(SigmoidFriction, PlantStepAndClosedLoopAllocateNothing) {
  using SigmoidPlant = Plant<TwoLinkArm, SigmoidFriction<2>>;
  const SigmoidPlant plant(TwoLinkArm(),
                           SigmoidFriction<2>(Vec2(0.55, 0.87), Vec2(5.1, 9.1), Vec2(0.04, 0.026), Vec2(0.1, 0.2)));
  const PdGravity<TwoLinkArm> pd(TwoLinkArm(), Vec2(0.1, 0.3), Vec2(100.0, 50.0), Vec2(20.0, 10.0), Vec2(0.01, 0.01),
                                 Vec2::Constant(std::numeric_limits<double>::infinity()));
  auto d = plant.createData();
  auto cd = pd.createData();
  pd.reset(cd, Vec2::Zero());
  SigmoidPlant::State x = SigmoidPlant::State::Zero();
  x[2] = 1.0;  // a fast start: the friction near its Coulomb level
  SimulationOptions opt;
  opt.steps = 500;
  Trajectory<SigmoidPlant> tr;
  tr.resize(opt.steps, 2, pd.state_size());
  const test::CountAllocations count;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 100; ++k)
    plant.step(d, Vec2(0.1, 0.3), x, Vec2(1.0, 2.0), SigmoidPlant::Disturbance::Constant(0.5), 1e-3);
  simulate_into(plant, d, pd, cd, x, opt, {}, tr);
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(count.count(), 0);
  EXPECT_EQ(x.tail<2>(), Vec2::Zero());  // w2 = 0.5 drove nothing: no state
  EXPECT_TRUE(tr.x.allFinite());
}

}  // namespace
