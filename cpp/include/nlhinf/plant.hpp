// The manipulator with friction in the deviation coordinates of formulation §2.
//
// State x = (e, v, F) ∈ R³ⁿ with e = q − q_d, v = q̇, F = Fd; disturbance w = (w0, w1, w2).
//   ė = v
//   v̇ = M⁻¹(q)[τ + w1 − C(q, v) v − G(q) − fv v − F],   q = q_d + e      (22),(23),(25)
//   Ḟ = σ1 v − σ1 diag|v| FC⁻¹ F + w2                                   (26)
// With τ = G(q_d) + u (27) this is §2's v̇ = M⁻¹[u + w1 − Cv − (G(q) − G(q_d)) − fv v − F].
// w0 only corrupts the measurement y = q + w0 (29) and does not enter here.
#pragma once

#include "nlhinf/dahl_friction.hpp"
#include "nlhinf/types.hpp"

namespace nlhinf {

template <class Arm>
struct Plant {
  static constexpr int n = Arm::dof;   // joints
  static constexpr int nx = 3 * n;     // states (e, v, F)
  static constexpr int nw = 3 * n;     // disturbances (w0, w1, w2)
  using JointVec = Vec<n>;
  using JointMat = Mat<n>;
  using State = Vec<nx>;
  using Disturbance = Vec<nw>;

  Arm arm;
  DahlFriction<n> friction;

  // ẋ for absolute torque tau (n×1) at target q_d (n×1), state x (3n×1), disturbance w (3n×1).
  void rhs(const JointVec& q_d, const State& x, const JointVec& tau, const Disturbance& w,
           State& dx) const {
    JointMat Minv;
    rhs(q_d, x, tau, w, dx, Minv);
  }

  // As rhs(), and also returns M⁻¹(q_d + e) (the regulator reuses it).
  void rhs(const JointVec& q_d, const State& x, const JointVec& tau, const Disturbance& w,
           State& dx, JointMat& Minv) const {
    const auto e = x.template segment<n>(0);
    const auto v = x.template segment<n>(n);
    const auto F = x.template segment<n>(2 * n);
    const JointVec q = q_d + e;
    const JointVec rhs_torque = tau + w.template segment<n>(n) - arm.coriolis(q, v) * v -
                                arm.gravity(q) - friction.torque(v, F);
    dx.template segment<n>(0) = v;
    Minv = arm.mass(q).inverse();  // fixed-size closed-form inverse
    dx.template segment<n>(n).noalias() = Minv * rhs_torque;
    dx.template segment<n>(2 * n) = friction.rate(v, F, w.template segment<n>(2 * n));
  }

  State rhs(const JointVec& q_d, const State& x, const JointVec& tau, const Disturbance& w) const {
    State dx;
    rhs(q_d, x, tau, w, dx);
    return dx;
  }

  // Mechanical energy T + U plus the Dahl spring's Σ F_i²/(2σ1_i): never increases when
  // τ = 0 and w = 0 (a storage function of the unforced plant).
  double stored_energy(const JointVec& q_d, const State& x) const {
    const auto e = x.template segment<n>(0);
    const auto v = x.template segment<n>(n);
    const auto F = x.template segment<n>(2 * n);
    const JointVec q = q_d + e;
    return 0.5 * v.dot(arm.mass(q) * v) + arm.potential_energy(q) +
           0.5 * F.cwiseAbs2().cwiseQuotient(friction.sigma1).sum();
  }
};

}  // namespace nlhinf
