// Viscous + Dahl friction acting independently in each joint (paper (23)–(26)): the first
// friction model.
//
//   F = fv q̇ + s                                 (23),(25)   s = Fd, the Dahl state
//   ṡ = σ1 q̇ − σ1 diag|q̇| FC⁻¹ s + w2            (24),(26)
//
// The friction concept these models follow: friction/concept.hpp.
#pragma once

#include <array>
#include <cmath>
#include <string>
#include <tuple>

#include "nlhinf/check.hpp"
#include "nlhinf/friction/concept.hpp"
#include "nlhinf/types.hpp"

namespace nlhinf {

template <int N>
class DahlFriction {
 public:
  static constexpr int dof = N;
  static constexpr const char* name = "Dahl";
  static constexpr bool has_state = true;
  static constexpr const char* summary = "Viscous + Dahl friction per joint (paper (23)-(26)).";
  static constexpr bool stiff = false;
  static constexpr bool w2_enters_torque = false;
  static constexpr const char* state_name = "F";
  using JointVec = Vec<N>;
  static constexpr std::array<const char*, 3> parameters = {"fv", "sigma1", "fc"};

  // fv ≥ 0 viscous [N m s/rad], sigma1 > 0 Dahl stiffness [N m/rad], fc > 0 Coulomb level [N m].
  DahlFriction(const JointVec& fv, const JointVec& sigma1, const JointVec& fc) : fv_(fv), sigma1_(sigma1), fc_(fc) {
    check::nonnegative_entries(fv_, "fv");
    check::size(sigma1_, fv_.size(), 1, "sigma1");
    check::size(fc_, fv_.size(), 1, "fc");
    check::positive_entries(sigma1_, "sigma1");
    check::positive_entries(fc_, "fc");
  }

  int nv() const { return static_cast<int>(fv_.size()); }
  auto values() const { return std::tie(fv_, sigma1_, fc_); }

  template <class V, class S, class W>
  void evaluate(const Eigen::MatrixBase<V>& v, const Eigen::MatrixBase<S>& s, const Eigen::MatrixBase<W>& w2,
                JointVec& s_dot, JointVec& F) const {
    s_dot = sigma1_.cwiseProduct(v - v.cwiseAbs().cwiseProduct(s).cwiseQuotient(fc_)) + w2;  // (26)
    F = fv_.cwiseProduct(v) + s;                                                             // (23),(25)
  }

  // Λ = σ1 v̄ FC⁻¹: ṡ ≈ σ1 v − Λ s + w2, F = fv v + s.
  LinearBlocks<N> linear_blocks(const JointVec& v_bar) const {
    check::size(v_bar, fv_.size(), 1, "v_bar");
    check::nonnegative_entries(v_bar, "v_bar");
    const JointVec zero = JointVec::Zero(fv_.size());
    const JointVec one = JointVec::Ones(fv_.size());
    return {sigma1_, -sigma1_.cwiseProduct(v_bar).cwiseQuotient(fc_), fv_, one, zero, one};
  }

  // s after h of ṡ = σ1 v − (σ1|v|/FC) s + b with v, b held, for joint i: the exact solution.
  double advance_held(Eigen::Index i, double v, double b, double h, double s) const {
    const double x = sigma1_[i] * std::abs(v) / fc_[i] * h;
    const double phi1 = x < 1e-8 ? 1.0 - 0.5 * x : -std::expm1(-x) / x;  // (1 − e^{−x})/x
    return std::exp(-x) * s + h * phi1 * (sigma1_[i] * v + b);
  }

  // Σ s²/(2σ1): the Dahl "spring"; with it T + U never grows when τ = 0, w = 0.
  double stored_energy(const JointVec& s) const { return 0.5 * s.cwiseAbs2().cwiseQuotient(sigma1_).sum(); }

  const JointVec& fv() const { return fv_; }
  const JointVec& sigma1() const { return sigma1_; }
  const JointVec& fc() const { return fc_; }

 private:
  JointVec fv_, sigma1_, fc_;
};

// The paper's friction: fv = diag(1, 1.2), σ1 = diag(1, 1), FC = diag(5, 1).
inline DahlFriction<2> paper_friction() { return {Vec2(1.0, 1.2), Vec2(1.0, 1.0), Vec2(5.0, 1.0)}; }

}  // namespace nlhinf
