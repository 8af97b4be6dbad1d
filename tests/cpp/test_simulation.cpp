// The simulator and the batch, written once against the controller concept: three controllers
// (the H∞ regulator, PD + gravity, and a trivial one defined here) on two friction models through
// the same code path; what is recorded; divergence; bit-identity of the batch; no allocation.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "allocation_counter.hpp"
#include "nlhinf/nlhinf.hpp"
#include "reference_values.hpp"

namespace {

using namespace nlhinf;
using DahlPlant = Plant<TwoLinkArm, DahlFriction<2>>;
using LuGrePlant = Plant<TwoLinkArm, LuGreFriction<2>>;
const Vec2 kTarget(0.1, 0.3);

Mat<6> spd(double diag, double off) {
  Mat<6> A = Mat<6>::Constant(off);
  A.diagonal().setConstant(diag);
  return A;
}

// The trivial controller of the concept, defined in the test: it holds a constant torque and
// counts its steps in its one state entry.
class ConstantTorque {
 public:
  static constexpr int dof = 2;
  using JointVec = Vec2;
  struct Data {
    Vec<1> steps = Vec<1>::Zero();
  };
  ConstantTorque(const Vec2& q_d, const Vec2& tau) : q_d_(q_d), tau_(tau) {}
  Data createData() const { return {}; }
  int nv() const { return 2; }
  int state_size() const { return 1; }
  std::string state_label(int) const { return "count"; }
  const Vec2& target() const { return q_d_; }
  const Vec2& equilibrium_torque() const { return tau_; }
  void reset(Data& d, const Vec2&) const { d.steps.setZero(); }
  const Vec2& step(Data& d, const Vec2&, double) const {
    d.steps[0] += 1.0;
    return tau_;
  }
  const Vec<1>& state(const Data& d) const { return d.steps; }
  void set_state(Data& d, const Eigen::Ref<const Eigen::VectorXd>& s) const { d.steps = s; }

 private:
  Vec2 q_d_, tau_;
};

// A controller that holds a constant torque and keeps the last measurement y as its state.
class EchoMeasurement {
 public:
  static constexpr int dof = 2;
  using JointVec = Vec2;
  struct Data {
    Vec2 y = Vec2::Zero();
  };
  EchoMeasurement(const Vec2& q_d, const Vec2& tau) : q_d_(q_d), tau_(tau) {}
  Data createData() const { return {}; }
  int nv() const { return 2; }
  int state_size() const { return 2; }
  std::string state_label(int i) const { return "y" + std::to_string(i + 1); }
  const Vec2& target() const { return q_d_; }
  const Vec2& equilibrium_torque() const { return tau_; }
  void reset(Data& d, const Vec2&) const { d.y.setZero(); }
  const Vec2& step(Data& d, const Vec2& y, double) const {
    d.y = y;
    return tau_;
  }
  const Vec2& state(const Data& d) const { return d.y; }
  void set_state(Data& d, const Eigen::Ref<const Eigen::VectorXd>& s) const { d.y = s; }

