// LuGre friction (Canudas de Wit, Olsson, Åström, Lischinsky 1995) per joint: the second
// friction model. Bristle deflection z (one state per joint):
//
//   ż = q̇ − σ0 |q̇| z / g(q̇) + w2/σ0,    g(v) = FC + (FS − FC) exp(−(v/vs)²)   (Stribeck curve)
//   F = σ0 z + σ1 ż + σ2 q̇
//
// w2 is a friction force rate [N m/s] as for Dahl (σ0 ż gets w2): one disturbance means the same
// for both models.
//
// Realistic bristles are stiff (σ0 up to 1e5 N m/rad): the decay rate a = σ0|v|/g(v) reaches
// 1e4–1e5 1/s while sliding, far beyond what explicit RK4 at dt = 1 ms can follow. So the
// state is advanced by advance(): with v̄ the mid-point velocity of the step and a = a(v̄)
// frozen,
//   z ← e^{−x} z + h φ1(x) (v̄ + w2),   x = a h,   φ1(x) = (1 − e^{−x})/x,
// the exact solution of ż = v̄ − a z + w2 (the exponential update MuJoCo uses for its bristle
// state). It is stable for any a, and exact for the bristle equation itself (w2 = 0) whenever v
// moves linearly without changing sign and g is constant (|v| ≫ vs): then ż = |v|(sign v −
// σ0 z/g) is linear with constant coefficients in the distance travelled, ∫|v| dt = h|v̄|.
// Limits: a → 0 gives z + h(v̄ + w2) (trapezoid); a → ∞ gives (v̄ + w2)/a(v̄) = sign(v̄) g(v̄)/σ0
// + w2/a (the quasi-static deflection). Holding v̄ matters: a linear v(t) with the decay frozen
// would tend to v1/a(v̄) instead, off by v̇h/(2v) while the joint accelerates (a first-order
// error in the bristle force).
// Across velocity reversals and stick–slip transitions (the kink of |v|) any fixed step is only
// first order: the tests give the error measured against a stiff reference solver.
//
// Passivity: with storage σ0 z²/2, F·v ≥ d/dt(σ0 z²/2) whenever σ1|v| ≤ 4 g(v) (write v = ż + a z
// in F·v; the quadratic form in (z, ż) is positive semidefinite exactly then).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>

#include "nlhinf/friction/dahl.hpp"

namespace nlhinf {

template <int N>
class LuGreFriction {
 public:
  static constexpr int dof = N;
  static constexpr const char* name = "LuGre";
  static constexpr bool has_state = true;
  static constexpr const char* summary = "LuGre friction per joint (Canudas de Wit et al. 1995).";
  static constexpr bool stiff = true;
  static constexpr bool w2_enters_torque = true;  // through σ1 ż
  static constexpr const char* state_name = "z";
  using JointVec = Vec<N>;
  static constexpr std::array<const char*, 6> parameters = {"sigma0", "sigma1", "sigma2", "fc", "fs", "vs"};

  // sigma0 > 0 bristle stiffness [N m/rad], sigma1 ≥ 0 bristle damping [N m s/rad], sigma2 ≥ 0
  // viscous [N m s/rad], 0 < fc ≤ fs Coulomb and static levels [N m], vs > 0 Stribeck speed [rad/s].
  LuGreFriction(const JointVec& sigma0, const JointVec& sigma1, const JointVec& sigma2, const JointVec& fc,
                const JointVec& fs, const JointVec& vs)
      : sigma0_(sigma0),
        sigma1_(sigma1),
        sigma2_(sigma2),
        fc_(fc),
        fs_(fs),
        vs_(vs),
        w2_rate_(sigma0.cwiseInverse()),
        w2_torque_(sigma1.cwiseQuotient(sigma0)) {
    const Eigen::Index n = sigma0_.size();
    for (const auto& [a, name] :
         {std::pair{&sigma1_, "sigma1"}, {&sigma2_, "sigma2"}, {&fc_, "fc"}, {&fs_, "fs"}, {&vs_, "vs"}})
      check::size(*a, n, 1, name);
    check::positive_entries(sigma0_, "sigma0");
    check::nonnegative_entries(sigma1_, "sigma1");
    check::nonnegative_entries(sigma2_, "sigma2");
    check::positive_entries(fc_, "fc");
    check::positive_entries(vs_, "vs");
    check::finite_entries(fs_, "fs");
    if (!(fs_.array() >= fc_.array()).all())
      check::fail("fs", check::show(fs_), "every entry must be >= fc (static >= Coulomb level)");
  }

