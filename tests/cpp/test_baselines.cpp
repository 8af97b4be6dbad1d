// The baseline controllers of issue #10 without Python: PID with anti-windup (control/pid.hpp)
// and the friction observer + PD + gravity (control/friction_observer.hpp). Expected values are
// worked by hand from the headers' equations, or come from an independent fine integration.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "allocation_counter.hpp"
#include "nlhinf/control/adrc.hpp"
#include "nlhinf/nlhinf.hpp"

namespace {

using namespace nlhinf;
using DahlPlant = Plant<TwoLinkArm, DahlFriction<2>>;
using LuGrePlant = Plant<TwoLinkArm, LuGreFriction<2>>;
using PID = Pid<TwoLinkArm>;
using FoDahl = FrictionObserverPd<DahlPlant>;
using FoLuGre = FrictionObserverPd<LuGrePlant>;
const Vec2 kTarget(0.1, 0.3);
const double kInf = std::numeric_limits<double>::infinity();

Vec2 gravity_by_hand(const Vec2& q) {  // formulation §1
  return {74.48 * std::sin(q[0]) + 6.174 * std::sin(q[0] + q[1]), 6.174 * std::sin(q[0] + q[1])};
}

DahlPlant dahl_plant(double limit = kInf) { return {TwoLinkArm(), paper_friction(), Vec2::Constant(limit)}; }
LuGrePlant stiff_lugre_plant() {
  return {TwoLinkArm(), LuGreFriction<2>(Vec2::Constant(1e5), Vec2::Constant(316.0), Vec2(1.0, 1.2), Vec2(5.0, 1.0),
                                         Vec2(6.0, 1.5), Vec2::Constant(0.01))};
}

PID make_pid(AntiWindup aw, GravityCompensation g = GravityCompensation::measured, Vec2 limit = Vec2::Constant(40.0),
             Vec2 tt = Vec2::Constant(0.1)) {
  return PID(TwoLinkArm(), kTarget, Vec2(900.0, 60.0), Vec2(3000.0, 200.0), Vec2(90.0, 6.0), Vec2(0.01, 0.01), limit,
             aw, tt, g);
}

// ------------------------------------------------------------------------------ PID

TEST(Pid, FirstStepHasNoDerivativeKickAndIntegratesTheMeasuredError) {
  const Vec2 y0(0.05, 0.2);
  const PID pid = make_pid(AntiWindup::back_calculation, GravityCompensation::measured, Vec2::Constant(kInf));
  auto d = pid.createData();
  pid.reset(d, y0);
  const Vec2 tau = pid.step(d, y0, 1e-3);
  const Vec2 e = kTarget - y0;
  const Vec2 want = gravity_by_hand(y0) + Vec2(900.0 * e[0], 60.0 * e[1]);  // v̂(0) = 0 whatever Kd
  EXPECT_NEAR(tau[0], want[0], 1e-13);
  EXPECT_NEAR(tau[1], want[1], 1e-13);
  EXPECT_NEAR(pid.state(d)[2], 1e-3 * 3000.0 * e[0], 1e-15);  // I = h Ki e (no saturation)
  EXPECT_NEAR(pid.state(d)[3], 1e-3 * 200.0 * e[1], 1e-15);
  EXPECT_EQ(pid.state(d)[0], y0[0]);  // y held at y_f: the lag does not move
  EXPECT_EQ(pid.equilibrium_torque(), gravity_by_hand(kTarget));
}

TEST(Pid, GravityModesAndTheFilteredBackwardDifference) {
  // After one step with y0, a second measurement y1: v̂ = (y1 − y_f)(1 − e^{−h/Tf})/h with y_f = y0.
  const Vec2 y0(0.05, 0.2), y1(0.052, 0.199);
  const double h = 2e-3, tf = 0.01, a = std::exp(-h / tf);
  for (auto g : {GravityCompensation::measured, GravityCompensation::target, GravityCompensation::none}) {
    const PID pid = make_pid(AntiWindup::none, g, Vec2::Constant(kInf));
    auto d = pid.createData();
    pid.reset(d, y0);
    pid.step(d, y0, h);
    const Vec2 I = pid.state(d).tail<2>();
    const Vec2 tau = pid.step(d, y1, h);
    const Vec2 grav = g == GravityCompensation::measured ? gravity_by_hand(y1)
                      : g == GravityCompensation::target ? gravity_by_hand(kTarget)
                                                         : Vec2::Zero().eval();
    for (int i = 0; i < 2; ++i) {
      const double v_hat = (y1[i] - y0[i]) * (1.0 - a) / h;
      const double kp = i == 0 ? 900.0 : 60.0, kd = i == 0 ? 90.0 : 6.0;
      EXPECT_NEAR(tau[i], grav[i] + kp * (kTarget[i] - y1[i]) + I[i] - kd * v_hat, 1e-11) << i;
    }
  }
}

TEST(Pid, BackCalculationAndConditionalIntegrationAtTheLimit) {
  // y = 0: joint 1 asks τ_u = 900·0.1 = 90 > 40 (G(0) = 0), joint 2 τ_u = 18 (unsaturated).
  const Vec2 y(0.0, 0.0);
  const double h = 1e-3;
  {
    const PID pid = make_pid(AntiWindup::back_calculation);
    auto d = pid.createData();
    pid.reset(d, y);
    const Vec2 tau = pid.step(d, y, h);
    EXPECT_EQ(tau[0], 40.0);
    EXPECT_NEAR(tau[1], 18.0, 1e-13);
    EXPECT_NEAR(pid.state(d)[2], h * 3000.0 * 0.1 + (1.0 - std::exp(-h / 0.1)) * (40.0 - 90.0), 1e-14);
    EXPECT_NEAR(pid.state(d)[3], h * 200.0 * 0.3, 1e-15);
  }
  {
    const PID pid = make_pid(AntiWindup::conditional);
    auto d = pid.createData();
    pid.reset(d, y);
    pid.step(d, y, h);
    EXPECT_EQ(pid.state(d)[2], 0.0);  // saturated high and e > 0: integrating would push further
    EXPECT_NEAR(pid.state(d)[3], h * 200.0 * 0.3, 1e-15);
    // past the target (e < 0) while still saturated high, it integrates (out of the limit)
    Vec<4> s;
    s << 0.2, 0.0, 200.0, 0.0;
    pid.set_state(d, s);
    const Vec2 past(0.15, 0.0);
    const Vec2 tau = pid.step(d, past, h);
    EXPECT_EQ(tau[0], 40.0);
    EXPECT_NEAR(pid.state(d)[2], 200.0 + h * 3000.0 * (0.1 - 0.15), 1e-12);
  }
  {  // Tt = +inf: back-calculation off, the same bits as no anti-windup
    const PID a = make_pid(AntiWindup::back_calculation, GravityCompensation::measured, Vec2::Constant(40.0),
                           Vec2::Constant(kInf));
    const PID b = make_pid(AntiWindup::none);
    auto da = a.createData(), db = b.createData();
    a.reset(da, y);
    b.reset(db, y);
    for (int k = 0; k < 5; ++k) EXPECT_EQ(a.step(da, Vec2(0.01 * k, 0.0), h), b.step(db, Vec2(0.01 * k, 0.0), h));
    EXPECT_EQ(a.state(da), b.state(db));
  }
}

TEST(Pid, ClipsAtTheLowerLimitToo) {
  // y1 = 0.2 past q_d1 = 0.1: τ_u1 = G1(y) + 900·(−0.1) ≈ 17.8 − 90 < −40, so τ1 = −40.
  const PID pid = make_pid(AntiWindup::none);
  auto d = pid.createData();
  const Vec2 y(0.2, 0.3);
  pid.reset(d, y);
  const Vec2 tau = pid.step(d, y, 1e-3);
  ASSERT_LT(gravity_by_hand(y)[0] - 90.0, -40.0);
  EXPECT_EQ(tau[0], -40.0);
  EXPECT_NEAR(tau[1], gravity_by_hand(y)[1], 1e-13);  // e2 = 0, no derivative kick
}

TEST(Pid, IntegratorStaysBoundedWhileSaturatedInClosedLoop) {
  // q_d1 = 0.5 needs G1 ≈ 40 N m; with 5 N m the joint never gets there and τ1 sits at +5.
  const Vec2 limit(5.0, 40.0), q_d(0.5, 0.3);
  const DahlPlant plant(TwoLinkArm(), paper_friction(), limit);
  const double ki = 400.0, kp = 200.0, kd = 20.0, tt = 0.1, h = 1e-3;
  std::vector<double> finals;
  for (auto aw : {AntiWindup::back_calculation, AntiWindup::conditional, AntiWindup::none}) {
    const PID pid(TwoLinkArm(), q_d, Vec2(kp, 60.0), Vec2(ki, 200.0), Vec2(kd, 6.0), Vec2::Constant(0.01), limit, aw,
                  Vec2::Constant(tt), GravityCompensation::measured);
    SimulationOptions opt;
    opt.steps = 10000;
    Trajectory<DahlPlant> tr;
    tr.resize(opt.steps, 2, pid.state_size());
    auto pd = plant.createData();
    auto cd = pid.createData();
    const Vec<6> x0 = (Vec<6>() << -q_d, Vec<4>::Zero()).finished();
    pid.reset(cd, q_d + x0.head<2>());
    simulate_into(plant, pd, pid, cd, x0, opt, DisturbanceSignal{}, tr);
    double max_e = 0.0, max_I = 0.0;
    for (Eigen::Index k = 200; k <= opt.steps; ++k) {
      EXPECT_EQ(tr.tau(k, 0), 5.0);
      max_e = std::max(max_e, -tr.x(k, 0));
      max_I = std::max(max_I, std::abs(tr.c(k, 2)));
    }
    if (aw == AntiWindup::back_calculation) {  // |I| ≤ L + max|G1| + Kp|e| + Kd|v̂| + h Ki |e| / β
      const double beta = 1.0 - std::exp(-h / tt);
      EXPECT_LT(max_I, 5.0 + 74.48 + 6.174 + kp * max_e + kd * 1.0 + h * ki * max_e / beta);
    }
    finals.push_back(std::abs(tr.c(opt.steps, 2)));
  }
  EXPECT_GT(finals[2], ki * 0.3 * 9.8);  // without anti-windup: ≥ Ki ∫ e dt
  EXPECT_LT(finals[0], finals[2] / 3.0);
  EXPECT_LT(finals[1], finals[2] / 3.0);
}

TEST(Pid, NamesTheArgumentOfABadValue) {
  auto name_of = [](auto make) -> std::string {
    try {
      make();
    } catch (const ArgumentError& e) {
      return e.name();
    }
    return "";
  };
  const Vec2 one = Vec2::Ones(), lim = Vec2::Constant(40.0);
  const auto aw = AntiWindup::back_calculation;
  const auto g = GravityCompensation::measured;
  EXPECT_EQ(name_of([&] { PID(TwoLinkArm(), kTarget, -one, one, one, one, lim, aw, one, g); }), "kp");
  EXPECT_EQ(name_of([&] { PID(TwoLinkArm(), kTarget, one, Vec2(1.0, -1.0), one, one, lim, aw, one, g); }), "ki");
  EXPECT_EQ(name_of([&] { PID(TwoLinkArm(), kTarget, one, one, Vec2(kInf, 1.0), one, lim, aw, one, g); }), "kd");
  EXPECT_EQ(name_of([&] { PID(TwoLinkArm(), kTarget, one, one, one, Vec2(0.0, 1.0), lim, aw, one, g); }), "tf");
  EXPECT_EQ(name_of([&] { PID(TwoLinkArm(), kTarget, one, one, one, one, -lim, aw, one, g); }), "torque_limit");
  EXPECT_EQ(name_of([&] { PID(TwoLinkArm(), kTarget, one, one, one, one, lim, aw, Vec2(0.0, 1.0), g); }), "tt");
  EXPECT_EQ(name_of([&] { PID(TwoLinkArm(), Vec2(NAN, 0.0), one, one, one, one, lim, aw, one, g); }), "q_d");
}

// ------------------------------------------------------------------------------ friction observer

// ŝ after h of ŝ' = rate(v, ŝ) + b by 20000 RK4 substeps (a fine reference for the exact update).
template <class F>
double fine_advance(const F& f, int i, double v, double b, double h, double s0) {
  const int substeps = 20000;
  const double dh = h / substeps;
  auto rate = [&](double s) {
    Vec2 vv = Vec2::Constant(v), ss = Vec2::Constant(s), bb = Vec2::Constant(b), sd, F_;
    f.evaluate(vv, ss, bb, sd, F_);
    return sd[i];
  };
  double s = s0;
  for (int k = 0; k < substeps; ++k) {
    const double k1 = rate(s), k2 = rate(s + 0.5 * dh * k1), k3 = rate(s + 0.5 * dh * k2), k4 = rate(s + dh * k3);
    s += dh / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return s;
}

TEST(FrictionObserver, FirstStepFeedsTheModelsFrictionForward) {
  // v̂(0) = 0 and ŝ(0) = 0: F̂ = 0 (Dahl: fv·0 + 0) and τ = G(y) + Kp(q_d − y); then
  // ŝ' = b = −Ko (y − q_d) integrates exactly (decay 0 at v̂ = 0): ŝ = h b.
  const FoDahl fo(dahl_plant(), kTarget, Vec2(400.0, 40.0), Vec2(40.0, 4.0), Vec2::Constant(0.005), Vec2(3.0, 2.0),
                  Vec2::Constant(kInf));
  auto d = fo.createData();
  const Vec2 y(0.05, 0.25);
  fo.reset(d, y);
  const Vec2 tau = fo.step(d, y, 1e-3);
  const Vec2 G = gravity_by_hand(y);
  EXPECT_NEAR(tau[0], G[0] + 400.0 * 0.05, 1e-13);
  EXPECT_NEAR(tau[1], G[1] + 40.0 * 0.05, 1e-13);
  EXPECT_NEAR(fo.state(d)[2], 1e-3 * (-3.0 * -0.05), 1e-17);
  EXPECT_NEAR(fo.state(d)[3], 1e-3 * (-2.0 * -0.05), 1e-17);
}

TEST(FrictionObserver, DahlUpdateIsTheExactSolutionWithTheVelocityHeld) {
  const DahlPlant p = dahl_plant();
  const double tf = 0.01, h = 2e-3;
  const FoDahl fo(p, kTarget, Vec2::Zero(), Vec2::Zero(), Vec2::Constant(tf), Vec2(4.0, 4.0), Vec2::Constant(kInf));
  auto d = fo.createData();
  Vec<4> s;
  s << 0.0, 0.3, 0.5, -0.3;  // y_f, ŝ
  fo.set_state(d, s);
  const Vec2 y(0.01, 0.29);
  fo.step(d, y, h);
  for (int i = 0; i < 2; ++i) {
    const double v_hat = (y[i] - s[i]) * (1.0 - std::exp(-h / tf)) / h;
    const double b = -4.0 * (y[i] - kTarget[i]);
    EXPECT_NEAR(fo.state(d)[2 + i], fine_advance(p.friction(), i, v_hat, b, h, s[2 + i]), 1e-13) << i;
  }
}

TEST(FrictionObserver, EstimateReadsTheVelocityFromTheFilterAndTheFrictionFromItsState) {
  // estimate(): v̂ = (y − y_f)(1 − e^{−h/T_f})/h from the filter block, F̂ = fv v̂ + ŝ (Dahl) from
  // the friction block of the given state (y_f ≠ ŝ, so a wrong block shows).
  const DahlPlant p = dahl_plant();
  const double tf = 0.01, h = 2e-3;
  const FoDahl fo(p, kTarget, Vec2(400.0, 40.0), Vec2(40.0, 4.0), Vec2::Constant(tf), Vec2(4.0, 4.0),
                  Vec2::Constant(kInf));
  auto d = fo.createData();
  Vec<4> s;
  s << 0.0, 0.3, 0.5, -0.3;  // y_f, ŝ
  const Vec2 y(0.01, 0.29);
  Vec2 v_hat, F_hat;
  fo.estimate(d, s, y, h, v_hat, F_hat);
  const Vec2 fv(1.0, 1.2);
  for (int i = 0; i < 2; ++i) {
    const double v = (y[i] - s[i]) * (1.0 - std::exp(-h / tf)) / h;
    EXPECT_NEAR(v_hat[i], v, 1e-13) << i;
    EXPECT_NEAR(F_hat[i], fv[i] * v + s[2 + i], 1e-13) << i;
  }
}

TEST(FrictionObserver, StiffLuGreObserverStaysStableAndReachesItsSlidingValue) {
  // σ0 = 1e5 and v̂ = 1 rad/s: a·h = σ0 |v̂| h / g ≈ 20 at h = 1 ms, far past RK4's limit. The
  // exact update lands on the sliding value ẑ = v̂/a (+ b/a) to e^{−20}.
  const LuGrePlant p = stiff_lugre_plant();
  const double tf = 0.01, h = 1e-3;
  const FoLuGre fo(p, kTarget, Vec2::Zero(), Vec2::Zero(), Vec2::Constant(tf), Vec2::Zero(), Vec2::Constant(kInf));
  auto d = fo.createData();
  const double dy = 1.0 * h / (1.0 - std::exp(-h / tf));  // gives v̂ = 1 exactly
  Vec<4> s;
  s << 0.0, 0.0, -5e-5, 1e-5;
  fo.set_state(d, s);
  fo.step(d, Vec2(dy, dy), h);
  for (int i = 0; i < 2; ++i) {
    const double a = p.friction().decay_at(i, 1.0);
    ASSERT_GT(a * h, 10.0);
    EXPECT_NEAR(fo.state(d)[2 + i], 1.0 / a, 1e-8 / a) << i;
    EXPECT_NEAR(fo.state(d)[2 + i], fine_advance(p.friction(), i, 1.0, 0.0, h, s[2 + i]), 1e-12 / a) << i;
  }
}

TEST(FrictionObserver, NamesTheArgumentOfABadValue) {
  const Vec2 one = Vec2::Ones();
  auto name_of = [](auto make) -> std::string {
    try {
      make();
    } catch (const ArgumentError& e) {
      return e.name();
    }
    return "";
  };
  EXPECT_EQ(name_of([&] { FoDahl(dahl_plant(), kTarget, -one, one, one, one, one); }), "kp");
  EXPECT_EQ(name_of([&] { FoDahl(dahl_plant(), kTarget, one, -one, one, one, one); }), "kd");
  EXPECT_EQ(name_of([&] { FoDahl(dahl_plant(), kTarget, one, one, Vec2(1.0, 0.0), one, one); }), "tf");
  EXPECT_EQ(name_of([&] { FoDahl(dahl_plant(), kTarget, one, one, one, Vec2(-1.0, 0.0), one); }), "ko");
  EXPECT_EQ(name_of([&] { FoDahl(dahl_plant(), kTarget, one, one, one, one, Vec2(0.0, 1.0)); }), "torque_limit");
  EXPECT_EQ(name_of([&] { FoLuGre(stiff_lugre_plant(), Vec2(kInf, 0.0), one, one, one, one, one); }), "q_d");
}

// ------------------------------------------------------------------------------ the simulator, the batch, no
// allocation

TEST(Baselines, RunInTheSimulatorAndTheBatchThroughAnyController) {
  const DahlPlant plant = dahl_plant(40.0);
  const auto pid = std::make_shared<const PID>(make_pid(AntiWindup::back_calculation));
  const auto fo = std::make_shared<const FoDahl>(dahl_plant(), kTarget, Vec2(400.0, 40.0), Vec2(40.0, 4.0),
                                                 Vec2::Constant(0.005), Vec2(400.0, 40.0), Vec2::Constant(40.0));
  for (const AnyController<2>& ctrl : {AnyController<2>(pid), AnyController<2>(fo)}) {
    SimulationOptions opt;
    opt.steps = 3000;
    const Vec<6> x0 = (Vec<6>() << -kTarget, Vec<4>::Zero()).finished();
    Trajectory<DahlPlant> single;
    single.resize(opt.steps, 2, ctrl.state_size());
    auto pd = plant.createData();
    auto cd = ctrl.createData();
    ctrl.reset(cd, kTarget + x0.head<2>());
    simulate_into(plant, pd, ctrl, cd, x0, opt, DisturbanceSignal{}, single);
    EXPECT_LT(single.x.row(opt.steps).head<2>().cwiseAbs().maxCoeff(), 0.01);  // within 10 % of the 0.1 rad step
    EXPECT_LE(single.tau.cwiseAbs().maxCoeff(), 40.0);
    std::vector<BatchRun<DahlPlant>> runs(3);
    for (auto& r : runs) {
      r.plant = &plant;
      r.x0 = x0;
    }
    const int nc = ctrl.state_size();
    std::vector<double> xs(3 * (opt.steps + 1) * 6), cs(3 * (opt.steps + 1) * nc);
    const auto status = simulate_batch(runs, ctrl, opt, BatchOutput{xs.data(), cs.data(), nullptr, nullptr}, 2);
    for (int r = 0; r < 3; ++r) {
      EXPECT_FALSE(status[r].diverged);
      for (Eigen::Index k = 0; k <= opt.steps; ++k)
        for (int j = 0; j < 6; ++j) ASSERT_EQ(xs[(r * (opt.steps + 1) + k) * 6 + j], single.x(k, j));
    }
  }
}

TEST(Baselines, StepDoesNotAllocate) {
  const PID pid = make_pid(AntiWindup::back_calculation);
  const PID pid_c = make_pid(AntiWindup::conditional, GravityCompensation::target);
  const FoDahl fo(dahl_plant(), kTarget, Vec2(400.0, 40.0), Vec2(40.0, 4.0), Vec2::Constant(0.005), Vec2(3.0, 2.0),
                  Vec2::Constant(40.0));
  const FoLuGre fl(stiff_lugre_plant(), kTarget, Vec2(400.0, 40.0), Vec2(40.0, 4.0), Vec2::Constant(0.005),
                   Vec2(1e-4, 1e-4), Vec2::Constant(40.0));
  auto d1 = pid.createData();
  auto d2 = pid_c.createData();
  auto d3 = fo.createData();
  auto d4 = fl.createData();
  const test::CountAllocations count;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 200; ++k) {
    const Vec2 y(0.1 * std::sin(0.05 * k), 0.3 * std::cos(0.03 * k));
    pid.step(d1, y, 1e-3);
    pid_c.step(d2, y, 1e-3);
    fo.step(d3, y, 1e-3);
    fl.step(d4, y, 1e-3);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(count.count(), 0);
}

// ------------------------------------------------------------------------------ linear ADRC (control/adrc.hpp)

TEST(Adrc, StepDoesNotAllocateAlsoWhenItDiscretizesForANewPeriod) {
  // the first step of a period computes the ESO's ZOH coefficients into the Data: no allocation
  // there either, nor when the period changes, nor at the torque limit
  const Adrc<TwoLinkArm> adrc(TwoLinkArm(), kTarget, Vec2(150.0, 300.0), Vec2(15.0, 30.0), Vec2(40.0, 5.0));
  auto d = adrc.createData();
  adrc.reset(d, Vec2::Zero());
  const test::CountAllocations count;
  Eigen::internal::set_is_malloc_allowed(false);
  double peak = 0.0;
  for (int k = 0; k < 300; ++k) {
    const Vec2 y(0.1 * std::sin(0.05 * k), 0.3 * std::cos(0.03 * k));
    const Vec2& tau = adrc.step(d, y, k < 150 ? 1e-3 : 5e-4);
    peak = std::max(peak, tau.cwiseAbs().maxCoeff());
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(count.count(), 0);
  EXPECT_LE(peak, 40.0);
  EXPECT_TRUE(adrc.state(d).allFinite());
}

TEST(Adrc, TheDiscreteObserverHasItsTriplePoleAtExpMinusOmegaT) {
  // Φ = e^{Ah} of a companion matrix with (s + ω)³: trace 3e^{−ωh}, determinant e^{−3ωh}
  for (const double x : {1e-4, 0.3, 0.999, 1.001, 2.5, 40.0}) {
    const double w = 200.0, h = x / w;
    const auto c = adrc::discretize(w, h);
    const double tr = c.Phi[0] + c.Phi[4] + c.Phi[8];
    const double det = c.Phi[0] * (c.Phi[4] * c.Phi[8] - c.Phi[5] * c.Phi[7]) -
                       c.Phi[1] * (c.Phi[3] * c.Phi[8] - c.Phi[5] * c.Phi[6]) +
                       c.Phi[2] * (c.Phi[3] * c.Phi[7] - c.Phi[4] * c.Phi[6]);
    EXPECT_NEAR(tr, 3 * std::exp(-x), 1e-12) << x;
    EXPECT_NEAR(det, std::exp(-3 * x), 1e-12) << x;
  }
}

}  // namespace