 private:
  Vec2 q_d_, tau_;
};

DahlPlant dahl_plant() { return {TwoLinkArm(), paper_friction()}; }
LuGrePlant lugre_plant() {
  return {TwoLinkArm(),
          LuGreFriction<2>(Vec2::Constant(1e5), Vec2::Constant(316.0), Vec2(1.0, 1.2), Vec2(5.0, 1.0), Vec2(6.0, 1.5),
                           Vec2::Constant(0.01)),
          Vec2(40.0, 40.0)};
}

// The three controllers, erased so that one loop below runs each (as the bindings do).
std::vector<AnyController<2>> three_controllers() {
  auto ad = TwoLinkArm().createData();
  const Vec2 G = TwoLinkArm().gravity(ad, kTarget);
  return {AnyController<2>(std::make_shared<const HinfRegulator<DahlPlant>>(dahl_plant(), spd(3.0, 0.1), spd(2.0, 0.2),
                                                                            50.0, kTarget)),
          AnyController<2>(std::make_shared<const PdGravity<TwoLinkArm>>(
              TwoLinkArm(), kTarget, Vec2(300.0, 60.0), Vec2(40.0, 8.0), Vec2::Constant(0.01), Vec2::Constant(40.0))),
          AnyController<2>(std::make_shared<const ConstantTorque>(kTarget, G))};
}

template <class P, class C>
Trajectory<P> run(const P& plant, const C& ctrl, const SimulationOptions& opt, const DisturbanceSignal& w = {}) {
  Trajectory<P> tr;
  tr.resize(opt.steps, 2, ctrl.state_size());
  auto pd = plant.createData();
  auto cd = ctrl.createData();
  typename P::State x0 = P::State::Zero();
  x0.template head<2>() = -kTarget;  // start at q = 0
  ctrl.reset(cd, Vec2::Zero());
  simulate_into(plant, pd, ctrl, cd, x0, opt, w, tr);
  return tr;
}

// A single run from x = 0, ξ reset at y0 = q_d + w0 as the batch does.
template <class P>
void run_from_zero(const P& plant, const AnyController<2>& ctrl, const SimulationOptions& opt,
                   const DisturbanceSignal& w) {
  Trajectory<P> tr;
  tr.resize(opt.steps, 2, ctrl.state_size());
  auto pd = plant.createData();
  auto cd = ctrl.createData();
  Vec2 y0 = kTarget;
  if (w.data) y0 += Eigen::Map<const Vec2>(w.data);
  ctrl.reset(cd, y0);
  simulate_into(plant, pd, ctrl, cd, P::State::Zero(), opt, w, tr);
}

template <class P>
void expect_batch_equals_single_runs(const P& plant, const AnyController<2>& ctrl) {
  SimulationOptions opt;
  opt.steps = 300;
  opt.control_every = 2;
  std::vector<P> plants;
  for (int i = 0; i < 5; ++i) plants.push_back(plant);
  std::vector<BatchRun<P>> runs(plants.size());
  std::vector<double> w_rows(static_cast<std::size_t>(opt.steps) * 6);
  for (std::size_t k = 0; k < w_rows.size(); ++k) w_rows[k] = 0.01 * std::sin(0.37 * static_cast<double>(k));
  for (std::size_t i = 0; i < runs.size(); ++i) {
    runs[i].plant = &plants[i];
    runs[i].x0 = P::State::Zero();
    runs[i].x0.template head<2>() = -kTarget * (1.0 + 0.1 * static_cast<double>(i));
    if (i % 2 == 1) runs[i].disturbance = DisturbanceSignal{w_rows.data(), opt.steps};
  }
  const std::size_t rows = static_cast<std::size_t>(opt.steps + 1);
  const int nc = ctrl.state_size();
  for (int threads : {1, 2, 4}) {
    std::vector<double> x(runs.size() * rows * 6), c(runs.size() * rows * nc), u(runs.size() * rows * 2),
        tau(runs.size() * rows * 2);
    const auto status = simulate_batch(runs, ctrl, opt, BatchOutput{x.data(), c.data(), u.data(), tau.data()}, threads);
    for (std::size_t i = 0; i < runs.size(); ++i) {
      ASSERT_FALSE(status[i].diverged);
      Trajectory<P> tr;
      tr.resize(opt.steps, 2, nc);
      auto pd = plants[i].createData();
      auto cd = ctrl.createData();
      Vec2 y0 = kTarget + runs[i].x0.template head<2>();
      if (runs[i].disturbance.data) y0 += Eigen::Map<const Vec2>(runs[i].disturbance.data);
      ctrl.reset(cd, y0);
      simulate_into(plants[i], pd, ctrl, cd, runs[i].x0, opt, runs[i].disturbance, tr);
      EXPECT_EQ(0, std::memcmp(tr.x.data(), x.data() + i * rows * 6, sizeof(double) * rows * 6)) << "run " << i;
      EXPECT_EQ(0, std::memcmp(tr.c.data(), c.data() + i * rows * nc, sizeof(double) * rows * nc)) << "run " << i;
      EXPECT_EQ(0, std::memcmp(tr.tau.data(), tau.data() + i * rows * 2, sizeof(double) * rows * 2)) << "run " << i;
      EXPECT_EQ(0, std::memcmp(tr.u.data(), u.data() + i * rows * 2, sizeof(double) * rows * 2)) << "run " << i;
    }
  }
}

TEST(Simulation, ThreeControllersAndTwoFrictionModelsRunThroughTheSameLoopAndBatch) {
  SimulationOptions opt;
  opt.steps = 2000;
  for (const auto& ctrl : three_controllers()) {
    const auto dahl = run(dahl_plant(), ctrl, opt);
    const auto lugre = run(lugre_plant(), ctrl, opt);
    EXPECT_TRUE(dahl.x.allFinite());
    EXPECT_TRUE(lugre.x.allFinite());
    expect_batch_equals_single_runs(dahl_plant(), ctrl);
    expect_batch_equals_single_runs(lugre_plant(), ctrl);
  }
  // the trivial controller was stepped once per control period, and its count is recorded
  // before each step
  const auto trivial = three_controllers()[2];
  opt.steps = 10;
  opt.control_every = 3;
  const auto tr = run(dahl_plant(), trivial, opt);
  for (int k = 0; k <= 10; ++k) EXPECT_EQ(tr.c(k, 0), static_cast<double>(k / 3)) << "row " << k;
}

TEST(Simulation, PdGravityRegulatesBothPlants) {
  SimulationOptions opt;
  opt.steps = 5000;
  const auto pd = three_controllers()[1];
  const auto dahl = run(dahl_plant(), pd, opt);
  EXPECT_LT(dahl.x.row(opt.steps).head<2>().cwiseAbs().maxCoeff(), 0.02);
  // LuGre: stiction leaves a small offset (the PD has no integrator): within FC/Kp per joint
  const auto lugre = run(lugre_plant(), pd, opt);
  EXPECT_LT(std::abs(lugre.x(opt.steps, 0)), 6.0 / 300.0 + 1e-3);
  EXPECT_LT(std::abs(lugre.x(opt.steps, 1)), 1.5 / 60.0 + 1e-3);
}

TEST(Simulation, RecordsTheStateBeforeTheStepUAndTheClippedTorque) {
  // A constant command beyond the plant's limit: τ is recorded after the plant's clipping and u
  // = τ − τ_eq. The state recorded at row k is the count before step k.
  const Vec2 command(100.0, -100.0), tau_eq(1.0, 2.0);
  const ConstantTorque loud(kTarget, command);
  const LuGrePlant plant = lugre_plant();  // limits ±40
  SimulationOptions opt;
  opt.steps = 4;
  Trajectory<LuGrePlant> tr;
  tr.resize(opt.steps, 2, 1);
  auto pd = plant.createData();
  auto cd = loud.createData();
  loud.reset(cd, Vec2::Zero());
  simulate_into(plant, pd, loud, cd, LuGrePlant::State::Zero(), opt, {}, tr);
  for (int k = 0; k <= 4; ++k) {
    EXPECT_EQ(tr.tau.row(k), Vec2(40.0, -40.0).transpose());
    EXPECT_EQ(tr.u.row(k), (Vec2(40.0, -40.0) - command).transpose());  // τ_eq of this controller is its command
    EXPECT_EQ(tr.c(k, 0), static_cast<double>(k));
    EXPECT_DOUBLE_EQ(tr.t[k], 1e-3 * k);
  }
  (void)tau_eq;
}

TEST(Simulation, APerStepDisturbanceRowIsHeldOnItsOwnStep) {
  // Row k of a per-step disturbance acts on [t_k, t_{k+1}): the loop's states equal plant steps
  // taken here by hand with row k (the batch tests compare the loop only with itself).
  const DahlPlant plant = dahl_plant();
  const Vec2 command(5.0, -3.0);
  const ConstantTorque hold(kTarget, command);
  SimulationOptions opt;
  opt.steps = 40;
  std::vector<double> w(static_cast<std::size_t>(opt.steps) * 6, 0.0);
  for (std::int64_t k = 0; k < opt.steps; ++k)
    for (int j = 2; j < 6; ++j)
      w[static_cast<std::size_t>(6 * k + j)] = 0.5 * std::sin(0.9 * static_cast<double>(k) + j);
  const auto tr = run(plant, hold, opt, DisturbanceSignal{w.data(), opt.steps});
  auto pd = plant.createData();
  DahlPlant::State x = DahlPlant::State::Zero();
  x.head<2>() = -kTarget;
  Vec2 tau = command;
  plant.saturate(tau);
  for (std::int64_t k = 0; k < opt.steps; ++k) {
    ASSERT_EQ(tr.x.row(k), x.transpose()) << "row " << k;
    plant.step(pd, kTarget, x, tau, Eigen::Map<const DahlPlant::Disturbance>(w.data() + 6 * k), opt.dt);
  }
  EXPECT_EQ(tr.x.row(opt.steps), x.transpose());
}

TEST(Simulation, ALoopAgreesWithTheOracle) {
  ASSERT_FALSE(reference::loop_cases.empty());
  for (const auto& c : reference::loop_cases) {
    const DahlPlant plant(TwoLinkArm(c.arm[0], c.arm[1], c.arm[2], c.arm[3], c.arm[4], c.arm[5]), paper_friction());
    const HinfRegulator<DahlPlant> reg(
        dahl_plant(), Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(c.P),
        Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>(c.Z), c.gamma, Vec2(c.q_d));
    SimulationOptions opt;
    opt.dt = c.dt;
    opt.steps = c.steps;
    opt.control_every = c.control_every;
    Trajectory<DahlPlant> tr;
    tr.resize(opt.steps, 2, 6);
    auto pd = plant.createData();
    auto cd = reg.createData();
    reg.reset(cd, Vec2::Zero());
    simulate_into(plant, pd, reg, cd, Eigen::Map<const Vec<6>>(c.x0), opt, DisturbanceSignal{c.w, 1}, tr);
    const Vec<6> x_end = tr.x.row(opt.steps).transpose(), xi_end = tr.c.row(opt.steps).transpose();
    const Vec2 tau_end = tr.tau.row(opt.steps).transpose();
    EXPECT_LT((x_end - Vec<6>(c.x_end)).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, Vec<6>(c.x_end).norm())) << c.name;
    EXPECT_LT((xi_end - Vec<6>(c.xi_end)).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, Vec<6>(c.xi_end).norm()))
        << c.name;
    EXPECT_LT((tau_end - Vec2(c.tau_end)).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, Vec2(c.tau_end).norm()))
        << c.name;
  }
}