  int nv() const { return static_cast<int>(sigma0_.size()); }
  auto values() const { return std::tie(sigma0_, sigma1_, sigma2_, fc_, fs_, vs_); }

  // g(v) of the Stribeck curve, elementwise.
  JointVec stribeck(const JointVec& v) const {
    return fc_ + (fs_ - fc_).cwiseProduct((-(v.cwiseQuotient(vs_)).cwiseAbs2()).array().exp().matrix());
  }

  // a(v) = σ0|v|/g(v): the decay rate of z at velocity v.
  JointVec decay(const JointVec& v) const { return sigma0_.cwiseProduct(v.cwiseAbs()).cwiseQuotient(stribeck(v)); }

  template <class V, class Z, class W>
  void evaluate(const Eigen::MatrixBase<V>& v, const Eigen::MatrixBase<Z>& z, const Eigen::MatrixBase<W>& w2,
                JointVec& z_dot, JointVec& F) const {
    for (Eigen::Index i = 0; i < z.size(); ++i) {
      z_dot[i] = v[i] - decay_at(i, v[i]) * z[i] + w2[i] / sigma0_[i];
      F[i] = sigma0_[i] * z[i] + sigma1_[i] * z_dot[i] + sigma2_[i] * v[i];
    }
  }

  // a_i(v) = σ0_i |v| / g_i(v) for one joint.
  double decay_at(Eigen::Index i, double v) const {
    const double r = v / vs_[i];
    return sigma0_[i] * std::abs(v) / (fc_[i] + (fs_[i] - fc_[i]) * std::exp(-r * r));
  }

  // z after a time h from z (in place), for a step whose velocity goes from v0 to v1, w2 held
  // (see the top of this file).
  template <class V0, class V1, class W, class Z>
  void advance(const Eigen::MatrixBase<V0>& v0, const Eigen::MatrixBase<V1>& v1, const Eigen::MatrixBase<W>& w2,
               double h, Eigen::MatrixBase<Z>& z) const {
    for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = advance_at(i, v0[i], v1[i], w2[i], h, z[i]);
  }

  // advance() for joint i alone.
  double advance_at(Eigen::Index i, double v0, double v1, double w2, double h, double z) const {
    const double v_mid = 0.5 * (v0 + v1);
    const double x = decay_at(i, v_mid) * h;
    const double phi1 = x > 0.0 ? -std::expm1(-x) / x : 1.0;  // (1 − e^{−x})/x, accurate for small x too
    return std::exp(-x) * z + h * phi1 * (v_mid + w2 / sigma0_[i]);
  }

  // ẑ after h of ẑ' = v − a(v) ẑ + b/σ0 with v, b held: the exponential update with v0 = v1 = v.
  double advance_held(Eigen::Index i, double v, double b, double h, double z) const {
    return advance_at(i, v, v, b, h, z);
  }

  // The rule for a step of h (plant and observers): joint i's z takes the exponential update
  // (advance_at) when it slides fast, a·h above kExplicitDecay at the step's start velocity v0 or
  // at the velocity v1 its first stage predicts for the end (v0 + h v̇0: a joint breaking away
  // under a large torque reaches a·h ≫ 1 within the step), where explicit RK4 would be inaccurate
  // and soon unstable (RK4's real stability limit is 2.79, hence the margin; measured on a
  // stick–slip run: 1.0 is about as accurate as 2.0, 0.25 is worse). Below it the joint sticks or
  // slides slowly and stays on RK4. (a grows with |v|: g falls from FS to FC.)
  static constexpr double kExplicitDecay = 1.0;
  bool slides_fast(Eigen::Index i, double v0, double v1, double h) const {
    return decay_at(i, std::max(std::abs(v0), std::abs(v1))) * h > kExplicitDecay;
  }

