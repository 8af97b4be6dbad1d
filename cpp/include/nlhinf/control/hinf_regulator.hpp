// The nonlinear H∞ observer-based output feedback (paper (33)–(34), formulation §7), generalized
// to the weighted problem with integral action (formulation §10): a controller
// (control/controller.hpp) built on a nominal Plant<Arm, Friction>.
//
// The weighted problem in the form (1) of the paper. Per-joint diagonal weights: W_u (control),
// W_e, W_v, W_i (error, velocity, integral; they shape P only), W_n (sensor noise), W_d (torque
// disturbance), W_f (friction disturbance). With integral action the state is x = (e, v, s, σ),
// σ̇ = e; w = (w0, w1, w2[, w3]) of unit size; ũ = W_u u:
//
//   ẋ = f1(x) + f2(x) + g̃1(x) w + g̃2(x) ũ,   g̃1 = g1 · diag(W_n, W_d, W_f[, δ]) (w0, w3 columns 0),
//                                              g̃2 = g2 W_u⁻¹                                   (1)
//   z = h1(x) + k12 ũ,   h1 = [0; W_e e; W_v v; W_i σ],  k12 = [I; 0]                         (28)
//   ỹ = h̃2(x) + k21 w,   ỹ = [W_n⁻¹(y − q_d); δ⁻¹ σ_meas],  h̃2 = [W_n⁻¹ e; δ⁻¹ σ],
//                        k21 = [I 0 0 0; 0 0 0 I]                                             (29)
//
// A3 holds as in the paper (h1ᵀk12 = 0, k12ᵀk12 = I, k21 g̃1ᵀ = 0 because the w0 and w3 columns
// of g̃1 are zero, k21 k21ᵀ = I), so (13)–(14) on the linearization (A1, B̃1 = g̃1(0), B̃2 = g̃2(0),
// C1 = ∂h1, C̃2 = ∂h̃2) give P and Z, and the paper's regulator (33)–(34) reads, with these
// substitutions,
//
//   ξ̇ = f1(ξ) + f2(ξ) + [γ⁻² g̃1 g̃1ᵀ − g̃2 g̃2ᵀ](ξ) P ξ + Z C̃2ᵀ (ỹ − h̃2(ξ))                   (33)
//   ũ = −g̃2(ξ)ᵀ P ξ,   i.e.   u = W_u⁻¹ ũ = −W_u⁻² g2(ξ)ᵀ P ξ,   τ = G(q_d) + u             (34),(27)
//
// Since g̃2 g̃2ᵀ P ξ = −g2 u, the −g̃2g̃2ᵀPξ term is g2 times the control: the observer is driven by
// the torque. What this class adds to (33)–(34), each outside the H∞ argument of the paper:
//
// 1. Exact integrator (δ → 0). The regulator integrates the measured error exactly, σ̇ = y − q_d,
//    and uses this σ in place of its estimate σ̂: the δ⁻¹(σ − σ̂) innovation is then zero and only
//    the y-columns of Z C̃2ᵀ remain, L = Z[:3n, :n] W_n⁻², on y − q_d − ê. ξ = (ê, v̂, ŝ, σ).
// 2. Applied torque. The observer is driven by the torque actually applied,
//      ξ̇_(e,v,s) = f1 + f2 at τ = G(q_d)  +  g2 (τ_a − G(q_d))  +  γ⁻² g̃1 g̃1ᵀ P ξ  +  L (y − q_d − ê),
//    τ_a = sat(τ_c) with τ_c = G(q_d) + u (+ F(v̂, ŝ) with friction compensation) and sat the
//    clip to ±torque_limit. Unsaturated and uncompensated, τ_a − G(q_d) = u and this is (33).
// 3. Friction compensation (optional): τ_c = G(q_d) + u + F(v̂, ŝ), the nominal model's friction
//    torque at the estimate (w2 = 0). No H∞ bound is claimed for it.
// 4. Anti-windup by conditional integration: σ_j stops integrating while the torque is clipped
//    (τ_c,i ≠ τ_a,i) on a joint i that integrating σ_j would drive further past its limit,
//    i.e. (τ_c,i − τ_a,i)·(∂u_i/∂σ_j)·(y_j − q_d,j) > 0 with ∂u/∂σ = −W_u⁻² M⁻¹(q_d + ê) P_vσ
//    (exact: u is linear in σ). It has no parameter to tune, never changes the loop while no
//    joint saturates, and keeps σ constant for as long as the torque sits at a limit that the
//    error pushes against (back-calculation would need a gain and still lets σ move).
//
// With Dahl friction (D = ∂F/∂w2 = 0) and s = Pξ split as (s_e, s_v, s_s[, s_σ]), a = M⁻¹ s_v:
//   γ⁻² g̃1g̃1ᵀ s = [0; γ⁻² M⁻¹ W_d² a; γ⁻² W_f² s_s; 0],   u = −W_u⁻² a.
// With LuGre (D = ∂F/∂w2 = σ1/σ0, B = ∂ż/∂w2 = 1/σ0): w = B s_s − D a and
//   γ⁻² g̃1g̃1ᵀ s = [0; γ⁻² M⁻¹(W_d² a − D W_f² w); γ⁻² B W_f² w; 0].
// The paper's design is W_u = W_n = W_d = W_f = 1, no integrator, no limit, no compensation: then
// every operation is the one of (33)–(34) as before this generalization (the same bits). step() and
// rhs() of such a regulator (uniform W_u and W_d, any W_n, W_f; Dahl; a closed-form M⁻¹) take a
// copy of eval() without its branches, eval_paper_form(), for speed; a test holds the two equal.
//
// ξ advances over the controller period with y held, by one of two integrators (Options::integrator);
// u, τ_c, τ_a and the integration mask are evaluated at every stage. The torque returned by step()
// is τ_a at ξ_k.
// - RK4 (the paper's reproduction): the continuous-time controller discretized per step, at any
//   dt (or only at Options::period when one is given). Stable only while |λ|·dt stays inside RK4's
//   region for the regulator's fast modes (formulation §11: the tuned weighted design's sampled-data
//   loop goes unstable at 1.18 ms of a 1 ms design).
// - Exponential (ETD2RK, Cox & Matthews 2002), built for one period T (formulation §11): split
//   ξ̇ = f(ξ, y) = A_L ξ + b(y) + N(ξ, y), A_L = ∂f/∂ξ at (ξ, y) = (0, q_d) (central differences of
//   eval() at build; exact for the quadratic terms, see linearize()), b = ∂f/∂y (y − q_d), N the rest.
//   With φ1(z) = (e^z − 1)/z, φ2(z) = (e^z − 1 − z)/z² at T A_L (one expm of an augmented matrix):
//     a       = e^{TA} ξ_k + T φ1 (b + N(ξ_k)) = ξ_k + T φ1 f(ξ_k)
//     ξ_{k+1} = a + T φ2 (N(a) − N(ξ_k))       = ξ_k + W1 f(ξ_k) + W2 f(a),
//   W1 = Tφ1 − Tφ2 − (φ1 − I) Tφ1, W2 = Tφ2 (using T A_L φ2 = φ1 − I). Exact for the linear part
//   (the constant input b included) at any T, second order for N; two evaluations of f (RK4: four).
//   While a torque is clipped at ξ_k, A_L is the wrong linear part: the clipped joints' feedback
//   g2 u is gone from f, so N would carry −(its linearization), a stiff term, explicitly (measured on
//   the tuned design: 70× RK4's error in ŝ during the initial saturation). That step takes RK4 stages
//   on the saturated dynamics instead, which lack the control gain's fast mode.
// A stiff friction model in the controller's own model (LuGre with realistic σ0) makes the
// observer stiff too. At rest its bristle spring is linear and in A_L: exact for the exponential
// step, inside the limit RK4 refuses beyond (rk4_limit). While a joint slides fast its decay
// a(v̂)·dt ≫ 1 is not in A_L: both integrators take that joint's ŝ from the friction's exponential
// update, as the plant's step does (FastFriction).
#pragma once

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>
#include <type_traits>

