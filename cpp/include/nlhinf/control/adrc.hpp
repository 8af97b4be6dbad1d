// Linear active disturbance rejection control (Gao 2003) from the measured position only: a
// controller (control/controller.hpp) and the practical competitor engineers use against friction.
//
// Per joint i the model is q̈_i = f_i + b0_i u_i, with u_i = τ_i − G_i(y) the torque beyond the
// gravity feed-forward, b0_i = 1/M_ii(q_d) of the nominal arm, and f_i the "total disturbance"
// (friction, coupling, model error, w). An extended-state observer (ESO) of order 3 estimates
// z = (q_i, q̇_i, f_i):
//
//   ż1 = z2 + β1 (y − z1),   ż2 = z3 + b0 u + β2 (y − z1),   ż3 = β3 (y − z1)
//   β1 = 3ω_o, β2 = 3ω_o², β3 = ω_o³                         (all three poles at −ω_o)
//
// and the control law is PD on the estimates with the estimated disturbance cancelled:
//
//   u = (kp (q_d − ẑ1) − kd ẑ2 − ẑ3)/b0,   kp = ω_c², kd = 2ω_c   (ideal loop (s + ω_c)²)
//   τ_u = u + G(y),   τ = clip(τ_u, ±torque_limit).
//
// Gravity feed-forward G(y): the nominal arm's gravity at the measured position, as PD + gravity
// (pd_gravity.hpp) and the PID (pid.hpp) use it, so the ESO's f carries only what the model does
// not (friction, coupling, the arm's error, w) and no gravity transient at the start.
//
// Anti-windup: the ESO is driven by the applied, clipped torque, u_applied = τ − G(y), not by the
// u the law asked for; while a joint is saturated ẑ3 keeps tracking the true f (instead of the
// difference between asked and applied torque winding into it), so it stays bounded.
//
// Discretization: the ESO is linear, ż = A z + B a + L y (a = b0 u_applied), and is advanced by its
// exact zero-order-hold solution over the controller period h with a and y held:
//   z⁺ = Φ z + g_a a + g_y y,   Φ = e^{Ah},   [g_a g_y] = ∫₀ʰ e^{Aσ} dσ [e2 L] = [∫₀ʰ e^{Aσ} dσ e2, (I − Φ) e1].
// A has the triple eigenvalue −ω_o (companion form, one Jordan block), so with N = A + ω_o I
// (N³ = 0): e^{Aσ} = e^{−ω_o σ}(I + Nσ + N²σ²/2), and ∫₀ʰ σ^k/k! e^{−ω_o σ} dσ = h^{k+1} ψ_k(ω_o h)
// (adrc::psi: a series of positive terms for ω_o h < 1, else its closed form). Φ has the
// eigenvalue e^{−ω_o h} < 1: the discrete ESO is stable for every ω_o h > 0. The coefficients
// are computed at the first step of a period h (and again only if h changes), into the Data:
// the step allocates nothing.
//
// The state is (ẑ1, ẑ2, ẑ3), 3n entries, blocks z1…, z2…, z3…; reset(y0): ẑ1 = y0, ẑ2 = ẑ3 = 0.
// The equilibrium torque (the recorded u = τ − τ_eq) is G(q_d).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "nlhinf/control/controller.hpp"

namespace nlhinf {

namespace adrc {

// ψ_k(x) = ∫₀¹ s^k/k! e^{−x s} ds for k = 0, 1, 2 and x ≥ 0, so that ∫₀ʰ σ^k/k! e^{−ωσ} dσ =
// h^{k+1} ψ_k(ωh). ψ_k(x) = e^{−x} φ_{k+1}(x) with φ_j(x) = Σ_m x^m/(m + j)! (positive terms).
inline std::array<double, 3> psi(double x) {
  std::array<double, 3> out{};
  const double e = std::exp(-x);
  if (x < 1.0) {  // the closed forms lose digits to cancellation here: sum φ_j (30 terms: < 1e-30 left)
    for (int j = 1; j <= 3; ++j) {
      double term = 1.0;
      for (int k = 2; k <= j; ++k) term /= k;  // 1/j!
      double sum = term;
      for (int m = 1; m < 30; ++m) {
        term *= x / (m + j);
        sum += term;
      }
      out[j - 1] = e * sum;
    }
    return out;
  }
  out[0] = (1.0 - e) / x;
  out[1] = (1.0 - e * (1.0 + x)) / (x * x);
  out[2] = (1.0 - e * (1.0 + x + 0.5 * x * x)) / (x * x * x);
  return out;
}

// The exact ZOH discretization of one joint's ESO over h: Φ (row-major 3×3), g_a, g_y.
struct Discrete {
  std::array<double, 9> Phi{};
  std::array<double, 3> g_a{}, g_y{};
};

inline Discrete discretize(double omega_o, double h) {
  const double w = omega_o;
  const double b1 = 3 * w, b2 = 3 * w * w, b3 = w * w * w;
  // N = A + ωI, A = [[−β1, 1, 0], [−β2, 0, 1], [−β3, 0, 0]]
  const double N[9] = {-b1 + w, 1, 0, -b2, w, 1, -b3, 0, w};
  double N2[9];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      double s = 0;
      for (int k = 0; k < 3; ++k) s += N[3 * r + k] * N[3 * k + c];
      N2[3 * r + c] = s;
    }
  const double x = w * h, e = std::exp(-x);
  const auto p = psi(x);
  // e^{Ah} = e^{−x}(I + N h + N² h²/2);  ∫₀ʰ e^{Aσ}dσ = h ψ0 I + h² ψ1 N + h³ ψ2 N²
  Discrete d;
  double G[9];
  for (int i = 0; i < 9; ++i) {
    const double I = (i % 4 == 0) ? 1.0 : 0.0;
    d.Phi[i] = e * (I + N[i] * h + N2[i] * h * h / 2);
    G[i] = h * p[0] * I + h * h * p[1] * N[i] + h * h * h * p[2] * N2[i];
  }
  for (int r = 0; r < 3; ++r) {
    d.g_a[r] = G[3 * r + 1];  // B = e2 (a = b0 u enters ż2)
    // L = −A e1, so ∫₀ʰ e^{Aσ}dσ L = (I − Φ) e1: exact, and the observer at rest (z = (y, 0, 0),
    // a = 0) stays there to the last bit instead of to the rounding of ω_o³-sized products
    d.g_y[r] = (r == 0 ? 1.0 : 0.0) - d.Phi[3 * r];
  }
  return d;
}

}  // namespace adrc

