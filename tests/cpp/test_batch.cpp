// Tests of nlhinf/batch.hpp: runs equal simulate_into() bit for bit at any thread count, a diverged
// run is reported without stopping the others, and the heap is touched only per worker (never
// per run, never per step).
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <vector>

#include "nlhinf/batch.hpp"
#include "nlhinf/nlhinf.hpp"
#include "harness.hpp"


namespace {

using test::expect;
using test::spd;

using namespace nlhinf;
using Arm = TwoLinkArm;
using PlantT = Plant<Arm>;
using RegulatorT = Regulator<Arm>;

const Vec2 kTarget(0.1, 0.3);

RegulatorT make_regulator() {
  PlantT p;
  p.friction = paper_friction();
  return RegulatorT(p, spd(3.0, 0.1), spd(2.0, 0.2), 350.0, kTarget, 1.45);
}

// Output slabs (runs, steps + 1, cols) for a batch.
struct Slabs {
  std::vector<double> x, xi, u, tau, z;
  Slabs(std::size_t runs, std::int64_t steps) {
    const std::size_t rows = static_cast<std::size_t>(steps + 1);
    x.assign(runs * rows * 6, -1.0);
    xi.assign(x.size(), -1.0);
    u.assign(runs * rows * 2, -1.0);
    tau.assign(u.size(), -1.0);
    z.assign(runs * rows * 4, -1.0);
  }
  BatchOutput out() { return {x.data(), xi.data(), u.data(), tau.data(), z.data()}; }
};

std::vector<BatchRun<Arm>> make_runs(std::size_t count, const std::vector<double>& w_steps, std::int64_t steps) {
  static const double w_const[6] = {0.1, 0.1, 0.1, 0.1, 0.1, 0.1};
  std::vector<BatchRun<Arm>> runs(count);
  for (std::size_t i = 0; i < count; ++i) {
    runs[i].plant.friction = paper_friction();
    const double f = 1.0 + 0.01 * static_cast<double>(i % 7) - 0.03;
    runs[i].plant.arm.m11 *= f;
    runs[i].plant.arm.g2 *= 2.0 - f;
    runs[i].plant.friction.fc *= f;
    runs[i].x0.head<2>() = -kTarget;
    runs[i].x0[2] = 0.02 * static_cast<double>(i);
    if (i % 3 == 1) runs[i].disturbance = DisturbanceSignal{w_const, 1};
    if (i % 3 == 2) runs[i].disturbance = DisturbanceSignal{w_steps.data(), steps};
  }
  return runs;
}

bool same_bits(const double* a, const double* b, std::size_t count) { return std::memcmp(a, b, count * sizeof(double)) == 0; }

void test_runs_equal_single_runs_at_any_thread_count() {
  SimulationOptions opt;
  opt.steps = 1500;
  opt.control_every = 2;
  std::vector<double> w_steps(static_cast<std::size_t>(opt.steps * 6));
  for (std::size_t k = 0; k < w_steps.size(); ++k) w_steps[k] = 0.05 * std::sin(0.01 * static_cast<double>(k));
  const std::size_t count = 7;
  const auto runs = make_runs(count, w_steps, opt.steps);
  RegulatorT reg = make_regulator();
  reg.reset(PlantT::State::Constant(0.01));  // every run starts from the regulator's current state

  std::vector<Slabs> by_threads;
  for (int threads : {1, 2, 3, 8}) {
    by_threads.emplace_back(count, opt.steps);
    const auto status = simulate_batch(runs, reg, opt, by_threads.back().out(), threads);
    bool none = true;
    for (const RunStatus& s : status) none = none && !s.diverged && s.rows == opt.steps + 1;
    expect(none, "no run diverged, all rows filled (threads=" + std::to_string(threads) + ")");
  }
  expect((reg.state().array() == 0.01).all(), "the regulator passed in is not changed");
  const std::size_t rows = static_cast<std::size_t>(opt.steps + 1);
  for (std::size_t i = 0; i < count; ++i) {
    RegulatorT r = reg;
    Trajectory<Arm> tr;
    tr.resize(opt.steps);
    simulate_into(runs[i].plant, r, runs[i].x0, opt, runs[i].disturbance, tr);
    for (const Slabs& s : by_threads) {
      const bool same = same_bits(tr.x.data(), s.x.data() + i * rows * 6, rows * 6) &&
                        same_bits(tr.xi.data(), s.xi.data() + i * rows * 6, rows * 6) &&
                        same_bits(tr.u.data(), s.u.data() + i * rows * 2, rows * 2) &&
                        same_bits(tr.tau.data(), s.tau.data() + i * rows * 2, rows * 2) &&
                        same_bits(tr.z.data(), s.z.data() + i * rows * 4, rows * 4);
      expect(same, "run " + std::to_string(i) + " is bit-identical to simulate_into()");
    }
  }
}

void test_divergence_is_per_run() {
  SimulationOptions opt;
  opt.steps = 2000;
  opt.state_bound = 5.0;
  std::vector<double> none;
  auto runs = make_runs(4, none, opt.steps);
  const double kick[6] = {0, 0, 400.0, 400.0, 0, 0};
  for (auto& r : runs) r.disturbance = DisturbanceSignal{};
  runs[2].disturbance = DisturbanceSignal{kick, 1};
  Slabs s(runs.size(), opt.steps);
  const auto status = simulate_batch(runs, make_regulator(), opt, s.out(), 2);
  expect(!status[0].diverged && !status[1].diverged && !status[3].diverged, "the other runs finish");
  const RunStatus& d = status[2];
  expect(d.diverged && d.rows > 0 && d.rows <= opt.steps && d.time > 0.0 && d.last_state.size() == 12 &&
             d.message.find("diverged") != std::string::npos && !d.component.empty(),
         "the diverged run reports time, component, message, last state: " + d.message);
  const std::size_t rows = static_cast<std::size_t>(opt.steps + 1);
  const double* x2 = s.x.data() + 2 * rows * 6;
  bool finite_then_nan = true;
  for (std::size_t k = 0; k < rows; ++k)
    finite_then_nan = finite_then_nan && (static_cast<std::int64_t>(k) < d.rows ? std::isfinite(x2[6 * k]) : std::isnan(x2[6 * k]));
  expect(finite_then_nan, "samples up to the divergence, NaN after");
  RegulatorT r = make_regulator();
  Trajectory<Arm> tr;
  tr.resize(opt.steps);
  try {
    simulate_into(runs[2].plant, r, runs[2].x0, opt, runs[2].disturbance, tr);
    expect(false, "the single run diverges too");
  } catch (const DivergenceError& err) {
    expect(err.what() == d.message && err.time() == d.time && err.last_state() == d.last_state,
           "the same DivergenceError as the single run");
  }
}

// Heap use of a batch does not grow with the number of runs (none per run or per step).
void test_allocations_do_not_depend_on_runs() {
  SimulationOptions opt;
  opt.steps = 500;
  std::vector<double> w_steps(static_cast<std::size_t>(opt.steps * 6), 0.01);
  const RegulatorT reg = make_regulator();
  for (int threads : {1, 2}) {
    long seen[2] = {0, 0};
    int j = 0;
    for (std::size_t count : {std::size_t{4}, std::size_t{24}}) {
      const auto runs = make_runs(count, w_steps, opt.steps);
      Slabs s(count, opt.steps);
      const BatchOutput out = s.out();
      const long before = g_allocations.load();
      const auto status = simulate_batch(runs, reg, opt, out, threads);
      seen[j++] = g_allocations.load() - before;
      expect(status.size() == count, "one status per run");
    }
    expect(seen[0] == seen[1], "threads=" + std::to_string(threads) + ": allocations for 4 runs (" +
                                   std::to_string(seen[0]) + ") == for 24 runs (" + std::to_string(seen[1]) + ")");
  }
}

}  // namespace

int main() {
  test_runs_equal_single_runs_at_any_thread_count();
  test_divergence_is_per_run();
  test_allocations_do_not_depend_on_runs();
  return test::finish();
}