#include <unsupported/Eigen/MatrixFunctions>

#include "nlhinf/control/controller.hpp"
#include "nlhinf/plant.hpp"

namespace nlhinf {

template <class PlantT>
class HinfRegulator {
 public:
  using Nominal = PlantT;
  static constexpr int dof = PlantT::dof;
  static constexpr int nx = PlantT::nx;         // plant states (e, v, s): 3n
  static constexpr int max_nx = times(4, dof);  // with the integrator: 4n
  using JointVec = typename PlantT::JointVec;
  using JointMat = typename PlantT::JointMat;
  using PlantState = typename PlantT::State;
  // The regulator state ξ = (ê, v̂, ŝ) or (ê, v̂, ŝ, σ): 3n or 4n entries, stored inline (no heap)
  // for a fixed joint count.
  using State = Eigen::Matrix<double, Dynamic, 1, Eigen::ColMajor, max_nx, 1>;
  using Gain = Eigen::Matrix<double, Dynamic, Dynamic, Eigen::ColMajor, max_nx, max_nx>;
  using Injection = Eigen::Matrix<double, nx, dof>;  // 3n × n
  using VelocityFriction = Vec<times(2, dof)>;       // the (v, s) blocks of a plant state: 2n

  enum class InitialEstimate { zero, measurement };
  enum class Integrator { rk4, exponential };
  // A step's dt is the regulator's period when |dt − T| ≤ period_rtol·T: a few ulps of the products
  // and sums that make a period (dt·control_every), far below any change of e^{A_L T} that matters
  // (|λ|T · 1e-9 ≈ 2e-9 for the fastest tuned mode).
  static constexpr double period_rtol = 1e-9;

  // What the regulator needs beyond P, Z, γ and q_d: the input-side weights (the output-side
  // ones, W_e, W_v, W_i, only shape P), the actuator limits and the options.
  struct Options {
    JointVec u_weight, noise_weight, torque_weight, friction_weight;  // W_u > 0, W_n > 0, W_d ≥ 0, W_f ≥ 0
    JointVec torque_limit;                                            // > 0, inf: none
    InitialEstimate initial_estimate = InitialEstimate::zero;
    bool friction_compensation = false;
    bool anti_windup = true;
    Integrator integrator = Integrator::rk4;
    // The controller period T [s] the regulator is built for: 0 (RK4 only) accepts any dt per step;
    // > 0 refuses every other dt. The exponential integrator needs it.
    double period = 0.0;
    // The paper's: unit weights, no limit, ξ(0) = 0, no compensation.
    static Options paper(int n) {
      Options o;
      o.u_weight = o.noise_weight = o.torque_weight = o.friction_weight = JointVec::Ones(n);
      o.torque_limit = JointVec::Constant(n, std::numeric_limits<double>::infinity());
      return o;
    }
  };

