// The manipulator with friction in the deviation coordinates of formulation §2:
// Plant<Arm, Friction>, written once for any arm and friction model.
//
// State x = (e, v, s) ∈ R³ⁿ with e = q − q_d, v = q̇ and s the friction state (Fd for Dahl,
// the bristle deflection z for LuGre); disturbance w = (w0, w1, w2).
//   ė = v
//   v̇ = M⁻¹(q)[τ + w1 − C(q, v) v − G(q) − F(v, s, ṡ)],   q = q_d + e      (22),(23),(25)
//   ṡ = friction rate (+ w2)                                                 (26)
// With τ = G(q_d) + u (27) this is §2's v̇ = M⁻¹[u + w1 − Cv − (G(q) − G(q_d)) − F]. w0 only
// corrupts the measurement y = q + w0 (29) and does not enter here. The applied torque is
// limited to |τ_i| ≤ torque_limit_i (saturate()); the limit is +inf unless given.
//
// In the control-affine form (1): g2 = [0; M⁻¹; 0] and g1 = [[0, 0, 0], [0, M⁻¹, −M⁻¹D], [0, 0, B]]
// for (w0, w1, w2) with D = ∂F/∂w2 and B = ∂ṡ/∂w2 (Dahl: D = 0, B = I, the paper's; LuGre:
// D = σ1/σ0, B = 1/σ0, w2 being a force rate for both).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "nlhinf/check.hpp"
#include "nlhinf/sim/rk4.hpp"
#include "nlhinf/types.hpp"

namespace nlhinf {

template <class ArmT, class FrictionT>
class Plant {
 public:
  using Arm = ArmT;
  using Friction = FrictionT;
  static constexpr int dof = ArmT::dof;
  static_assert(FrictionT::dof == dof, "arm and friction need the same joint count");
  static constexpr int nx = times(3, dof);  // (e, v, s)
  static constexpr int nw = times(3, dof);  // (w0, w1, w2)
  using JointVec = Vec<dof>;
  using JointMat = Mat<dof>;
  using State = Vec<nx>;
  using Disturbance = Vec<nw>;
  // M⁻¹ in closed form (small fixed sizes), or M's Cholesky factor and solves (run-time sizes,
  // e.g. URDF arms: two triangular solves per product are cheaper than forming M⁻¹).
  static constexpr bool closed_form_inverse = dof != Dynamic && dof <= 4;

  // Everything a step writes: the arm's data, M⁻¹ (or for run-time sizes its Cholesky factor) of
  // the last rhs (the regulator reuses it, see solve_mass),
  // the friction's rate and torque, and the integrator's stages.
  struct Data {
    typename ArmT::Data arm;
    JointVec q, rhs_torque, s_dot, F, v0, s0;
    Eigen::Matrix<bool, dof, 1> exponential;  // joints whose friction state takes the exponential update
    JointMat Minv;
    Eigen::LLT<JointMat> llt;  // used when n is not small and fixed
    Rk4<nx> rk4;
    explicit Data(const Plant& p)
        : arm(p.arm_.createData()),
          q(p.nv()),
          rhs_torque(p.nv()),
          s_dot(p.nv()),
          F(p.nv()),
          v0(p.nv()),
          s0(p.nv()),
          exponential(p.nv()),
          Minv(p.nv(), p.nv()),
          llt(JointMat::Identity(p.nv(), p.nv())),
          rk4(3 * p.nv()) {}  // (llt computed once so that a copy of Data copies initialized members)
  };

  // torque_limit: |τ_i| ≤ torque_limit_i [N m], each > 0 (+inf: none, the default).
  Plant(ArmT arm, FrictionT friction)
      : arm_(std::move(arm)), friction_(std::move(friction)), torque_limit_(no_limit(arm_.nv())) {
    validate();
  }
  Plant(ArmT arm, FrictionT friction, const JointVec& torque_limit)
      : arm_(std::move(arm)), friction_(std::move(friction)), torque_limit_(torque_limit) {
    validate();
  }

  int nv() const { return arm_.nv(); }
  int state_size() const { return 3 * nv(); }
  Data createData() const { return Data(*this); }

  const ArmT& arm() const { return arm_; }
  const FrictionT& friction() const { return friction_; }
  const JointVec& torque_limit() const { return torque_limit_; }