TEST(Simulation, DivergenceStopsTheRunAndSaysWhereWithTheLastFiniteState) {
  const HinfRegulator<DahlPlant> bad(dahl_plant(), -50.0 * Mat<6>::Identity(), 5.0 * Mat<6>::Identity(), 350.0,
                                     kTarget);
  SimulationOptions opt;
  opt.state_bound = 10.0;
  try {
    run(dahl_plant(), bad, opt);
    FAIL() << "did not diverge";
  } catch (const DivergenceError& e) {
    EXPECT_GT(e.time(), 0.0);
    EXPECT_LT(e.time(), 20.0);
    EXPECT_FALSE(e.component().empty());
    ASSERT_EQ(e.last_state().size(), 12u);
    for (double v : e.last_state()) EXPECT_LE(std::abs(v), 10.0);
    EXPECT_NE(std::string(e.what()).find(e.component()), std::string::npos);
  }
}

TEST(Simulation, TheMeasurementIsTheJointPositionPlusW0) {
  // y = q + w0 = q_d + e + w0 (formulation §1), with w1 and w2 set far from w0 so that a wrong
  // block shows: the controller's state after step k is the y it saw at t_k.
  const DahlPlant plant = dahl_plant();
  auto ad = TwoLinkArm().createData();
  const EchoMeasurement echo(kTarget, TwoLinkArm().gravity(ad, kTarget) + Vec2(1.0, -0.5));
  const double w[6] = {0.01, -0.02, 5.0, 6.0, 0.3, 0.4};  // w0, w1, w2
  SimulationOptions opt;
  opt.steps = 50;
  const Trajectory<DahlPlant> tr = run(plant, echo, opt, DisturbanceSignal{w, 1});
  for (std::int64_t k = 0; k < opt.steps; ++k) {
    const Vec2 q = kTarget + tr.x.row(k).head<2>().transpose();
    const Vec2 y_seen = tr.c.row(k + 1).transpose();
    EXPECT_NEAR((y_seen - q - Vec2(0.01, -0.02)).cwiseAbs().maxCoeff(), 0.0, 1e-15) << "step " << k;
  }
}