  struct Data {
    State xi, k1, k2, k3, k4, stage, arg, out;
    VelocityFriction s;  // (Pξ)_(v,s): (Pξ)_e enters nothing
    JointVec tau, tau_c, tau_a, u, du, a, innovation, w, err, excess,
        scratch;  // tau: step()'s result; the rest scratch
    JointMat K;
    // a stiff friction model's fast-sliding joints over a step (FastFriction): their flags, v̂_k,
    // ŝ_k, the rest of ŝ' in w2 units, and scratch
    Eigen::Matrix<bool, dof, 1> fast;
    JointVec v0, s0, b, rate, zero;
    typename PlantT::Data plant;
    typename PlantT::Disturbance no_disturbance;
    explicit Data(const HinfRegulator& r)
        : xi(State::Zero(r.state_size())),
          k1(r.state_size()),
          k2(r.state_size()),
          k3(r.state_size()),
          k4(r.state_size()),
          stage(r.state_size()),
          arg(r.state_size()),
          out(r.state_size()),
          s(2 * r.nv()),
          tau(r.nv()),
          tau_c(r.nv()),
          tau_a(r.nv()),
          u(r.nv()),
          du(r.nv()),
          a(r.nv()),
          innovation(r.nv()),
          w(r.nv()),
          err(r.nv()),
          excess(r.nv()),
          scratch(r.nv()),
          K(r.nv(), r.nv()),
          fast(r.nv()),
          v0(r.nv()),
          s0(r.nv()),
          b(r.nv()),
          rate(r.nv()),
          zero(JointVec::Zero(r.nv())),
          plant(r.nominal_.createData()),
          no_disturbance(PlantT::Disturbance::Zero(r.plant_states())) {}
  };

  // The paper's regulator. nominal: the controller's model; P, Z: 3n×3n symmetric solutions of
  // (13)/(14); gamma > 0; q_d: target (n). Throws ArgumentError naming the argument.
  HinfRegulator(PlantT nominal, const Gain& P, const Gain& Z, double gamma, const JointVec& q_d)
      : HinfRegulator(std::move(nominal), P, Z, gamma, q_d, Options::paper(q_d.size())) {}

  // The general regulator: P, Z of 3n×3n, or 4n×4n with integral action (state order e, v, s, σ).
  // (Gain holds at most 4n×4n for a fixed n: a larger matrix cannot even be converted to it; the
  // Python binding checks the shape first.)
  HinfRegulator(PlantT nominal, const Gain& P, const Gain& Z, double gamma, const JointVec& q_d, const Options& o)
      : nominal_(std::move(nominal)),
        P_(P),
        Z_(Z),
        gamma_(check::positive(gamma, "gamma")),
        inv_gamma2_(1.0 / (gamma * gamma)),
        q_d_(q_d),
        options_(o) {
    const int n = nominal_.nv(), n3 = 3 * n;
    check::size(q_d_, n, 1, "q_d");
    check::finite_entries(q_d_, "q_d");
    if (P_.rows() != n3 && P_.rows() != 4 * n)
      check::fail("P", "<" + std::to_string(P_.rows()) + "x" + std::to_string(P_.cols()) + " matrix>",
                  "must be 3n x 3n, or 4n x 4n with integral action (n = " + std::to_string(n) + ")");
    check::size(P_, P_.rows(), P_.rows(), "P");
    check::size(Z_, P_.rows(), P_.rows(), "Z");
    check::symmetric(P_, "P");
    check::symmetric(Z_, "Z");
    if (!(gamma >= 1e-150 && gamma <= 1e150))
      check::fail("gamma", check::show(gamma), "must be in [1e-150, 1e150] (γ² and γ⁻² must be representable)");
    check::size(o.u_weight, n, 1, "u_weight");
    check::size(o.noise_weight, n, 1, "noise_weight");
    check::size(o.torque_weight, n, 1, "torque_weight");
    check::size(o.friction_weight, n, 1, "friction_weight");
    check::size(o.torque_limit, n, 1, "torque_limit");
    check::positive_entries(o.u_weight, "u_weight");
    check::positive_entries(o.noise_weight, "noise_weight");
    check::nonnegative_entries(o.torque_weight, "torque_weight");
    check::nonnegative_entries(o.friction_weight, "friction_weight");
    check::limits(o.torque_limit, "torque_limit");
    integral_ = P_.rows() == 4 * n;
    u_gain_ = o.u_weight.cwiseAbs2().cwiseInverse();
    worst_v_ = inv_gamma2_ * o.torque_weight.cwiseAbs2();
    worst_s_ = inv_gamma2_ * o.friction_weight.cwiseAbs2();
    check::finite_entries(u_gain_, "u_weight");
    check::finite_entries(worst_v_, "torque_weight");
    check::finite_entries(worst_s_, "friction_weight");
    uniform_ = (worst_v_.array() == worst_v_[0]).all() && (u_gain_.array() == u_gain_[0]).all();
    uniform_gain_ = worst_v_[0] - u_gain_[0];
    limited_ = (options_.torque_limit.array() < std::numeric_limits<double>::infinity()).any();
    paper_form_ = PlantT::closed_form_inverse && !PlantT::Friction::w2_enters_torque && uniform_ && !limited_ &&
                  !integral_ && !options_.friction_compensation;
    P_vs_rows_ = P_.block(n, 0, 2 * n, n3);
    L_ = Z_.topLeftCorner(n3, n) * o.noise_weight.cwiseAbs2().cwiseInverse().asDiagonal();  // Z C̃2ᵀ W_n⁻¹, y-columns
    check::finite_entries(L_, "noise_weight");
    if (integral_) {
      P_sigma_ = P_.block(n, n3, 2 * n, n);
      P_vs_ = P_.block(n, n3, n, n);
    } else {
      P_sigma_ = Eigen::Matrix<double, times(2, dof), dof>::Zero(2 * n, n);
      P_vs_ = JointMat::Zero(n, n);
    }
    auto arm_data = nominal_.arm().createData();
    tau_eq_ = nominal_.arm().gravity(arm_data, q_d_);
    if (o.period != 0.0) {
      check::positive(o.period, "period");
    }
    if (o.integrator == Integrator::exponential) {
      if (o.period == 0.0)
        check::fail("period", "0", "the exponential integrator is built for one period: give T > 0 [s]");
      build_exponential();
    } else {
      rk4_dt_limit_ = rk4_limit();
      if (o.period > rk4_dt_limit_) refuse_rk4(o.period, "period");
    }
  }

