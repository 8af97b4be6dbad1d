// LuGre friction (Canudas de Wit, Olsson, Åström, Lischinsky 1995) per joint: the second
// friction model. Bristle deflection z (one state per joint):
//
//   ż = q̇ − σ0 |q̇| z / g(q̇) + w2,    g(v) = FC + (FS − FC) exp(−(v/vs)²)   (Stribeck curve)
//   F = σ0 z + σ1 ż + σ2 q̇
//
// Realistic bristles are stiff (σ0 up to 1e5 N m/rad): the decay rate a = σ0|v|/g(v) reaches
// 1e4–1e5 1/s while sliding, far beyond what explicit RK4 at dt = 1 ms can follow. So the
// state is advanced by advance(), the exact solution of ż = v(t) − a z + w2 over the step with
// v(t) linear between the step's end points and a frozen at the end point's velocity (the
// exponential update MuJoCo uses for its bristle state, here with a linear rather than constant
// v): stable for any a, exact in the limits a → 0 (trapezoid) and a → ∞ (z → v/a), and
// consistent with the rate ż = v − a(v) z evaluated at the end, which is what keeps the σ1 ż
// term of F small in steady sliding (freezing a at the mid-point makes that term O(σ1 Δv)).
// Across velocity reversals and stick–slip transitions (the kink of |v|) any fixed step is only
// first order: bench/RESULTS.md and the tests give the measured error against a fine step.
//
// Passivity: with storage σ0 z²/2, F·v ≥ d/dt(σ0 z²/2) whenever σ1|v| ≤ 4 g(v) (write v = ż + a z
// in F·v; the quadratic form in (z, ż) is positive semidefinite exactly then).
#pragma once

#include <cmath>

#include "nlhinf/friction/dahl.hpp"

namespace nlhinf {

template <int N>
class LuGreFriction {
 public:
  static constexpr int dof = N;
  static constexpr bool stiff = true;
  static constexpr bool w2_enters_torque = true;  // through σ1 ż
  static constexpr const char* state_name = "z";
  using JointVec = Vec<N>;

  // sigma0 > 0 bristle stiffness [N m/rad], sigma1 ≥ 0 bristle damping [N m s/rad], sigma2 ≥ 0
  // viscous [N m s/rad], 0 < fc ≤ fs Coulomb and static levels [N m], vs > 0 Stribeck speed [rad/s].
  LuGreFriction(const JointVec& sigma0, const JointVec& sigma1, const JointVec& sigma2, const JointVec& fc,
                const JointVec& fs, const JointVec& vs)
      : sigma0_(sigma0), sigma1_(sigma1), sigma2_(sigma2), fc_(fc), fs_(fs), vs_(vs) {
    const Eigen::Index n = sigma0_.size();
    for (const auto& [a, name] : {std::pair{&sigma1_, "sigma1"}, {&sigma2_, "sigma2"}, {&fc_, "fc"}, {&fs_, "fs"}, {&vs_, "vs"}})
      check::size(*a, n, 1, name);
    check::positive_entries(sigma0_, "sigma0");
    check::nonnegative_entries(sigma1_, "sigma1");
    check::nonnegative_entries(sigma2_, "sigma2");
    check::positive_entries(fc_, "fc");
    check::positive_entries(vs_, "vs");
    check::finite_entries(fs_, "fs");
    if (!(fs_.array() >= fc_.array()).all()) check::fail("fs", check::show(fs_), "every entry must be >= fc (static >= Coulomb level)");
  }

  int nv() const { return static_cast<int>(sigma0_.size()); }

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
      z_dot[i] = v[i] - decay_at(i, v[i]) * z[i] + w2[i];
      F[i] = sigma0_[i] * z[i] + sigma1_[i] * z_dot[i] + sigma2_[i] * v[i];
    }
  }

  // a_i(v) = σ0_i |v| / g_i(v) for one joint.
  double decay_at(Eigen::Index i, double v) const {
    const double r = v / vs_[i];
    return sigma0_[i] * std::abs(v) / (fc_[i] + (fs_[i] - fc_[i]) * std::exp(-r * r));
  }

  // z after a time h from z (in place), with v linear from v0 to v1, w2 held and the decay rate
  // frozen at a(v1).
  template <class V0, class V1, class W, class Z>
  void advance(const Eigen::MatrixBase<V0>& v0, const Eigen::MatrixBase<V1>& v1, const Eigen::MatrixBase<W>& w2, double h,
               Eigen::MatrixBase<Z>& z) const {
    for (Eigen::Index i = 0; i < z.size(); ++i) z[i] = advance_at(i, v0[i], v1[i], w2[i], h, z[i]);
  }

  // advance() for joint i alone.
  double advance_at(Eigen::Index i, double v0, double v1, double w2, double h, double z) const {
    const double x = decay_at(i, v1) * h;
    double phi1, phi2;  // φ1(x) = (1 − e^{−x})/x, φ2(x) = (1 − φ1)/x
    if (x < 0.1) {      // series: cancellation-free, truncation below 3e-15
      phi1 = 0.0;
      phi2 = 0.0;
      double term = 1.0, fact1 = 1.0, fact2 = 2.0;
      for (int k = 0; k < 8; ++k) {
        phi1 += term / fact1;
        phi2 += term / fact2;
        term *= -x;
        fact1 *= k + 2;
        fact2 *= k + 3;
      }
    } else {
      phi1 = -std::expm1(-x) / x;
      phi2 = (1.0 - phi1) / x;
    }
    return std::exp(-x) * z + h * phi1 * (v0 + w2) + h * phi2 * (v1 - v0);
  }

  // Λ = a(v̄) = σ0 v̄ / g(v̄): ż ≈ v − Λ z + w2, F ≈ (σ1 + σ2) v + (σ0 − σ1Λ) z + σ1 w2.
  LinearBlocks<N> linear_blocks(const JointVec& v_bar) const {
    check::size(v_bar, sigma0_.size(), 1, "v_bar");
    check::nonnegative_entries(v_bar, "v_bar");
    const JointVec leak = decay(v_bar);
    return {JointVec::Ones(sigma0_.size()), -leak, sigma1_ + sigma2_, sigma0_ - sigma1_.cwiseProduct(leak), sigma1_};
  }

  // Σ σ0 z²/2, the bristles' elastic energy.
  double stored_energy(const JointVec& z) const { return 0.5 * sigma0_.dot(z.cwiseAbs2()); }

  const JointVec& w2_torque() const { return sigma1_; }  // ∂F/∂w2
  const JointVec& sigma0() const { return sigma0_; }
  const JointVec& sigma1() const { return sigma1_; }
  const JointVec& sigma2() const { return sigma2_; }
  const JointVec& fc() const { return fc_; }
  const JointVec& fs() const { return fs_; }
  const JointVec& vs() const { return vs_; }

 private:
  JointVec sigma0_, sigma1_, sigma2_, fc_, fs_, vs_;
};

}  // namespace nlhinf