TEST(Simulation, TheDivergenceTimeIsThatOfTheFirstStateOutOfBounds) {
  // A constant 300 N m drives the arm out of |x| ≤ 0.5: the plant stepped by hand gives the first
  // sample x_k outside, so the error must say t_k = k·dt and carry x_{k−1} as the last state. (q_d
  // = 0, so that the controller's state, y = e, stays inside the bound while x does.)
  const DahlPlant plant = dahl_plant();
  const Vec2 tau(300.0, 0.0);
  const EchoMeasurement push(Vec2::Zero(), tau);
  SimulationOptions opt;
  opt.steps = 2000;
  opt.state_bound = 0.5;
  auto pd = plant.createData();
  Vec<6> x = Vec<6>::Zero();
  x.head<2>() = -kTarget;  // q = 0, as run() starts
  Vec<6> before = x;
  std::int64_t k = 0;
  while (x.cwiseAbs().maxCoeff() <= opt.state_bound) {
    before = x;
    plant.step(pd, Vec2::Zero(), x, tau, DahlPlant::Disturbance::Zero(), opt.dt);
    ++k;
  }
  ASSERT_GT(k, 5);
  ASSERT_LT(k, opt.steps);
  try {
    run(plant, push, opt);
    FAIL() << "did not diverge";
  } catch (const DivergenceError& e) {
    EXPECT_DOUBLE_EQ(e.time(), static_cast<double>(k) * opt.dt);
    ASSERT_EQ(e.last_state().size(), 8u);
    for (int i = 0; i < 6; ++i) EXPECT_EQ(e.last_state()[i], before[i]) << i;
  }
}