  // ẋ for the absolute torque tau (n) at target q_d (n), state x (3n), disturbance w (3n), into
  // dx (3n); leaves M⁻¹(q_d + e) in d.Minv (run-time sizes: its Cholesky factor in d.llt; use
  // solve_mass for M⁻¹ b).
  template <class X, class DX>
  void rhs(Data& d, const JointVec& q_d, const Eigen::MatrixBase<X>& x, const JointVec& tau, const Disturbance& w,
           Eigen::MatrixBase<DX>& dx) const {
    const int n = nv();
    const auto e = x.template segment<dof>(0, n);
    const auto v = x.template segment<dof>(n, n);
    const auto s = x.template segment<dof>(2 * n, n);
    // q, ṡ and the torque balance: locals for a fixed joint count (kept in registers: this runs
    // at every RK4 stage of the plant and of the regulator), d's members for a run-time count (a
    // local would allocate; the unused locals stay empty).
    JointVec q_fixed, s_dot_fixed, torque_fixed;
    JointVec& q = dof != Dynamic ? q_fixed : d.q;
    JointVec& s_dot = dof != Dynamic ? s_dot_fixed : d.s_dot;
    JointVec& torque = dof != Dynamic ? torque_fixed : d.rhs_torque;
    q.noalias() = q_d + e;
    const auto& bias = arm_.bias(d.arm, q, v);  // the arm first: fewer values live across its sin/cos calls
    invert_mass(d, arm_.mass(d.arm, q));
    friction_.evaluate(v, s, w.template segment<dof>(2 * n, n), s_dot, d.F);
    torque = tau + w.template segment<dof>(n, n) - bias - d.F;
    dx.template segment<dof>(0, n) = v;
    auto dv = dx.template segment<dof>(n, n);
    solve_mass(d, torque, dv);
    dx.template segment<dof>(2 * n, n) = s_dot;
  }

  // Advances x by one step dt with tau and w held: classic RK4, or for a stiff friction model
  // split_step() in m equal sub-steps, m the fewest that keep the fastest stuck-bristle mode
  // (friction stuck_rate at M⁻¹(q_k), a bound) within kStuckReach of RK4's stability limit per
  // sub-step: m = 1 for soft bristles (σ0 = 1e5 on the paper arm), 7 at 1e7 and 21 at 1e8 with
  // critical damping. A stuck joint is a spring of ω = √(σ0/m) (formulation §11)
  // that RK4 at the full step would amplify; the fast-sliding joints' state is exact in every
  // sub-step. Throws ArgumentError naming dt when the bristles would need more than
  // kMaxSubsteps sub-steps (the run is refused, never returned unstable).
  void step(Data& d, const JointVec& q_d, State& x, const JointVec& tau, const Disturbance& w, double dt) const {
    if constexpr (!FrictionT::stiff) {
      d.rk4.step([&](const State& s, State& ds) { rhs(d, q_d, s, tau, w, ds); }, x, dt);
    } else {
      rhs(d, q_d, x, tau, w, d.rk4.k1);  // also M⁻¹(q_k) for the sub-step count
      const int m = bristle_substeps(d, dt);
      const double h = dt / m;
      for (int j = 0; j < m; ++j) {
        if (j > 0) rhs(d, q_d, x, tau, w, d.rk4.k1);
        split_step(d, q_d, x, tau, w, h);
      }
    }
  }

  // The sub-steps a step of dt takes (1 unless the friction is stiff), at M⁻¹ of the last rhs.
  // Throws ArgumentError naming dt above kMaxSubsteps; 1 for a non-finite state (the caller's
  // finiteness check then stops the run).
  int bristle_substeps(Data& d, double dt) const {
    if constexpr (!FrictionT::stiff) {
      return 1;
    } else {
      if constexpr (!closed_form_inverse) {
        d.Minv.setIdentity();
        d.llt.solveInPlace(d.Minv);
      }
      const double rate = friction_.stuck_rate(d.Minv);
      const double reach = rate * dt / kStuckReach;
      if (!(reach <= kMaxSubsteps)) {
        if (std::isnan(reach)) return 1;
        check::fail("dt", check::show(dt),
                    "the stuck LuGre bristles (fastest mode " + check::show(rate) +
                        " 1/s at this pose) need more than " + std::to_string(kMaxSubsteps) +
                        " stable sub-steps: use dt <= " + check::show(kMaxSubsteps * kStuckReach / rate) +
                        " s or softer bristles (sigma0)");
      }
      return std::max(1, static_cast<int>(std::ceil(reach)));
    }
  }

  // |λ|·h a sub-step allows the fastest stuck-bristle mode: RK4's stability region contains the
  // left half-disc of radius 2.61 (2.79 on the real axis, 2.83 on the imaginary one); the margin
  // covers what the bound leaves out (the decay a·h ≤ 1 of slow joints, ∂(a z)/∂v near breakaway).
  static constexpr double kStuckReach = 2.0;
  // At most this many sub-steps per plant step (σ0 ≈ 1e10 at 1 ms on the paper arm).
  static constexpr int kMaxSubsteps = 256;

  // x = M⁻¹ b for the M of the last rhs (or step correction). x must not alias b.
  template <class B, class X>
  void solve_mass(Data& d, const Eigen::MatrixBase<B>& b, Eigen::MatrixBase<X>& x) const {
    if constexpr (closed_form_inverse) {
      x.noalias() = d.Minv * b;
    } else {
      x = b;
      d.llt.solveInPlace(x);
    }
  }
  template <class B, class X>
  void solve_mass(Data& d, const Eigen::MatrixBase<B>& b, Eigen::MatrixBase<X>&& x) const {
    solve_mass(d, b, x);
  }