template <class ArmT>
class Adrc {
 public:
  static constexpr int dof = ArmT::dof;
  using JointVec = Vec<dof>;
  using State = Vec<times(3, dof)>;
  using Coefficients = Eigen::Matrix<double, dof, 15>;  // per joint: Φ (9), g_a (3), g_y (3)

  struct Data {
    State z;  // (ẑ1, ẑ2, ẑ3)
    JointVec tau, g;
    Coefficients coef;
    double h = 0.0;  // the period coef is for (0: none yet)
    typename ArmT::Data arm;
    explicit Data(const Adrc& c)
        : z(State::Zero(3 * c.nv())), tau(c.nv()), g(c.nv()), coef(c.nv(), 15), arm(c.arm_.createData()) {
      z.head(c.nv()) = c.q_d_;
    }
  };

  // q_d target (n); omega_o > 0 observer and omega_c > 0 controller bandwidths [rad/s];
  // torque_limit > 0 (+inf: none) [N m]; each per joint. b0 = 1/M_ii(q_d) of the arm.
  // Throws ArgumentError naming the argument.
  Adrc(ArmT arm, const JointVec& q_d, const JointVec& omega_o, const JointVec& omega_c, const JointVec& torque_limit)
      : arm_(std::move(arm)), q_d_(q_d), omega_o_(omega_o), omega_c_(omega_c), limit_(torque_limit) {
    const int n = arm_.nv();
    for (const auto& [a, name] :
         {std::pair{&q_d_, "q_d"}, {&omega_o_, "omega_o"}, {&omega_c_, "omega_c"}, {&limit_, "torque_limit"}})
      check::size(*a, n, 1, name);
    check::finite_entries(q_d_, "q_d");
    check::positive_entries(omega_o_, "omega_o");
    check::positive_entries(omega_c_, "omega_c");
    check::limits(limit_, "torque_limit");
    auto d = arm_.createData();
    tau_eq_ = arm_.gravity(d, q_d_);
    b0_ = arm_.mass(d, q_d_).diagonal().cwiseInverse();
    check::positive_entries(b0_, "b0 = 1/M_ii(q_d)");
    check::finite_entries(b0_, "b0 = 1/M_ii(q_d)");
  }

  int nv() const { return arm_.nv(); }
  int state_size() const { return 3 * nv(); }
  std::string state_label(int i) const { return block_label("", {"z1_", "z2_", "z3_"}, nv(), i); }
  Data createData() const { return Data(*this); }
  const JointVec& target() const { return q_d_; }
  const JointVec& equilibrium_torque() const { return tau_eq_; }

  // ẑ1 = y0, ẑ2 = ẑ3 = 0.
  void reset(Data& d, const JointVec& y0) const {
    const int n = nv();
    d.z.head(n) = y0;
    d.z.tail(2 * n).setZero();
  }

  const JointVec& step(Data& d, const JointVec& y, double h) const {
    const int n = nv();
    if (h != d.h) {
      for (int i = 0; i < n; ++i) {
        const adrc::Discrete c = adrc::discretize(omega_o_[i], h);
        for (int k = 0; k < 9; ++k) d.coef(i, k) = c.Phi[k];
        for (int k = 0; k < 3; ++k) {
          d.coef(i, 9 + k) = c.g_a[k];
          d.coef(i, 12 + k) = c.g_y[k];
        }
      }
      d.h = h;
    }
    d.g = arm_.gravity(d.arm, y);
    for (int i = 0; i < n; ++i) {
      const double z1 = d.z[i], z2 = d.z[n + i], z3 = d.z[2 * n + i];
      const double wc = omega_c_[i];
      const double u = (wc * wc * (q_d_[i] - z1) - 2 * wc * z2 - z3) / b0_[i];
      const double tau = std::min(std::max(u + d.g[i], -limit_[i]), limit_[i]);
      d.tau[i] = tau;
      const double a = b0_[i] * (tau - d.g[i]);  // the applied torque drives the ESO (anti-windup)
      const double zs[3] = {z1, z2, z3};
      for (int r = 0; r < 3; ++r) {
        double s = d.coef(i, 9 + r) * a + d.coef(i, 12 + r) * y[i];
        for (int c = 0; c < 3; ++c) s += d.coef(i, 3 * r + c) * zs[c];
        d.z[r * n + i] = s;
      }
    }
    return d.tau;
  }

  const State& state(const Data& d) const { return d.z; }
  void set_state(Data& d, const Eigen::Ref<const Eigen::VectorXd>& s) const {
    check_controller_state(s, state_size(), "controller_state");
    d.z = s;
  }

  const ArmT& arm() const { return arm_; }
  const JointVec& omega_o() const { return omega_o_; }
  const JointVec& omega_c() const { return omega_c_; }
  const JointVec& b0() const { return b0_; }
  const JointVec& torque_limit() const { return limit_; }

 private:
  ArmT arm_;
  JointVec q_d_, omega_o_, omega_c_, limit_, tau_eq_, b0_;
};

}  // namespace nlhinf