TEST(Simulation, AnInitialStateOutsideTheBoundIsRefusedWhicheverItsComponent) {
  const DahlPlant plant = dahl_plant();
  const ConstantTorque hold(kTarget, Vec2::Zero());
  SimulationOptions opt;
  opt.steps = 10;
  opt.state_bound = 1.0;
  for (int i = 0; i < 6; ++i) {
    Trajectory<DahlPlant> tr;
    tr.resize(opt.steps, 2, 1);
    auto pd = plant.createData();
    auto cd = hold.createData();
    Vec<6> x0 = Vec<6>::Zero();
    x0[i] = 2.0;
    try {
      simulate_into(plant, pd, hold, cd, x0, opt, DisturbanceSignal{}, tr);
      FAIL() << "accepted x0[" << i << "] = 2 beyond state_bound = 1";
    } catch (const ArgumentError& e) {
      EXPECT_EQ(e.name(), "x0") << i;
    }
  }
  Trajectory<DahlPlant> tr;
  tr.resize(opt.steps, 2, 1);
  auto pd = plant.createData();
  auto cd = hold.createData();
  hold.set_state(cd, Vec<1>::Constant(5.0));
  try {
    simulate_into(plant, pd, hold, cd, Vec<6>::Zero(), opt, DisturbanceSignal{}, tr);
    FAIL() << "accepted a controller state beyond state_bound";
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.name(), "controller_state0");
  }
}

TEST(Simulation, ABatchRunStartsFromTheControllerStateItIsGiven) {
  const DahlPlant plant = dahl_plant();
  const auto reg = std::make_shared<const HinfRegulator<DahlPlant>>(plant, spd(3.0, 0.1), spd(2.0, 0.2), 50.0, kTarget);
  const AnyController<2> ctrl(reg);
  SimulationOptions opt;
  opt.steps = 200;
  const double xi0[6] = {0.05, -0.02, 0.3, -0.1, 0.01, 0.02};
  std::vector<BatchRun<DahlPlant>> runs(2);
  for (auto& r : runs) {
    r.plant = &plant;
    r.x0 = Vec<6>::Zero();
  }
  runs[1].controller_state0 = xi0;
  const std::size_t rows = 201;
  std::vector<double> x(2 * rows * 6), c(2 * rows * 6);
  const auto status = simulate_batch(runs, ctrl, opt, BatchOutput{x.data(), c.data(), nullptr, nullptr}, 1);
  ASSERT_FALSE(status[1].diverged);
  Trajectory<DahlPlant> tr;
  tr.resize(opt.steps, 2, 6);
  auto pd = plant.createData();
  auto cd = reg->createData();
  reg->set_state(cd, Eigen::Map<const Vec<6>>(xi0));
  simulate_into(plant, pd, *reg, cd, Vec<6>::Zero(), opt, DisturbanceSignal{}, tr);
  EXPECT_EQ(0, std::memcmp(tr.x.data(), x.data() + rows * 6, sizeof(double) * rows * 6));
  EXPECT_EQ(0, std::memcmp(tr.c.data(), c.data() + rows * 6, sizeof(double) * rows * 6));
  EXPECT_NE(0, std::memcmp(x.data(), x.data() + rows * 6, sizeof(double) * rows * 6)) << "the two starts should differ";
}

