// The nonlinear H∞ observer-based output feedback (paper (33)–(34), formulation §7).
//
//   ξ̇ = f1(ξ) + f2(ξ) + [γ⁻² g1(ξ)g1(ξ)ᵀ − g2(ξ)g2(ξ)ᵀ] P ξ + Z C2ᵀ (y − q_d − h2(ξ))   (33)
//   u  = −g2(ξ)ᵀ P ξ,      τ = G(q_d) + u                                             (34),(27)
//
// ξ = (ê, v̂, F̂). The observer carries the full nonlinear nominal model, Dahl term included;
// f1 + f2 is the nominal plant's rhs at τ = G(q_d), w = 0. With g1 = [[0,0,0],[0,M⁻¹,0],[0,0,I]]
// and g2 = [0; M⁻¹; 0] (formulation §2), and s = Pξ split as (s_e, s_v, s_F):
//   [γ⁻² g1g1ᵀ − g2g2ᵀ] s = [0 ; (γ⁻² − 1) M⁻² s_v ; γ⁻² s_F],     u = −M⁻¹ s_v.
#pragma once

#include "nlhinf/plant.hpp"
#include "nlhinf/rk4.hpp"

namespace nlhinf {

template <class Arm>
class Regulator {
 public:
  using PlantT = Plant<Arm>;
  static constexpr int n = PlantT::n;
  static constexpr int nx = PlantT::nx;
  using JointVec = typename PlantT::JointVec;
  using JointMat = typename PlantT::JointMat;
  using State = typename PlantT::State;
  using Gain = Mat<nx>;

  // nominal: the controller's model; P, Z: 3n×3n symmetric solutions of (13)/(14);
  // gamma > 0; q_d: target (n×1); rho: weight of z = [u; ρ e] (only for reporting z).
  Regulator(const PlantT& nominal, const Gain& P, const Gain& Z, double gamma,
            const JointVec& q_d, double rho)
      : nominal_(nominal), P_(P), Z_(Z), gamma_(gamma), inv_gamma2_(1.0 / (gamma * gamma)),
        rho_(rho), q_d_(q_d), gravity_at_target_(nominal.arm.gravity(q_d)),
        xi_(State::Zero()) {}

  // ξ̇ for measurement y (absolute joint position, n×1), written into dxi (33).
  void rhs(const State& xi, const JointVec& y, State& dxi) const { rhs(xi, y, dxi, nullptr); }

  // As rhs(); when u is given, also writes u(ξ) = −M⁻¹ (Pξ)_v of (34) (same bits as control()).
  void rhs(const State& xi, const JointVec& y, State& dxi, JointVec* u) const {
    JointMat Minv;
    nominal_.rhs(q_d_, xi, gravity_at_target_, no_disturbance_, dxi, Minv);  // f1(ξ) + f2(ξ), M⁻¹(q_d + ê)
    State s;
    s.noalias() = P_ * xi;
    JointVec Minv_sv;
    Minv_sv.noalias() = Minv * s.template segment<n>(n);
    if (u != nullptr) *u = -Minv_sv;
    dxi.template segment<n>(n).noalias() += (inv_gamma2_ - 1.0) * (Minv * Minv_sv);
    dxi.template segment<n>(2 * n) += inv_gamma2_ * s.template segment<n>(2 * n);
    const JointVec innovation = y - q_d_ - xi.template segment<n>(0);  // y − q_d − h2(ξ)
    dxi.noalias() += Z_.template leftCols<n>() * innovation;          // Z C2ᵀ (…), C2 = [I 0 0]
  }

  // u = −g2(ξ)ᵀ P ξ = −M⁻¹(q_d + ê) (Pξ)_v  (34).
  // Written exactly as in rhs() so that rhs(…, &u) yields the same bits.
  JointVec control(const State& xi) const {
    const JointVec q_hat = q_d_ + xi.template segment<n>(0);
    const JointMat Minv = nominal_.arm.mass(q_hat).inverse();
    State s;
    s.noalias() = P_ * xi;
    JointVec Minv_sv;
    Minv_sv.noalias() = Minv * s.template segment<n>(n);
    return -Minv_sv;
  }

  // Sampled-data step at a sample instant t_k: returns u_k = u(ξ_k), the control to hold on
  // [t_k, t_k + dt), then advances ξ to t_k + dt by one RK4 step with y held.
  JointVec step(const JointVec& y, double dt) {
    JointVec u;
    JointVec* first = &u;  // the first RK4 stage is evaluated at ξ_k: it yields u(ξ_k) too
    rk4_.step([this, &y, &first](const State& s, State& ds) { rhs(s, y, ds, first); first = nullptr; }, xi_, dt);
    return u;
  }

  // Applied torque τ = G(q_d) + u (27).
  JointVec torque(const JointVec& u) const { return gravity_at_target_ + u; }

  void reset(const State& xi0 = State::Zero()) { xi_ = xi0; }
  const State& state() const { return xi_; }
  const PlantT& nominal() const { return nominal_; }
  const Gain& P() const { return P_; }
  const Gain& Z() const { return Z_; }
  double gamma() const { return gamma_; }
  double rho() const { return rho_; }
  const JointVec& target() const { return q_d_; }

 private:
  PlantT nominal_;
  Gain P_, Z_;
  double gamma_, inv_gamma2_, rho_;
  JointVec q_d_, gravity_at_target_;
  State xi_;
  Rk4<nx> rk4_;
  typename PlantT::Disturbance no_disturbance_ = PlantT::Disturbance::Zero();
};

}  // namespace nlhinf