  int nv() const { return nominal_.nv(); }
  int plant_states() const { return nominal_.state_size(); }
  int state_size() const { return integral_ ? 4 * nv() : 3 * nv(); }
  std::string state_label(int i) const {
    if (i >= 3 * nv()) return "xi_sigma" + std::to_string(i - 3 * nv() + 1);
    return block_label("xi_", {"e", "v", PlantT::Friction::state_name}, nv(), i);
  }
  Data createData() const { return Data(*this); }
  const JointVec& target() const { return q_d_; }
  const JointVec& equilibrium_torque() const { return tau_eq_; }

  // ξ̇ for the measured absolute position y (n), into dxi (state_size() entries); also writes
  // u(ξ) of (34) into *u when given (the same bits as control()).
  template <class X, class DX>
  void rhs(Data& d, const Eigen::MatrixBase<X>& xi, const JointVec& y, Eigen::MatrixBase<DX>& dxi,
           JointVec* u = nullptr) const {
    check::size(xi, state_size(), 1, "xi");
    d.arg = xi;
    eval_any(d, y);
    dxi = d.out;
    if (u != nullptr) *u = d.u;
  }

  // u = −W_u⁻² g2(ξ)ᵀ P ξ = −W_u⁻² M⁻¹(q_d + ê) (Pξ)_v (34): the H∞ law, before friction
  // compensation and the torque limit.
  JointVec control(Data& d, const State& xi) const {
    check_controller_state(xi, state_size(), "xi");
    eval(d, xi, q_d_, d.out);
    return d.u;
  }

  // τ_a(ξ): the absolute torque the regulator applies at ξ (compensated, clipped).
  JointVec torque(Data& d, const State& xi) const {
    check_controller_state(xi, state_size(), "xi");
    eval(d, xi, q_d_, d.out);
    return d.tau_a;
  }

  // τ_k = τ_a(ξ_k), the torque to hold on [t_k, t_k + dt); then ξ advances to t_k + dt with y
  // held: one RK4 step (the stages of Rk4, sim/rk4.hpp) or one exponential step (built for dt).
  // A regulator built for a period refuses any other dt (ArgumentError naming dt).
  const JointVec& step(Data& d, const JointVec& y, double dt) const {
    if (options_.period != 0.0 && !(std::abs(dt - options_.period) <= period_rtol * options_.period)) refuse_period(dt);
    if (options_.integrator == Integrator::exponential) return exponential_step(d, y);
    if (dt > rk4_dt_limit_) refuse_rk4(dt, "dt");
    if constexpr (PlantT::closed_form_inverse && !PlantT::Friction::w2_enters_torque) {
      NoFix none;
      if (paper_form_)
        return rk4_step<Eigen::Map<PlantState>>(
            d, dt, [&](const auto& x, auto& k, auto first) { eval_paper_form<decltype(first)::value>(d, x, y, k); },
            none);
    }
    const auto general = [&](const auto& x, auto& k, auto) { eval(d, x, y, k); };
    auto fix = fast_friction(d, dt);
    if constexpr (nx != Dynamic) {
      // Without the integrator ξ has the plant's fixed size: combine the stages as fixed-size
      // vectors (unrolled), not as the bounded run-time-size State.
      if (!integral_) return rk4_step<Eigen::Map<PlantState>>(d, dt, general, fix);
    }
    return rk4_step<Eigen::Map<State>>(d, dt, general, fix);
  }

