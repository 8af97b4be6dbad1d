// Viscous + Dahl friction acting independently in each joint (paper (23)–(26)): the first
// friction model.
//
//   F = fv q̇ + s                                 (23),(25)   s = Fd, the Dahl state
//   ṡ = σ1 q̇ − σ1 diag|q̇| FC⁻¹ s + w2            (24),(26)
//
// The friction concept (what Plant uses; elementwise per joint, so no Data):
//   static constexpr int dof;          joints (Dynamic: run time); one friction state per joint
//   static constexpr bool stiff;       true: the state is advanced by advance() (exact exponential
//                                      update), not by the plant's RK4
//   static constexpr bool w2_enters_torque;   false when ∂F/∂w2 = 0 (then g1 is the paper's);
//                                      when true, w2_torque() gives ∂F/∂w2 and w2_rate() ∂ṡ/∂w2
//   (stiff models also: damping() = ∂F/∂ṡ, and advance_at / decay_at, see friction/lugre.hpp)
// The disturbance w2 has the units of a friction force rate [N m/s] for every model: it is the
// paper's w2 for Dahl, and a model whose state is not a force scales it (LuGre: ż gets w2/σ0).
//   static constexpr const char* state_name;  label of the state ("F" for Dahl's Fd)
//   int nv() const;
//   void evaluate(v, s, w2, s_dot, F) const;   ṡ and the total friction torque F
//   LinearBlocks<dof> linear_blocks(v_bar) const;   the linearization at rest with the
//                                      describing-function leak Λ at joint speed v̄ (formulation §5)
//   double stored_energy(s) const;     the storage of the friction state (energy checks)
#pragma once

#include <string>

#include "nlhinf/check.hpp"
#include "nlhinf/types.hpp"

namespace nlhinf {

// Diagonal blocks of a friction model linearized at v = 0, s = 0 with the describing-function
// leak at v̄ (formulation §5): ṡ ≈ rate_v v + rate_s s + rate_w2 w2, F ≈ torque_v v + torque_s s
// + torque_w2 w2. rate_s = −Λ.
template <int N>
struct LinearBlocks {
  Vec<N> rate_v, rate_s, torque_v, torque_s, torque_w2, rate_w2;
};

template <int N>
class DahlFriction {
 public:
  static constexpr int dof = N;
  static constexpr bool stiff = false;
  static constexpr bool w2_enters_torque = false;
  static constexpr const char* state_name = "F";
  using JointVec = Vec<N>;

  // fv ≥ 0 viscous [N m s/rad], sigma1 > 0 Dahl stiffness [N m/rad], fc > 0 Coulomb level [N m].
  DahlFriction(const JointVec& fv, const JointVec& sigma1, const JointVec& fc) : fv_(fv), sigma1_(sigma1), fc_(fc) {
    check::nonnegative_entries(fv_, "fv");
    check::size(sigma1_, fv_.size(), 1, "sigma1");
    check::size(fc_, fv_.size(), 1, "fc");
    check::positive_entries(sigma1_, "sigma1");
    check::positive_entries(fc_, "fc");
  }

  int nv() const { return static_cast<int>(fv_.size()); }

  template <class V, class S, class W>
  void evaluate(const Eigen::MatrixBase<V>& v, const Eigen::MatrixBase<S>& s, const Eigen::MatrixBase<W>& w2,
                JointVec& s_dot, JointVec& F) const {
    s_dot = sigma1_.cwiseProduct(v - v.cwiseAbs().cwiseProduct(s).cwiseQuotient(fc_)) + w2;  // (26)
    F = fv_.cwiseProduct(v) + s;                                                            // (23),(25)
  }

  // Λ = σ1 v̄ FC⁻¹: ṡ ≈ σ1 v − Λ s + w2, F = fv v + s.
  LinearBlocks<N> linear_blocks(const JointVec& v_bar) const {
    check::size(v_bar, fv_.size(), 1, "v_bar");
    check::nonnegative_entries(v_bar, "v_bar");
    const JointVec zero = JointVec::Zero(fv_.size());
    const JointVec one = JointVec::Ones(fv_.size());
    return {sigma1_, -sigma1_.cwiseProduct(v_bar).cwiseQuotient(fc_), fv_, one, zero, one};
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