TEST(Simulation, ADivergedRunOfTheBatchIsReportedAndTheOthersFinish) {
  const DahlPlant plant = dahl_plant();
  const AnyController<2> reg(
      std::make_shared<const HinfRegulator<DahlPlant>>(plant, spd(3.0, 0.1), spd(2.0, 0.2), 50.0, kTarget));
  SimulationOptions opt;
  opt.steps = 500;
  opt.state_bound = 5.0;
  std::vector<BatchRun<DahlPlant>> runs(3);
  for (auto& r : runs) {
    r.plant = &plant;
    r.x0 = Vec<6>::Zero();
  }
  const double push[6] = {0.0, 0.0, 500.0, 0.0, 0.0, 0.0};  // a torque disturbance of 500 N m on joint 1
  runs[1].disturbance = DisturbanceSignal{push, 1};
  const std::size_t rows = 501;
  std::vector<double> x(3 * rows * 6);
  const auto status = simulate_batch(runs, reg, opt, BatchOutput{x.data(), nullptr, nullptr, nullptr}, 2);
  EXPECT_FALSE(status[0].diverged);
  EXPECT_TRUE(status[1].diverged);
  EXPECT_FALSE(status[2].diverged);
  EXPECT_LT(status[1].rows, 501);
  // rows = the samples t_0 .. t_{k−1} before the divergence at t_k, as the single run reports it
  try {
    run_from_zero(plant, reg, opt, runs[1].disturbance);
    FAIL() << "the single run did not diverge";
  } catch (const DivergenceError& e) {
    EXPECT_EQ(status[1].rows, std::llround(e.time() / opt.dt));
  }
  EXPECT_TRUE(std::isfinite(x[1 * rows * 6 + static_cast<std::size_t>(status[1].rows - 1) * 6]));
  EXPECT_TRUE(std::isnan(x[1 * rows * 6 + static_cast<std::size_t>(status[1].rows) * 6]));
  EXPECT_TRUE(std::isnan(x[1 * rows * 6 + (rows - 1) * 6]));
  EXPECT_TRUE(std::isfinite(x[1 * rows * 6]));
  EXPECT_TRUE(std::isfinite(x[2 * rows * 6 + (rows - 1) * 6]));
}

TEST(Simulation, OptionsAreCheckedBeforeAnythingRuns) {
  SimulationOptions opt;
  opt.steps = std::int64_t{1} << 62;  // would overflow rows · columns
  EXPECT_THROW(opt.validate(), ArgumentError);
  opt.steps = 10;
  opt.dt = 0.0;
  EXPECT_THROW(opt.validate(), ArgumentError);
  opt.dt = 1e-3;
  opt.control_every = 0;
  EXPECT_THROW(opt.validate(), ArgumentError);
  Trajectory<DahlPlant> tr;
  EXPECT_THROW(tr.resize(std::int64_t{1} << 62, 2, 6), ArgumentError);
}