  // The applied torque: tau clipped to ±torque_limit.
  template <class T>
  void saturate(Eigen::MatrixBase<T>& tau) const {
    tau = tau.cwiseMax(-torque_limit_).cwiseMin(torque_limit_);
  }

  // Kinetic + potential energy plus the friction state's storage: never increases when τ = 0,
  // w = 0 (for LuGre while σ1|v| ≤ 4 g(v)).
  double stored_energy(Data& d, const JointVec& q_d, const State& x) const {
    const int n = nv();
    const auto v = x.template segment<dof>(n, n);
    d.q.noalias() = q_d + x.template segment<dof>(0, n);
    return 0.5 * v.dot(arm_.mass(d.arm, d.q) * v) + arm_.potential_energy(d.arm, d.q) +
           friction_.stored_energy(x.template segment<dof>(2 * n, n));
  }

 private:
  // One step h from x whose ẋ is in d.rk4.k1 (and M⁻¹(q_k) in d): RK4 in which the friction state
  // of each joint that slides fast over the step (friction slides_fast) is taken at every
  // stage, and at the end, from the friction's exact exponential update from s_k over the stage
  // (from v_k to the stage's v). Such a joint's damping torque D ż (LuGre: σ1 ż) changes within a
  // fraction of the step at breakaway, so RK4's four samples of it miss its impulse: the step
  // replaces their quadrature by the exact integral D Δs. Joints that stick or slide slowly keep
  // RK4, which resolves their bristle spring at the sub-step step() chose.
  void split_step(Data& d, const JointVec& q_d, State& x, const JointVec& tau, const Disturbance& w, double dt) const {
    const int n = nv();
    auto& k = d.rk4;
    d.v0 = x.template segment<dof>(n, n);
    d.s0 = x.template segment<dof>(2 * n, n);
    for (int i = 0; i < n; ++i) d.exponential[i] = friction_.slides_fast(i, d.v0[i], d.v0[i] + dt * k.k1[n + i], dt);
    const auto w2 = w.template segment<dof>(2 * n, n);
    // k.stage = x + c·dt·k_prev (all of it), then the fast joints' friction state replaced
    auto stage = [&](double c, const State& k_prev, State& out) {
      k.stage.noalias() = x + (c * dt) * k_prev;
      for (int i = 0; i < n; ++i)
        if (d.exponential[i])
          k.stage[2 * n + i] = friction_.advance_at(i, d.v0[i], k.stage[n + i], w2[i], c * dt, d.s0[i]);
      rhs(d, q_d, k.stage, tau, w, out);
    };
    stage(0.5, k.k1, k.k2);
    stage(0.5, k.k2, k.k3);
    stage(1.0, k.k3, k.k4);
    x += (dt / 6.0) * (k.k1 + 2.0 * k.k2 + 2.0 * k.k3 + k.k4);
    bool corrected = false;
    for (int i = 0; i < n; ++i) {
      d.F[i] = 0.0;
      if (!d.exponential[i]) continue;
      const double z_end = friction_.advance_at(i, d.v0[i], x[n + i], w2[i], dt, d.s0[i]);
      // RK4 integrated the torque D ż of a fast joint from ż at four stages; its exact integral
      // is D Δz. Put the difference back into the velocity (the bristle damping impulse).
      if constexpr (FrictionT::w2_enters_torque) {
        d.F[i] = friction_.damping()[i] * (x[2 * n + i] - z_end);
        corrected = corrected || d.F[i] != 0.0;
      }
      x[2 * n + i] = z_end;
    }
    if (corrected) {
      d.q.noalias() = q_d + x.template segment<dof>(0, n);
      invert_mass(d, arm_.mass(d.arm, d.q));
      if constexpr (closed_form_inverse) {
        x.template segment<dof>(n, n).noalias() += d.Minv * d.F;
      } else {
        d.llt.solveInPlace(d.F);
        x.template segment<dof>(n, n) += d.F;
      }
    }
  }

  void validate() const {
    if (friction_.nv() != arm_.nv())
      check::fail("friction", std::to_string(friction_.nv()) + " joints",
                  "must have as many joints as the arm (" + std::to_string(arm_.nv()) + ")");
    check::size(torque_limit_, arm_.nv(), 1, "torque_limit");
    check::limits(torque_limit_, "torque_limit");
  }

  static JointVec no_limit(int n) { return JointVec::Constant(n, std::numeric_limits<double>::infinity()); }

  void invert_mass(Data& d, const JointMat& M) const {
    if constexpr (closed_form_inverse) {
      d.Minv = M.inverse();  // fixed-size closed form
    } else {
      d.llt.compute(M);  // M⁻¹ b by solve_mass
    }
  }

  ArmT arm_;
  FrictionT friction_;
  JointVec torque_limit_;
};

}  // namespace nlhinf
