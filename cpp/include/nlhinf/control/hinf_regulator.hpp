// The nonlinear H∞ observer-based output feedback (paper (33)–(34), formulation §7): a controller
// (control/controller.hpp) built on a nominal Plant<Arm, Friction>.
//
//   ξ̇ = f1(ξ) + f2(ξ) + [γ⁻² g1(ξ)g1(ξ)ᵀ − g2(ξ)g2(ξ)ᵀ] P ξ + Z C2ᵀ (y − q_d − h2(ξ))   (33)
//   u  = −g2(ξ)ᵀ P ξ,      τ = G(q_d) + u                                             (34),(27)
//
// ξ = (ê, v̂, ŝ). The observer carries the full nonlinear nominal model, friction included:
// f1 + f2 is the nominal plant's rhs at τ = G(q_d), w = 0, and g1, g2 are the plant's (see
// plant.hpp). With s = Pξ split as (s_e, s_v, s_s) and D = ∂F/∂w2:
//   γ⁻² g1g1ᵀ s − g2g2ᵀ s = [0 ; M⁻¹((γ⁻² − 1) M⁻¹ s_v − γ⁻² D w) ; γ⁻² w],  w = s_s − D M⁻¹ s_v
//   u = −M⁻¹ s_v.
// With Dahl friction D = 0, which is the paper's g1.
//
// ξ advances by RK4 at the controller period with y held. A stiff friction model in the
// controller's own model (LuGre with realistic σ0) makes the observer stiff too: keep such a
// controller's period well below 2.8/Λ or design it on a Dahl model (formulation §5).
#pragma once

#include "nlhinf/control/controller.hpp"
#include "nlhinf/plant.hpp"
#include "nlhinf/sim/rk4.hpp"

namespace nlhinf {

template <class PlantT>
class HinfRegulator {
 public:
  using Nominal = PlantT;
  static constexpr int dof = PlantT::dof;
  static constexpr int nx = PlantT::nx;
  using JointVec = typename PlantT::JointVec;
  using State = typename PlantT::State;
  using Gain = Mat<nx>;

  struct Data {
    State xi, s;
    JointVec tau, Minv_sv, innovation, w, scratch;
    typename PlantT::Data plant;
    typename PlantT::Disturbance no_disturbance;
    Rk4<nx> rk4;
    explicit Data(const HinfRegulator& r)
        : xi(State::Zero(r.state_size())), s(r.state_size()), tau(r.nv()), Minv_sv(r.nv()), innovation(r.nv()),
          w(r.nv()), scratch(r.nv()), plant(r.nominal_.createData()),
          no_disturbance(PlantT::Disturbance::Zero(r.state_size())), rk4(r.state_size()) {}
  };

  // nominal: the controller's model; P, Z: 3n×3n symmetric solutions of (13)/(14); gamma > 0;
  // q_d: target (n). Throws ArgumentError naming the argument.
  HinfRegulator(PlantT nominal, const Gain& P, const Gain& Z, double gamma, const JointVec& q_d)
      : nominal_(std::move(nominal)), P_(P), Z_(Z), gamma_(check::positive(gamma, "gamma")),
        inv_gamma2_(1.0 / (gamma * gamma)), q_d_(q_d) {
    const int n3 = nominal_.state_size();
    check::size(P_, n3, n3, "P");
    check::size(Z_, n3, n3, "Z");
    check::symmetric(P_, "P");
    check::symmetric(Z_, "Z");
    check::size(q_d_, nominal_.nv(), 1, "q_d");
    check::finite_entries(q_d_, "q_d");
    if (!(inv_gamma2_ > 0.0)) check::fail("gamma", check::show(gamma), "must be at most 1e150 (γ⁻² underflows)");
    auto arm_data = nominal_.arm().createData();
    tau_eq_ = nominal_.arm().gravity(arm_data, q_d_);
  }

  int nv() const { return nominal_.nv(); }
  int state_size() const { return nominal_.state_size(); }
  std::string state_label(int i) const { return block_label("xi_", {"e", "v", PlantT::Friction::state_name}, nv(), i); }
  Data createData() const { return Data(*this); }
  const JointVec& target() const { return q_d_; }
  const JointVec& equilibrium_torque() const { return tau_eq_; }

