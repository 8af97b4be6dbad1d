// Micro-benchmarks of the C++ core (issue #5): plant rhs, regulator rhs and step(y, dt), one
// closed-loop step, a 20 s simulation and the batch at 1 and 2 threads.
//
//   bench_core [design.txt] [--quick]
//
// design.txt: 72 numbers, P row by row then Z (as written by bench/bench_python.py or
// `nlhinf synthesize --format txt`); without it a stand-in SPD pair is used (timing hardly
// depends on the values). Each timed function is kept out of line and its inputs/outputs pass
// through an asm barrier so the compiler can neither hoist nor delete the work. Every figure is
// the median over repeats (after a warm-up) of the mean time per operation within a repeat.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "nlhinf/batch.hpp"
#include "nlhinf/nlhinf.hpp"
#include "design_file.hpp"

namespace {

using namespace nlhinf;
using Arm = TwoLinkArm;
using PlantT = Plant<Arm>;
using RegulatorT = Regulator<Arm>;
using LoopT = ClosedLoop<Arm>;
using State = PlantT::State;
using Clock = std::chrono::steady_clock;

// The value may be read or written by anything: the compiler must materialise it.
template <class T>
inline void escape(T& value) { asm volatile("" : "+m"(value) : : "memory"); }

struct Timing {
  double median_ns, min_ns;  // per operation
};

// Calls body(iters) `repeats` times after a warm-up of ~0.1 s; iters is chosen so one repeat
// lasts about target_ms. Returns ns per operation (ops_per_iter operations per iteration).
template <class Body>
Timing measure(Body&& body, double ops_per_iter, int repeats, double target_ms) {
  std::int64_t iters = 1;
  for (;;) {  // calibrate (and warm up caches, branch predictors, CPU frequency)
    const auto t0 = Clock::now();
    body(iters);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    if (ms > 0.2 * target_ms || iters > (std::int64_t{1} << 40)) {
      iters = std::max<std::int64_t>(1, static_cast<std::int64_t>(iters * target_ms / std::max(ms, 1e-6)));
      break;
    }
    iters *= 4;
  }
  const auto warm_end = Clock::now() + std::chrono::milliseconds(100);
  while (Clock::now() < warm_end) body(iters);
  std::vector<double> ns(static_cast<std::size_t>(repeats));
  for (double& v : ns) {
    const auto t0 = Clock::now();
    body(iters);
    v = std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / (iters * ops_per_iter);
  }
  std::sort(ns.begin(), ns.end());
  return {ns[ns.size() / 2], ns.front()};
}

// --- the timed operations, out of line ---------------------------------------------------------

__attribute__((noinline)) void op_plant_rhs(const PlantT& p, const Vec2& q_d, const State& x, const Vec2& tau,
                                            const State& w, State& dx) {
  p.rhs(q_d, x, tau, w, dx);
}

__attribute__((noinline)) void op_regulator_rhs(const RegulatorT& r, const State& xi, const Vec2& y, State& dxi) {
  r.rhs(xi, y, dxi);
}

__attribute__((noinline)) Vec2 op_regulator_step(RegulatorT& r, const Vec2& y, double dt) { return r.step(y, dt); }

// One sampled-data closed-loop step as simulate_into does it: u from the regulator (which
// advances ξ by RK4), then one RK4 step of the 6-state plant with τ and w held.
__attribute__((noinline)) void op_sampled_step(const PlantT& p, RegulatorT& r, State& x, const State& w, double dt,
                                               Rk4<6>& rk4) {
  const Vec2& q_d = r.target();
  const Vec2 y = q_d + x.head<2>() + w.head<2>();
  const Vec2 tau = r.torque(r.step(y, dt));
  rk4.step([&](const State& s, State& ds) { p.rhs(q_d, s, tau, w, ds); }, x, dt);
}

// One RK4 step of the continuous 12-state closed loop (x, ξ)' = ClosedLoop::rhs.
__attribute__((noinline)) void op_continuous_step(const PlantT& p, const RegulatorT& r, LoopT::State& X,
                                                  const State& w, double dt, Rk4<12>& rk4) {
  rk4.step([&](const LoopT::State& s, LoopT::State& ds) { LoopT::rhs(p, r, s, w, ds); }, X, dt);
}

__attribute__((noinline)) void op_simulate(const PlantT& p, RegulatorT& r, const State& x0,
                                           const SimulationOptions& opt, Trajectory<Arm>& tr) {
  r.reset();
  simulate_into(p, r, x0, opt, DisturbanceSignal{}, tr);
}

Mat<6> spd(double diag, double off) {
  Mat<6> A = Mat<6>::Constant(off);
  A.diagonal().setConstant(diag);
  return A;
}

void row(const char* name, const Timing& t, const char* note = "") {
  std::printf("| %-48s | %10.1f | %10.1f | %14.4g | %-30s |\n", name, t.median_ns, t.min_ns, 1e9 / t.median_ns, note);
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  const char* design = nullptr;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0) quick = true;
    else design = argv[i];
  }
  const int repeats = quick ? 7 : 31;

  PlantT plant;
  plant.friction = paper_friction();
  Mat<6> P = spd(3.0, 0.1), Z = spd(2.0, 0.2);
  if (design != nullptr && !read_design(design, P, Z)) return 1;
  const Vec2 q_d(0.1, 0.3);
  const double gamma = 350.0, rho = 1.45, dt = 1e-3;
  RegulatorT reg(plant, P, Z, gamma, q_d, rho);

  State x0 = State::Zero();
  x0.head<2>() = -q_d;  // q(0) = 0, the paper's start
  State x_mid;
  x_mid << -0.05, 0.12, 0.3, -0.2, 0.4, -0.1;  // a generic mid-transient state
  State w = State::Constant(0.1);

  std::printf("nlhinf C++ core benchmark (design: %s)\n", design ? design : "stand-in SPD P, Z");
  std::printf("| %-48s | %10s | %10s | %14s | %-30s |\n", "operation", "median ns", "min ns", "ops/s (median)", "");
  std::printf("|%s|%s|%s|%s|%s|\n", std::string(50, '-').c_str(), std::string(12, '-').c_str(),
              std::string(12, '-').c_str(), std::string(16, '-').c_str(), std::string(32, '-').c_str());

  {
    State dx;
    Vec2 tau = reg.torque(Vec2(0.3, -0.2));
    row("plant rhs (6 states)", measure([&](std::int64_t it) {
          for (std::int64_t k = 0; k < it; ++k) {
            escape(x_mid);
            op_plant_rhs(plant, q_d, x_mid, tau, w, dx);
            escape(dx);
          }
        }, 1, repeats, 5.0));
  }
  {
    State dxi;
    const Vec2 y = q_d + Vec2(0.01, -0.02);
    row("regulator rhs (33)", measure([&](std::int64_t it) {
          for (std::int64_t k = 0; k < it; ++k) {
            escape(x_mid);
            op_regulator_rhs(reg, x_mid, y, dxi);
            escape(dxi);
          }
        }, 1, repeats, 5.0));
  }
  {
    // 2000 controller steps (2 s) from ξ = 0 per inner run, measurement along a slow ramp.
    RegulatorT r = reg;
    const int per = 2000;
    const Timing t = measure([&](std::int64_t it) {
      for (std::int64_t k = 0; k < it; ++k) {
        r.reset();
        Vec2 y = Vec2::Zero();
        for (int j = 0; j < per; ++j) {
          y[0] = 1e-4 * j;
          escape(y);
          Vec2 u = op_regulator_step(r, y, dt);
          escape(u);
        }
      }
    }, per, repeats, 5.0);
    row("regulator step(y, dt) [target <= 150 ns]", t, t.median_ns <= 150.0 ? "meets target" : "SLOWER than target");
  }
  {
    RegulatorT r = reg;
    Rk4<6> rk4;
    const int per = 2000;
    const Timing t = measure([&](std::int64_t it) {
      for (std::int64_t k = 0; k < it; ++k) {
        r.reset();
        State x = x0;
        for (int j = 0; j < per; ++j) op_sampled_step(plant, r, x, w, dt, rk4);
        escape(x);
      }
    }, per, repeats, 5.0);
    row("closed-loop step, sampled (reg.step + plant RK4)", t,
        t.median_ns <= 300.0 ? "meets target (<= 300 ns)" : "SLOWER than target (<= 300 ns)");
  }
  {
    Rk4<12> rk4;
    const int per = 2000;
    const Timing t = measure([&](std::int64_t it) {
      for (std::int64_t k = 0; k < it; ++k) {
        LoopT::State X = LoopT::State::Zero();
        X.head<6>() = x0;
        for (int j = 0; j < per; ++j) op_continuous_step(plant, reg, X, w, dt, rk4);
        escape(X);
      }
    }, per, repeats, 5.0);
    row("closed-loop step, continuous RK4 (12 states)", t,
        t.median_ns <= 300.0 ? "meets target (<= 300 ns)" : "SLOWER than target (<= 300 ns)");
  }
  SimulationOptions opt;
  opt.dt = dt;
  opt.steps = 20000;
  {
    RegulatorT r = reg;
    Trajectory<Arm> tr;
    tr.resize(opt.steps);
    const Timing t = measure([&](std::int64_t it) {
      for (std::int64_t k = 0; k < it; ++k) op_simulate(plant, r, x0, opt, tr);
    }, static_cast<double>(opt.steps), quick ? 5 : 15, 20.0);
    row("simulate_into, 20 s at 1 ms (per step)", t);
    std::printf("  -> one 20 s simulation: %.3f ms median, %.3g plant steps/s\n", t.median_ns * opt.steps * 1e-6,
                1e9 / t.median_ns);
  }
  {
    // Batch: `runs` runs of 20 s, +/-5 % random plant variations, at 1 and 2 threads.
    const int runs = quick ? 8 : 16;
    std::vector<BatchRun<Arm>> batch(static_cast<std::size_t>(runs));
    for (int i = 0; i < runs; ++i) {
      batch[i].plant = plant;
      const double f = 1.0 + 0.05 * ((i % 5) - 2) / 2.0;
      batch[i].plant.arm.m11 *= f;
      batch[i].plant.arm.g1 *= 2.0 - f;
      batch[i].plant.friction.fc *= f;
      batch[i].x0 = x0;
    }
    const std::int64_t rows = opt.steps + 1;
    std::vector<double> x(static_cast<std::size_t>(runs * rows * 6)), xi(x.size()), u(x.size() / 3),
        tau(u.size()), z(2 * u.size());
    BatchOutput out{x.data(), xi.data(), u.data(), tau.data(), z.data()};
    // 1 and 2 threads alternate, so that a load change on a shared machine hits both alike.
    const int reps = quick ? 5 : 15;
    std::vector<double> ns[3];
    std::vector<std::pair<double, double>> pairs;
    for (int rep = -1; rep < reps; ++rep) {  // rep -1: warm-up
      double pair[3] = {0, 0, 0};
      for (int threads : {1, 2}) {
        const auto t0 = Clock::now();
        std::vector<RunStatus> s = simulate_batch(batch, reg, opt, out, threads);
        escape(s);
        pair[threads] = std::chrono::duration<double, std::nano>(Clock::now() - t0).count() / runs;
        if (rep >= 0) ns[threads].push_back(pair[threads]);
      }
      if (rep >= 0) pairs.emplace_back(pair[1], pair[2]);
    }
    Timing t[3];
    for (int threads : {1, 2}) {
      std::sort(ns[threads].begin(), ns[threads].end());
      t[threads] = {ns[threads][ns[threads].size() / 2], ns[threads].front()};
      char name[64];
      std::snprintf(name, sizeof name, "batch of %d x 20 s, %d thread%s (per run)", runs, threads, threads > 1 ? "s" : "");
      row(name, t[threads]);
    }
    // The ratio of each back-to-back pair cancels load changes slower than one pair.
    std::vector<double> ratio(pairs.size());
    for (std::size_t k = 0; k < pairs.size(); ++k) ratio[k] = pairs[k].first / pairs[k].second;
    std::sort(ratio.begin(), ratio.end());
    std::printf("  -> batch throughput: %.1f runs/s at 1 thread, %.1f runs/s at 2 threads: speed-up %.2fx (median of "
                "back-to-back pairs), %.2fx from the medians, %.2fx from the best repeats (target >= 1.8x; "
                "hardware threads: %u)\n",
                1e9 / t[1].median_ns, 1e9 / t[2].median_ns, ratio[ratio.size() / 2], t[1].median_ns / t[2].median_ns,
                t[1].min_ns / t[2].min_ns, std::thread::hardware_concurrency());
  }
  return 0;
}
