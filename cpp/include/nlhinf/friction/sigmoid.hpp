// Smooth Coulomb–viscous friction per joint, the sigmoid identified on a real 7-joint arm (Gaz,
// Cognetti, Oliva, Robuffo Giordano, De Luca, RA-L 2019): a stateless (static) friction model.
//
//   F = φ1 σ(φ2 (q̇ + φ3)) − φ1 σ(φ2 φ3) + fv q̇,    σ(x) = 1/(1 + e^{−x})
//
// F(0) = 0, F is increasing in q̇ (σ is), so F q̇ ≥ 0: passive, with no storage. The offset φ3
// shifts the curve; F tends to φ1 (1 − σ(φ2 φ3)) + fv q̇ for q̇ → +∞ and −φ1 σ(φ2 φ3) + fv q̇ for
// q̇ → −∞ (an asymmetric Coulomb level, as measured).
//
// No friction state: the n state slots of the plant (friction/concept.hpp) keep ṡ = 0 and are not
// read; w2 enters nothing (a force-rate disturbance has no state to drive). The H∞ design and the
// friction observer need a friction state and refuse this model: they design on a Dahl or LuGre
// model fitted to it (the true form stays unknown to them).
#pragma once

#include <array>
#include <cmath>
#include <tuple>
#include <utility>

#include "nlhinf/check.hpp"
#include "nlhinf/friction/concept.hpp"
#include "nlhinf/types.hpp"

namespace nlhinf {

template <int N>
class SigmoidFriction {
 public:
  static constexpr int dof = N;
  static constexpr const char* name = "Sigmoid";
  static constexpr const char* summary =
      "Smooth Coulomb-viscous sigmoid friction per joint, stateless (Gaz et al., RA-L 2019).";
  static constexpr bool has_state = false;
  static constexpr bool stiff = false;
  static constexpr bool w2_enters_torque = false;
  static constexpr const char* state_name = "unused";  // the slots a stateless model leaves at 0
  using JointVec = Vec<N>;
  static constexpr std::array<const char*, 4> parameters = {"phi1", "phi2", "phi3", "fv"};

  // phi1 ≥ 0 level [N m], phi2 > 0 steepness [s/rad], phi3 finite offset [rad/s], fv ≥ 0 viscous
  // [N m s/rad]; each finite.
  SigmoidFriction(const JointVec& phi1, const JointVec& phi2, const JointVec& phi3, const JointVec& fv)
      : phi1_(phi1), phi2_(phi2), phi3_(phi3), fv_(fv), offset_(phi1.size()), slope_(phi1.size()) {
    const Eigen::Index n = phi1_.size();
    for (const auto& [a, label] : {std::pair{&phi2_, "phi2"}, {&phi3_, "phi3"}, {&fv_, "fv"}})
      check::size(*a, n, 1, label);
    check::nonnegative_entries(phi1_, "phi1");
    check::positive_entries(phi2_, "phi2");
    check::finite_entries(phi3_, "phi3");
    check::nonnegative_entries(fv_, "fv");
    for (Eigen::Index i = 0; i < n; ++i) {
      const double x = phi2_[i] * phi3_[i];
      offset_[i] = phi1_[i] * logistic(x);
      slope_[i] = phi1_[i] * phi2_[i] * logistic(x) * logistic(-x) + fv_[i];  // ∂F/∂q̇ at 0: σ' = σ(x)σ(−x)
    }
  }

  int nv() const { return static_cast<int>(phi1_.size()); }
  auto values() const { return std::tie(phi1_, phi2_, phi3_, fv_); }

  // σ(x) = 1/(1 + e^{−x}) written so that no exponential overflows: e^{−|x|} ≤ 1.
  static double logistic(double x) {
    const double e = std::exp(-std::abs(x));
    return x >= 0.0 ? 1.0 / (1.0 + e) : e / (1.0 + e);
  }

  template <class V, class S, class W>
  void evaluate(const Eigen::MatrixBase<V>& v, const Eigen::MatrixBase<S>& s, const Eigen::MatrixBase<W>& /*w2*/,
                JointVec& s_dot, JointVec& F) const {
    for (Eigen::Index i = 0; i < s.size(); ++i) {
      s_dot[i] = 0.0;
      F[i] = phi1_[i] * logistic(phi2_[i] * (v[i] + phi3_[i])) - offset_[i] + fv_[i] * v[i];
    }
  }

  // F ≈ F'(0) v: the sigmoid's slope at rest, torque_v = φ1 φ2 σ(φ2φ3)(1 − σ(φ2φ3)) + fv. No state
  // blocks (all 0). v̄ is checked like every model's but has no leak to set.
  LinearBlocks<N> linear_blocks(const JointVec& v_bar) const {
    check::size(v_bar, phi1_.size(), 1, "v_bar");
    check::nonnegative_entries(v_bar, "v_bar");
    const JointVec zero = JointVec::Zero(phi1_.size());
    return {zero, zero, slope_, zero, zero, zero};
  }

  // No state to advance (the friction observer refuses this model at compile time).
  double advance_held(Eigen::Index /*i*/, double /*v*/, double /*b*/, double /*h*/, double s) const { return s; }

  double stored_energy(const JointVec& /*s*/) const { return 0.0; }

  const JointVec& phi1() const { return phi1_; }
  const JointVec& phi2() const { return phi2_; }
  const JointVec& phi3() const { return phi3_; }
  const JointVec& fv() const { return fv_; }

 private:
  JointVec phi1_, phi2_, phi3_, fv_;
  JointVec offset_, slope_;  // φ1 σ(φ2 φ3) and ∂F/∂q̇ at 0
};

}  // namespace nlhinf