  // ξ̇ of (33) for the measured absolute position y (n), into dxi (3n); also writes u(ξ) of (34)
  // into *u when given (the same bits as control()).
  template <class DX>
  void rhs(Data& d, const State& xi, const JointVec& y, Eigen::MatrixBase<DX>& dxi, JointVec* u = nullptr) const {
    const int n = nv();
    nominal_.rhs(d.plant, q_d_, xi, tau_eq_, d.no_disturbance, dxi);  // f1(ξ) + f2(ξ), leaves M⁻¹(q_d + ê)
    d.s.noalias() = P_ * xi;
    auto dv = dxi.template segment<dof>(n, n);
    auto ds = dxi.template segment<dof>(2 * n, n);
    if constexpr (PlantT::closed_form_inverse) {
      const auto& Minv = d.plant.Minv;
      d.Minv_sv.noalias() = Minv * d.s.template segment<dof>(n, n);
      if (u != nullptr) *u = -d.Minv_sv;
      if constexpr (!PlantT::Friction::w2_enters_torque) {
        dv.noalias() += (inv_gamma2_ - 1.0) * (Minv * d.Minv_sv);
        ds += inv_gamma2_ * d.s.template segment<dof>(2 * n, n);
      } else {
        const auto& D = nominal_.friction().w2_torque();
        d.w = d.s.template segment<dof>(2 * n, n) - D.cwiseProduct(d.Minv_sv);
        d.innovation = (inv_gamma2_ - 1.0) * d.Minv_sv - inv_gamma2_ * D.cwiseProduct(d.w);  // scratch
        dv.noalias() += Minv * d.innovation;
        ds += inv_gamma2_ * d.w;
      }
    } else {  // run-time sizes: M⁻¹ b by Cholesky solves (the same terms)
      nominal_.solve_mass(d.plant, d.s.template segment<dof>(n, n), d.Minv_sv);
      if (u != nullptr) *u = -d.Minv_sv;
      if constexpr (!PlantT::Friction::w2_enters_torque) {
        nominal_.solve_mass(d.plant, d.Minv_sv, d.scratch);  // M⁻¹ M⁻¹ s_v
        dv += (inv_gamma2_ - 1.0) * d.scratch;
        ds += inv_gamma2_ * d.s.template segment<dof>(2 * n, n);
      } else {
        const auto& D = nominal_.friction().w2_torque();
        d.w = d.s.template segment<dof>(2 * n, n) - D.cwiseProduct(d.Minv_sv);
        d.scratch = (inv_gamma2_ - 1.0) * d.Minv_sv - inv_gamma2_ * D.cwiseProduct(d.w);
        nominal_.solve_mass(d.plant, d.scratch, d.innovation);
        dv += d.innovation;
        ds += inv_gamma2_ * d.w;
      }
    }
    d.innovation = y - q_d_ - xi.template segment<dof>(0, n);  // y − q_d − h2(ξ)
    dxi.noalias() += Z_.leftCols(n) * d.innovation;             // Z C2ᵀ (…), C2 = [I 0 0]
  }

  // u = −g2(ξ)ᵀ P ξ = −M⁻¹(q_d + ê) (Pξ)_v  (34).
  JointVec control(Data& d, const State& xi) const {
    State dxi(state_size());
    JointVec u(nv());
    rhs(d, xi, q_d_, dxi, &u);
    return u;
  }

  // τ_k = G(q_d) + u(ξ_k), the torque to hold on [t_k, t_k + dt); then ξ advances to t_k + dt by
  // one RK4 step with y held. u comes from the first RK4 stage (evaluated at ξ_k).
  const JointVec& step(Data& d, const JointVec& y, double dt) const {
    JointVec* first = &d.tau;
    d.rk4.step([&](const State& s, State& ds) { rhs(d, s, y, ds, first); first = nullptr; }, d.xi, dt);
    d.tau += tau_eq_;
    return d.tau;
  }

  // ξ(0) = 0 (the paper's choice, formulation §7), whatever y0.
  void reset(Data& d, const JointVec& /*y0*/) const { d.xi.setZero(); }
  const State& state(const Data& d) const { return d.xi; }
  void set_state(Data& d, const Eigen::Ref<const Eigen::VectorXd>& xi) const {
    check_controller_state(xi, state_size(), "xi0");
    d.xi = xi;
  }

  const PlantT& nominal() const { return nominal_; }
  const Gain& P() const { return P_; }
  const Gain& Z() const { return Z_; }
  double gamma() const { return gamma_; }

 private:
  PlantT nominal_;
  Gain P_, Z_;
  double gamma_, inv_gamma2_;
  JointVec q_d_, tau_eq_;
};

}  // namespace nlhinf