TEST(Simulation, TheLoopAndTheBatchAllocateNothingPerStep) {
  const auto ctrls = three_controllers();
  const DahlPlant plant = dahl_plant();
  SimulationOptions opt;
  opt.steps = 1000;
  for (const auto& ctrl : ctrls) {
    Trajectory<DahlPlant> tr;
    tr.resize(opt.steps, 2, ctrl.state_size());
    auto pd = plant.createData();
    auto cd = ctrl.createData();
    ctrl.reset(cd, Vec2::Zero());
    const test::CountAllocations count;
    Eigen::internal::set_is_malloc_allowed(false);
    simulate_into(plant, pd, ctrl, cd, Vec<6>::Zero(), opt, {}, tr);
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(count.count(), 0);
  }
  // the batch: a fixed number of allocations per worker (and per run's status), not per step
  std::vector<BatchRun<DahlPlant>> runs(4);
  for (auto& r : runs) {
    r.plant = &plant;
    r.x0 = Vec<6>::Zero();
  }
  std::vector<double> x(4 * 1001 * 6);
  long per_1000 = 0, per_4000 = 0;
  for (std::int64_t steps : {1000, 4000}) {
    opt.steps = steps;
    x.assign(4 * static_cast<std::size_t>(steps + 1) * 6, 0.0);
    const test::CountAllocations count;
    simulate_batch(runs, ctrls[0], opt, BatchOutput{x.data(), nullptr, nullptr, nullptr}, 1);
    (steps == 1000 ? per_1000 : per_4000) = count.count();
  }
  EXPECT_EQ(per_1000, per_4000) << "allocations grow with the number of steps";
}

TEST(Simulation, EveryImplementationEffectOnAllocatesNothingPerStep) {
  const auto ctrls = three_controllers();
  const DahlPlant plant = dahl_plant();
  SimulationOptions opt;
  opt.steps = 1000;
  opt.control_every = 2;
  opt.effects.delay = 3;
  opt.effects.counts_per_rev = std::int64_t{1} << 18;
  opt.effects.noise_rms = 1e-4;
  opt.effects.jitter = 0.2;
  opt.effects.seed = 7;
  opt.validate();
  for (const auto& ctrl : ctrls) {
    Trajectory<DahlPlant> tr;
    tr.resize(opt.steps, 2, ctrl.state_size());
    auto pd = plant.createData();
    auto cd = ctrl.createData();
    ctrl.reset(cd, Vec2::Zero());
    const test::CountAllocations count;
    Eigen::internal::set_is_malloc_allowed(false);
    simulate_into(plant, pd, ctrl, cd, Vec<6>::Zero(), opt, {}, tr);
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(count.count(), 0);
  }
}

TEST(Simulation, ADelayOfDSamplesHoldsTheTorqueComputedDTicksEarlier) {
  // Run with delay d, then replay the recorded measurements through a fresh copy of the
  // controller: the applied torque at tick k must be the replayed torque of tick k − d (clipped),
  // and the equilibrium torque before (an independent second pass, exact: same operations).
  const auto ctrls = three_controllers();
  const DahlPlant plant = dahl_plant();
  for (int d : {1, 3}) {
    SimulationOptions opt;
    opt.steps = 600;
    opt.control_every = 2;
    opt.effects.delay = d;
    const auto& ctrl = ctrls[0];
    Trajectory<DahlPlant> tr;
    tr.resize(opt.steps, 2, ctrl.state_size());
    auto pd = plant.createData();
    auto cd = ctrl.createData();
    const Vec2 y0 = ctrl.target();
    ctrl.reset(cd, y0);
    simulate_into(plant, pd, ctrl, cd, Vec<6>::Zero(), opt, {}, tr);
    auto replay = ctrl.createData();
    ctrl.reset(replay, y0);
    std::vector<Vec2> computed;
    const std::int64_t ticks = opt.steps / opt.control_every;
    for (std::int64_t k = 0; k <= ticks; ++k) {
      Vec2 tau = ctrl.step(replay, tr.y.row(k * opt.control_every).transpose(), opt.control_every * opt.dt);
      plant.saturate(tau);
      computed.push_back(tau);
    }
    Vec2 idle = ctrl.equilibrium_torque();
    plant.saturate(idle);
    for (std::int64_t k = 0; k <= ticks; ++k) {
      const Vec2 expected = k >= d ? computed[static_cast<std::size_t>(k - d)] : idle;
      for (int i = 0; i < opt.control_every && k * opt.control_every + i <= opt.steps; ++i)
        EXPECT_EQ((tr.tau.row(k * opt.control_every + i).transpose() - expected).cwiseAbs().maxCoeff(), 0.0)
            << "d = " << d << ", tick " << k;
    }
  }
}

}  // namespace