  // ξ(0) = 0 (the paper's choice, formulation §7), or ê(0) = y0 − q_d with v̂ = ŝ = σ = 0
  // (InitialEstimate::measurement).
  void reset(Data& d, const JointVec& y0) const {
    d.xi.setZero();
    if (options_.initial_estimate == InitialEstimate::measurement) d.xi.head(nv()) = y0 - q_d_;
  }
  const State& state(const Data& d) const { return d.xi; }
  void set_state(Data& d, const Eigen::Ref<const Eigen::VectorXd>& xi) const {
    check_controller_state(xi, state_size(), "xi0");
    d.xi = xi;
  }

  // A_L = ∂ξ̇/∂ξ at (ξ, y) = (0, q_d): the linear part the exponential step advances exactly
  // (computed for every regulator, by central differences of the step's own evaluation).
  Gain linearization() const { return linearize(); }
  // T φ1(T A_L), W1, W2 of the exponential step (empty for RK4).
  const Gain& exponential_phi1() const { return etd_a_; }
  const Gain& exponential_w1() const { return etd_1_; }
  const Gain& exponential_w2() const { return etd_2_; }
  // RK4: the largest dt its steps accept (inf: any); the exponential integrator: its period only.
  double rk4_dt_limit() const { return rk4_dt_limit_; }

  const PlantT& nominal() const { return nominal_; }
  const Gain& P() const { return P_; }
  const Gain& Z() const { return Z_; }
  double gamma() const { return gamma_; }
  bool integral() const { return integral_; }
  const Options& options() const { return options_; }
  // L = Z[:3n, :n] W_n⁻²: the observer gain on y − q_d − ê.
  const Injection& observer_gain() const { return L_; }

 private:
  // One RK4 step of ξ with y held, on the stages in d seen as V; eval_at(x, k, first) writes ξ̇ at
  // x into k, first (std::true_type) at the stage at ξ_k, whose applied torque step() returns.
  // fix: the stiff friction's fast-sliding joints (FastFriction; NoFix for the others).
  template <class V, class Eval, class Fix>
  const JointVec& rk4_step(Data& d, double dt, const Eval& eval_at, Fix& fix) const {
    const int m = state_size();
    V xi(d.xi.data(), m), k1(d.k1.data(), m);
    eval_at(xi, k1, std::true_type{});
    d.tau = d.tau_a;
    fix.begin(xi, k1);
    return rk4_rest<V>(d, dt, eval_at, fix);
  }

  // No friction state needs the exponential update (a model that is not stiff, or the paper's form).
  struct NoFix {
    template <class V>
    void begin(const V&, const V&) {}
    template <class V>
    void operator()(V&, double) const {}
  };

  // The observer's copy of a stiff friction model (LuGre) is as stiff as the plant's: while a joint
  // slides fast (the friction's slides_fast over the step), ŝ' = v̂ − a(v̂) ŝ + … has a·dt ≫ 1
  // and explicit stages would diverge within milliseconds. As in the plant's step, that joint's ŝ
  // is taken at every stage and at the end from the friction's exact exponential update from ŝ_k
  // (from v̂_k to the stage's v̂), with the rest of ŝ' (injection, worst-case term) held at its value
  // at ξ_k. Joints at rest keep the integrator's stages (the bristle spring at rest is in A_L: exact
  // for the exponential integrator, inside the RK4 limit for RK4), so the linearization, the
  // RK4 limit and every step at rest are unchanged.
  struct FastFriction {
    const HinfRegulator& r;
    Data& d;
    double dt;
    bool any = false;
    template <class V>
    void begin(const V& xi, const V& k1) {
      const int n = r.nv();
      const auto& f = r.nominal_.friction();
      any = false;
      for (int i = 0; i < n; ++i) {
        d.fast[i] = f.slides_fast(i, xi[n + i], xi[n + i] + dt * k1[n + i], dt);
        any = any || d.fast[i];
      }
      if (!any) return;
      d.v0 = xi.template segment<dof>(n, n);
      d.s0 = xi.template segment<dof>(2 * n, n);
      f.evaluate(d.v0, d.s0, d.zero, d.rate, d.scratch);  // the model's own ŝ' at w2 = 0
      for (int i = 0; i < n; ++i) d.b[i] = (k1[2 * n + i] - d.rate[i]) / f.w2_rate()[i];
    }
    template <class V>
    void operator()(V& x, double c) const {
      if (!any) return;
      const int n = r.nv();
      const auto& f = r.nominal_.friction();
      for (int i = 0; i < n; ++i)
        if (d.fast[i]) x[2 * n + i] = f.advance_at(i, d.v0[i], x[n + i], d.b[i], c * dt, d.s0[i]);
    }
  };

  auto fast_friction(Data& d, double dt) const {
    if constexpr (PlantT::Friction::stiff) {
      return FastFriction{*this, d, dt};
    } else {
      return NoFix{};
    }
  }