  // Stuck bristles (a ≈ 0) are a damped spring on each joint, m q̈ = −σ0 z − (σ1 + σ2) q̇ with
  // ż = q̇ (formulation §11), coupled through the inertia: every mode λ of the stuck joints solves
  // λ² m_x + λ d_x + k_x = 0, m_x = x*Mx, d_x = x*Dx, k_x = x*Kx on its shape x (D = diag(σ1 + σ2),
  // K = diag σ0). So |λ| ≤ δ/2 + √(δ²/4 + κ) with δ ≥ max d_x/m_x = λmax(D^½ M⁻¹ D^½) and
  // κ ≥ λmax(K^½ M⁻¹ K^½), each bounded by its matrix's largest absolute row sum. This bounds
  // the fastest bristle mode [1/s] for the inverse inertia Minv = M⁻¹(q) (≈ √(σ0/m) = 4·10³ 1/s
  // at σ0 = 1e7, m = 0.6 kg m²): what an explicit step of stuck joints must resolve (Plant::step
  // sub-steps by it).
  template <class W>
  double stuck_rate(const Eigen::MatrixBase<W>& Minv) const {
    double delta = 0.0, kappa = 0.0;
    for (Eigen::Index i = 0; i < Minv.rows(); ++i) {
      double d_row = 0.0, k_row = 0.0;
      for (Eigen::Index j = 0; j < Minv.cols(); ++j) {
        const double w = std::abs(Minv(i, j));
        d_row += std::sqrt((sigma1_[i] + sigma2_[i]) * (sigma1_[j] + sigma2_[j])) * w;
        k_row += std::sqrt(sigma0_[i] * sigma0_[j]) * w;
      }
      delta = std::max(delta, d_row);
      kappa = std::max(kappa, k_row);
    }
    return 0.5 * delta + std::sqrt(0.25 * delta * delta + kappa);
  }

  // Λ = a(v̄) = σ0 v̄ / g(v̄): ż ≈ v − Λ z + w2/σ0, F ≈ (σ1 + σ2) v + (σ0 − σ1Λ) z + (σ1/σ0) w2.
  LinearBlocks<N> linear_blocks(const JointVec& v_bar) const {
    check::size(v_bar, sigma0_.size(), 1, "v_bar");
    check::nonnegative_entries(v_bar, "v_bar");
    const JointVec leak = decay(v_bar);
    return {JointVec::Ones(sigma0_.size()),       -leak,      sigma1_ + sigma2_,
            sigma0_ - sigma1_.cwiseProduct(leak), w2_torque_, w2_rate_};
  }

  // Σ σ0 z²/2, the bristles' elastic energy.
  double stored_energy(const JointVec& z) const { return 0.5 * sigma0_.dot(z.cwiseAbs2()); }

  const JointVec& w2_torque() const { return w2_torque_; }  // ∂F/∂w2 = σ1/σ0
  const JointVec& w2_rate() const { return w2_rate_; }      // ∂ż/∂w2 = 1/σ0
  const JointVec& damping() const { return sigma1_; }       // ∂F/∂ż = σ1
  const JointVec& sigma0() const { return sigma0_; }
  const JointVec& sigma1() const { return sigma1_; }
  const JointVec& sigma2() const { return sigma2_; }
  const JointVec& fc() const { return fc_; }
  const JointVec& fs() const { return fs_; }
  const JointVec& vs() const { return vs_; }

 private:
  JointVec sigma0_, sigma1_, sigma2_, fc_, fs_, vs_, w2_rate_, w2_torque_;
};

}  // namespace nlhinf