  // RK4's stages 2-4 and its combination, from ξ_k in d.xi and its ξ̇ in d.k1 (the first stage,
  // already evaluated): the rest of rk4_step, also the exponential step's fallback while clipped.
  template <class V, class Eval, class Fix>
  const JointVec& rk4_rest(Data& d, double dt, const Eval& eval_at, const Fix& fix) const {
    const int m = state_size();
    V xi(d.xi.data(), m), stage(d.stage.data(), m), k1(d.k1.data(), m), k2(d.k2.data(), m), k3(d.k3.data(), m),
        k4(d.k4.data(), m);
    stage.noalias() = xi + (0.5 * dt) * k1;
    fix(stage, 0.5);
    eval_at(stage, k2, std::false_type{});
    stage.noalias() = xi + (0.5 * dt) * k2;
    fix(stage, 0.5);
    eval_at(stage, k3, std::false_type{});
    stage.noalias() = xi + dt * k3;
    fix(stage, 1.0);
    eval_at(stage, k4, std::false_type{});
    xi += (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    fix(xi, 1.0);
    return d.tau;
  }

  [[noreturn]] void refuse_period(double dt) const {
    check::fail("dt", check::show(dt),
                "this regulator is built for the controller period T = " + check::show(options_.period) +
                    " s (|dt - T| <= " + check::show(period_rtol) + " T); build one for dt (period = dt)");
  }

  [[noreturn]] void refuse_rk4(double dt, const char* name) const {
    check::fail(name, check::show(dt),
                "RK4 at this step turns a decaying mode of the regulator into a growing one (its RK4 steps are "
                "stable for dt <= " +
                    check::show(rk4_dt_limit_) +
                    " s); use integrator = \"exponential\" with period = dt, or a shorter dt");
  }

  // The largest dt at which every decaying mode λ of A_L (Re λ < 0) keeps |R(λ dt)| ≤ 1, R(z) =
  // 1 + z + z²/2 + z³/6 + z⁴/24 RK4's amplification: the first crossing along the ray z = t λ/|λ|
  // (RK4's region ends within |z| < 2.9), by a scan of 2900 points refined by 60 bisections.
  // Modes with Re λ ≥ 0 (the conserved friction quantity, an unstable controller mode) have no
  // such limit. inf when no mode limits it.
  double rk4_limit() const {
    const Eigen::MatrixXd A = linearize();
    if (!A.allFinite()) return std::numeric_limits<double>::infinity();
    const Eigen::VectorXcd lambda = Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues();
    const auto grows = [](std::complex<double> z) {
      return std::abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))) > 1.0;
    };
    double limit = std::numeric_limits<double>::infinity();
    for (const auto& l : lambda) {
      const double r = std::abs(l);
      if (!(l.real() < 0.0) || !(r > 0.0)) continue;
      const std::complex<double> dir = l / r;
      double lo = 0.0, hi = 0.0;
      for (int k = 1; k <= 2900 && hi == 0.0; ++k) {
        if (grows(dir * (1e-3 * k)))
          hi = 1e-3 * k;
        else
          lo = 1e-3 * k;
      }
      if (hi == 0.0) continue;
      for (int k = 0; k < 60; ++k) {
        const double mid = 0.5 * (lo + hi);
        (grows(dir * mid) ? hi : lo) = mid;
      }
      limit = std::min(limit, lo / r);
    }
    return limit;
  }

  // One exponential (ETD2RK) step of ξ with y held (see the header comment); ξ̇ by the evaluation
  // RK4 uses. The stages live in d.k1, d.k2, d.stage.
  template <class V, class Eval, class Fix>
  const JointVec& etd_step(Data& d, const Eval& eval_at, Fix& fix) const {
    const int m = state_size();
    V xi(d.xi.data(), m), stage(d.stage.data(), m), k1(d.k1.data(), m), k2(d.k2.data(), m);
    eval_at(xi, k1, std::true_type{});
    d.tau = d.tau_a;
    fix.begin(xi, k1);
    if (limited_ && (d.tau_c.array() != d.tau_a.array()).any()) return rk4_rest<V>(d, options_.period, eval_at, fix);
    stage = xi;
    stage.noalias() += etd_a_ * k1;
    fix(stage, 1.0);
    eval_at(stage, k2, std::false_type{});
    xi.noalias() += etd_1_ * k1;
    xi.noalias() += etd_2_ * k2;
    fix(xi, 1.0);
    return d.tau;
  }

  const JointVec& exponential_step(Data& d, const JointVec& y) const {
    if constexpr (PlantT::closed_form_inverse && !PlantT::Friction::w2_enters_torque) {
      if (paper_form_) {
        NoFix none;
        return etd_step<Eigen::Map<PlantState>>(
            d, [&](const auto& x, auto& k, auto first) { eval_paper_form<decltype(first)::value>(d, x, y, k); }, none);
      }
    }
    const auto general = [&](const auto& x, auto& k, auto) { eval(d, x, y, k); };
    auto fix = fast_friction(d, options_.period);
    if constexpr (nx != Dynamic) {
      if (!integral_) return etd_step<Eigen::Map<PlantState>>(d, general, fix);
    }
    return etd_step<Eigen::Map<State>>(d, general, fix);
  }

  // A_L by central differences of eval_any() at (0, q_d), step 1e-6 per state (ξ is in rad, rad/s,
  // N m). Every term of ξ̇ is linear or a product of two state functions that vanish at 0 (Coriolis
  // v̂², Dahl |v̂|F̂, LuGre |v̂|ẑ, M⁻¹(q_d + ê)(Pξ)): central differences are exact for the quadratic
  // ones up to rounding, and the M(q_d + ê) curvature leaves O(h²) ≈ 1e-12 relative.
  Gain linearize() const {
    const int m = state_size();
    constexpr double h = 1e-6;
    Data d(*this);
    Gain A(m, m);
    for (int j = 0; j < m; ++j) {
      d.arg.setZero();
      d.arg[j] = h;
      eval_any(d, q_d_);
      d.k1 = d.out;
      d.arg[j] = -h;
      eval_any(d, q_d_);
      A.col(j) = (d.k1 - d.out) / (2.0 * h);
    }
    return A;
  }

  // T φ1(T A_L), T φ2(T A_L) from one exponential of [[T A_L, I, 0], [0, 0, I], [0, 0, 0]]
  // (its first block row is [e^{TA}, φ1, φ2]); then the step's W1, W2.
  void build_exponential() {
    const int m = state_size();
    const double T = options_.period;
    const Gain A = linearize();
    check::finite_entries(A, "P, Z");
    Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(3 * m, 3 * m);
    aug.topLeftCorner(m, m) = T * A;
    aug.block(0, m, m, m).setIdentity();
    aug.block(m, 2 * m, m, m).setIdentity();
    const Eigen::MatrixXd e = aug.exp();
    const Eigen::MatrixXd phi1 = e.block(0, m, m, m), phi2 = e.block(0, 2 * m, m, m);
    if (!phi1.allFinite() || !phi2.allFinite())
      check::fail("period", check::show(T), "the regulator's linear part has no finite exponential at this period");
    etd_a_ = T * phi1;
    etd_2_ = T * phi2;
    etd_1_ = etd_a_ - etd_2_ - (phi1 - Eigen::MatrixXd::Identity(m, m)) * etd_a_;
  }

  // d.out = ξ̇ at d.arg, by the evaluation step() uses.
  void eval_any(Data& d, const JointVec& y) const {
    if constexpr (PlantT::closed_form_inverse && !PlantT::Friction::w2_enters_torque) {
      if (paper_form_) {
        const Eigen::Map<PlantState> xp(d.arg.data());
        Eigen::Map<PlantState> dxp(d.out.data());
        return eval_paper_form<true>(d, xp, y, dxp);
      }
    }
    eval(d, d.arg, y, d.out);
  }

  // eval() for paper_form_, on fixed-size vectors and without its branches: the same operations
  // in the same order (so the same bits as eval() and control()). It exists for speed: the
  // closed-loop step of the paper's regulator stays as fast as before the generalization
  // (bench/RESULTS.md). With Torque, also u in d.u and τ_a = G(q_d) + u in d.tau_a.
  template <bool Torque>
  void eval_paper_form(Data& d, const Eigen::Map<PlantState>& xp, const JointVec& y,
                       Eigen::Map<PlantState>& dxp) const {
    const int n = nv();
    nominal_.rhs(d.plant, q_d_, xp, tau_eq_, d.no_disturbance, dxp);  // f1 + f2 at τ = G(q_d)
    const auto& Minv = d.plant.Minv;
    // Fixed sizes here: locals, which the compiler keeps in registers (d's members it must store).
    VelocityFriction s;
    s.noalias() = P_vs_rows_ * xp;
    JointVec a;
    a.noalias() = Minv * s.template segment<dof>(0, n);  // M⁻¹ s_v
    if constexpr (Torque) {
      d.u = -u_gain_.cwiseProduct(a);  // (34)
      d.tau_c = tau_eq_ + d.u;
      d.tau_a = d.tau_c;
    }
    dxp.template segment<dof>(n, n).noalias() += uniform_gain_ * (Minv * a);  // [γ⁻²W_d² − W_u⁻²] M⁻¹M⁻¹ s_v
    dxp.template segment<dof>(2 * n, n) += worst_s_.cwiseProduct(s.template segment<dof>(n, n));
    const JointVec innovation = y - q_d_ - xp.template segment<dof>(0, n);  // y − q_d − h2(ξ)
    dxp.noalias() += L_ * innovation;                                       // Z C̃2ᵀ (ỹ − h̃2(ξ)), y-columns
  }

  // ξ̇ at ξ into dxi (a State or a map of the stages); leaves the law u in d.u and the applied
  // torque τ_a in d.tau_a.
  template <class X, class DX>
  void eval(Data& d, const X& xi, const JointVec& y, DX& dxi) const {
    const int n = nv(), n3 = 3 * n;
    const Eigen::Map<const PlantState> xp(xi.data(), n3);
    Eigen::Map<PlantState> dxp(dxi.data(), n3);
    nominal_.rhs(d.plant, q_d_, xp, tau_eq_, d.no_disturbance, dxp);  // f1 + f2 at τ = G(q_d); M⁻¹(q_d + ê), F(v̂, ŝ)
    const auto& Minv = d.plant.Minv;  // (fixed small sizes; run-time sizes solve with M's factor instead)
    // dv += M⁻¹ b
    auto add_minv = [&](auto& dv_, const JointVec& b) {
      if constexpr (PlantT::closed_form_inverse) {
        dv_.noalias() += Minv * b;
      } else {
        nominal_.solve_mass(d.plant, b, d.scratch);
        dv_ += d.scratch;
      }
    };
    d.s.noalias() = P_vs_rows_ * xp;
    if (integral_) d.s.noalias() += P_sigma_ * Eigen::Map<const JointVec>(xi.data() + n3, n);
    nominal_.solve_mass(d.plant, d.s.template segment<dof>(0, n), d.a);
    d.u = -u_gain_.cwiseProduct(d.a);  // (34): u = −W_u⁻² M⁻¹ (Pξ)_v
    // The commanded and the applied torque; du = τ_a − G(q_d) − u (zero unless compensating or clipping).
    d.tau_c = tau_eq_ + d.u;
    if (options_.friction_compensation) d.tau_c += d.plant.F;
    bool clipped = false;
    if (limited_) {
      d.tau_a = d.tau_c.cwiseMax(-options_.torque_limit).cwiseMin(options_.torque_limit);
      d.excess = d.tau_c - d.tau_a;
      clipped = (d.excess.array() != 0.0).any();
    } else {  // no limit (the paper's regulator): nothing to clip
      d.tau_a = d.tau_c;
      if (options_.friction_compensation) d.excess.setZero();
    }
    auto dv = dxp.template segment<dof>(n, n);
    auto ds = dxp.template segment<dof>(2 * n, n);
    if constexpr (!PlantT::Friction::w2_enters_torque) {
      if (uniform_) {
        if constexpr (PlantT::closed_form_inverse) {
          dv.noalias() += uniform_gain_ * (Minv * d.a);  // [γ⁻²W_d² − W_u⁻²] M⁻¹M⁻¹ s_v
        } else {
          nominal_.solve_mass(d.plant, d.a, d.scratch);
          dv += uniform_gain_ * d.scratch;
        }
      } else {
        d.w = (worst_v_ - u_gain_).cwiseProduct(d.a);
        add_minv(dv, d.w);
      }
      ds += worst_s_.cwiseProduct(d.s.template segment<dof>(n, n));
    } else {
      const auto& D = nominal_.friction().w2_torque();
      const auto& B = nominal_.friction().w2_rate();
      d.w = B.cwiseProduct(d.s.template segment<dof>(n, n)) - D.cwiseProduct(d.a);
      d.innovation = (worst_v_ - u_gain_).cwiseProduct(d.a) - worst_s_.cwiseProduct(D.cwiseProduct(d.w));  // scratch
      add_minv(dv, d.innovation);
      ds += worst_s_.cwiseProduct(B.cwiseProduct(d.w));
    }
    if (options_.friction_compensation || clipped) {
      d.du = -d.excess;
      if (options_.friction_compensation) d.du += d.plant.F;
      add_minv(dv, d.du);  // g2 (τ_a − G(q_d) − u): the observer sees the applied torque
    }
    d.innovation = y - q_d_ - xp.template segment<dof>(0, n);  // y − q_d − h2(ξ)
    dxp.noalias() += L_ * d.innovation;                        // Z C̃2ᵀ (ỹ − h̃2(ξ)), y-columns
    if (integral_) {
      auto dsigma = dxi.template segment<dof>(n3, n);
      d.err = y - q_d_;
      dsigma = d.err;
      if (clipped && options_.anti_windup) {
        if constexpr (PlantT::closed_form_inverse) {
          d.K.noalias() = Minv * P_vs_;  // −∂u/∂σ up to the positive factor W_u⁻² per row
        } else {
          d.K = P_vs_;
          d.plant.llt.solveInPlace(d.K);
        }
        for (int j = 0; j < n; ++j) {
          bool freeze = false;
          for (int i = 0; i < n && !freeze; ++i)
            freeze = d.excess[i] != 0.0 && d.excess[i] * (-u_gain_[i] * d.K(i, j)) * d.err[j] > 0.0;
          if (freeze) dsigma[j] = 0.0;
        }
      }
    }
  }

  PlantT nominal_;
  Gain P_, Z_;
  double gamma_, inv_gamma2_;
  JointVec q_d_, tau_eq_;
  Options options_;
  bool integral_ = false, uniform_ = true, limited_ = false;  // limited_: some |τ_i| has a finite limit
  // (33)–(34) with scalar weights: no integrator, no limit, no compensation, a closed-form M⁻¹, w2
  // outside the torque (Dahl): step() takes eval_paper_form().
  bool paper_form_ = false;
  double uniform_gain_ = 0.0;            // γ⁻²W_d² − W_u⁻² when uniform_
  JointVec u_gain_, worst_v_, worst_s_;  // W_u⁻², γ⁻²W_d², γ⁻²W_f²
  // Rows (v, s) of P: of the plant-state columns and of the σ columns (zero without the integrator).
  Eigen::Matrix<double, times(2, dof), nx> P_vs_rows_;
  Eigen::Matrix<double, times(2, dof), dof> P_sigma_;
  Injection L_;
  JointMat P_vs_;
  Gain etd_a_, etd_1_, etd_2_;  // the exponential step's T φ1, W1, W2 (empty for RK4)
  double rk4_dt_limit_ = std::numeric_limits<double>::infinity();  // RK4: the largest stable dt (rk4_limit)
};

}  // namespace nlhinf
