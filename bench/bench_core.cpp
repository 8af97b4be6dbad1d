// Micro-benchmarks of the C++ core on Google Benchmark: the plant's rhs and step (Dahl, and LuGre
// with σ0 = 1e5), the H∞ regulator's rhs and step(y, dt) (the concrete type and through
// AnyController<2>, which is what Python runs), PD + gravity, one sampled closed-loop step, a
// 20 s simulate_into and the batch at 1 and 2 threads.
//
//   bench_core [--design=FILE] [Google Benchmark flags, e.g. --benchmark_filter=closed_loop
//              --benchmark_repetitions=9 --benchmark_format=json]
//
// FILE: 72 numbers, P row by row then Z, as written by `nlhinf synthesize --format txt` (or by
// bench/bench_python.py); without it a stand-in SPD pair is used (timing hardly depends on the
// values). --design is read and removed before benchmark::Initialize sees the arguments.
//
// Each timed operation is a function kept out of line (and out of GCC's interprocedural
// constant propagation), called with inputs and outputs that pass through
// benchmark::DoNotOptimize, so the compiler can neither fold it into the loop, hoist it out,
// nor delete it. Every benchmark reports `allocs`: heap allocations (operator new, counted by
// tests/cpp/allocation_counter.cpp) per iteration of the timed loop. Eigen's own dynamic
// allocations go through malloc and are not counted here; the tests guard them with
// EIGEN_RUNTIME_NO_MALLOC.
//
// Step benchmarks time one step per iteration and restart the episode every 2000 steps (2 s)
// from the same state, as the closed loop of a run does; the restart is inside the timed loop
// (a compare and, every 2000 steps, a copy of 6 numbers and a reset).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "allocation_counter.hpp"
#include "design_file.hpp"
#include "nlhinf/nlhinf.hpp"

// Out of line and opaque to interprocedural optimisation: no inlining, no cloning for constant
// arguments, no side-effect analysis across the call.
#if defined(__clang__)
#define NLHINF_BENCH_OPAQUE __attribute__((noinline))
#else
#define NLHINF_BENCH_OPAQUE __attribute__((noinline, noipa))
#endif

namespace {

using namespace nlhinf;
using DahlPlant = Plant<TwoLinkArm, DahlFriction<2>>;
using LuGrePlant = Plant<TwoLinkArm, LuGreFriction<2>>;
using Hinf = HinfRegulator<DahlPlant>;
using Any = AnyController<2>;
using PD = PdGravity<TwoLinkArm>;
using State = DahlPlant::State;
using Disturbance = DahlPlant::Disturbance;

constexpr int kEpisode = 2000;  // steps per episode of the step benchmarks (2 s at 1 ms)
constexpr int kBatchRuns = 16;  // runs of the batch benchmarks

// --- the models, made once in main() after --design is read ------------------------------------

LuGreFriction<2> stiff_lugre() {  // nlhinf.LuGreFriction's defaults: σ0 = 1e5, σ1 = 316
  return {Vec2::Constant(1e5), Vec2::Constant(316.0), Vec2(1.0, 1.2),
          Vec2(5.0, 1.0),      Vec2(6.0, 1.5),        Vec2::Constant(0.01)};
}

struct Models {
  Models(const Mat<6>& P, const Mat<6>& Z)
      : dahl(TwoLinkArm(), paper_friction()),
        lugre(TwoLinkArm(), stiff_lugre()),
        hinf(std::make_shared<const Hinf>(dahl, P, Z, /*gamma=*/350.0, q_d)),
        hinf_exponential(std::make_shared<const Hinf>(dahl, P, Z, 350.0, q_d, exponential(Hinf::Options::paper(2)))),
        hinf_limited(std::make_shared<const Hinf>(dahl, P, Z, 350.0, q_d, limited(Hinf::Options::paper(2)))),
        hinf_limited_exponential(
            std::make_shared<const Hinf>(dahl, P, Z, 350.0, q_d, exponential(limited(Hinf::Options::paper(2))))),
        any(hinf),
        pd(std::make_shared<const PD>(TwoLinkArm(), q_d, Vec2(100.0, 40.0), Vec2(20.0, 8.0), Vec2::Constant(0.01),
                                      Vec2::Constant(std::numeric_limits<double>::infinity()))),
        any_pd(pd) {
    x0.setZero();
    x0.head<2>() = -q_d;                         // q(0) = 0, the paper's start
    x_mid << -0.05, 0.12, 0.3, -0.2, 0.4, -0.1;  // a generic mid-transient state (Dahl: Fd)
    // LuGre, sliding at v = (0.3, −0.2): z at its steady sliding value g(v)/σ0 · sign(v), so
    // both joints take the exponential update (a·dt ≈ 6 and 20); sticking: v = 0, plain RK4.
    x_lugre_slide << -0.05, 0.12, 0.3, -0.2, 5e-5, -1e-5;
    x_lugre_stick << -0.05, 0.12, 0.0, 0.0, 2e-5, -5e-6;
    w.setConstant(0.1);
    w_lugre << 0.1, 0.1, 0.1, 0.1, 0.0, 0.0;  // no w2 on the bristles
    tau_mid = hinf->equilibrium_torque() + Vec2(0.3, -0.2);
  }
  const Vec2 q_d{0.1, 0.3};
  const double dt = 1e-3;
  DahlPlant dahl;
  LuGrePlant lugre;
  // The exponential integrator at 1 ms (formulation §11) against today's RK4, on the paper-form
  // fast path and on the general path (a 40 N m limit, never reached on these episodes).
  static Hinf::Options exponential(Hinf::Options o) {
    o.integrator = Hinf::Integrator::exponential;
    o.period = 1e-3;
    return o;
  }
  static Hinf::Options limited(Hinf::Options o) {
    o.torque_limit.setConstant(1e3);
    return o;
  }
  std::shared_ptr<const Hinf> hinf, hinf_exponential, hinf_limited, hinf_limited_exponential;
  Any any;
  std::shared_ptr<const PD> pd;
  Any any_pd;
  State x0, x_mid, x_lugre_slide, x_lugre_stick;
  Disturbance w, w_lugre;
  Vec2 tau_mid;
};

std::unique_ptr<const Models> g_models;
const Models& models() { return *g_models; }

void report_allocations(benchmark::State& st, const test::CountAllocations& count) {
  st.counters["allocs"] = benchmark::Counter(static_cast<double>(count.count()), benchmark::Counter::kAvgIterations);
}

// The smallest repetition: a statistic next to Google Benchmark's mean, median, stddev and cv.
double minimum(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::min_element(v.begin(), v.end()); }

// Registration: the benchmarks register statically, in the order of this file, each running the
// call given (with `st` its benchmark::State); models() is read when a benchmark runs, after main()
// has made the models.
#define NLHINF_BENCH_CONCAT2(a, b) a##b
#define NLHINF_BENCH_CONCAT(a, b) NLHINF_BENCH_CONCAT2(a, b)
#define NLHINF_BENCH(name, ...)                                                                         \
  [[maybe_unused]] benchmark::internal::Benchmark* const NLHINF_BENCH_CONCAT(nlhinf_bench_, __LINE__) = \
      benchmark::RegisterBenchmark(name, [](benchmark::State& st) { __VA_ARGS__; })->ComputeStatistics("min", minimum)

// --- the timed operations, out of line -----------------------------------------------------------

template <class P>
NLHINF_BENCH_OPAQUE void op_plant_rhs(const P& p, typename P::Data& d, const Vec2& q_d, const typename P::State& x,
                                      const Vec2& tau, const typename P::Disturbance& w, typename P::State& dx) {
  p.rhs(d, q_d, x, tau, w, dx);
}

template <class P>
NLHINF_BENCH_OPAQUE void op_plant_step(const P& p, typename P::Data& d, const Vec2& q_d, typename P::State& x,
                                       const Vec2& tau, const typename P::Disturbance& w, double dt) {
  p.step(d, q_d, x, tau, w, dt);
}

NLHINF_BENCH_OPAQUE void op_regulator_rhs(const Hinf& r, Hinf::Data& d, const State& xi, const Vec2& y, State& dxi) {
  r.rhs(d, xi, y, dxi);
}

template <class C>
NLHINF_BENCH_OPAQUE const Vec2& op_controller_step(const C& c, typename C::Data& d, const Vec2& y, double dt) {
  return c.step(d, y, dt);
}

template <class C>
NLHINF_BENCH_OPAQUE const Vec2& op_checked_step(const C& c, typename C::Data& d, Eigen::VectorXd& saved, const Vec2& y,
                                                double dt) {
  return checked_step(c, d, saved, y, dt, 1e6);
}

// One sampled-data closed-loop step as simulate_into does it (without recording and the torque
// limit): τ from the controller at y = q + w0 (which advances its state), then one plant step with
// τ and w held.
template <class C>
NLHINF_BENCH_OPAQUE void op_closed_loop_step(const DahlPlant& p, DahlPlant::Data& pd, const C& c, typename C::Data& cd,
                                             State& x, const Disturbance& w, double dt) {
  const Vec2& q_d = c.target();
  const Vec2 y = q_d + x.head<2>() + w.head<2>();
  const Vec2& tau = c.step(cd, y, dt);
  p.step(pd, q_d, x, tau, w, dt);
}

template <class C>
NLHINF_BENCH_OPAQUE void op_simulate(const DahlPlant& p, DahlPlant::Data& pd, const C& c, typename C::Data& cd,
                                     const State& x0, const SimulationOptions& opt, Trajectory<DahlPlant>& tr) {
  c.reset(cd, c.target() + x0.head<2>());
  simulate_into(p, pd, c, cd, x0, opt, DisturbanceSignal{}, tr);
}

NLHINF_BENCH_OPAQUE std::vector<RunStatus> op_batch(const std::vector<BatchRun<DahlPlant>>& runs, const Any& c,
                                                    const SimulationOptions& opt, const BatchOutput& out, int threads) {
  return simulate_batch(runs, c, opt, out, threads);
}

// --- model functions -----------------------------------------------------------------------------

template <class P>
void BM_PlantRhs(benchmark::State& st, const P& plant, const typename P::State& x_in,
                 const typename P::Disturbance& w) {
  const Models& m = models();
  auto d = plant.createData();
  typename P::State x = x_in, dx;
  const Vec2 tau = m.tau_mid;
  const test::CountAllocations count;
  for (auto _ : st) {
    benchmark::DoNotOptimize(x);
    op_plant_rhs(plant, d, m.q_d, x, tau, w, dx);
    benchmark::DoNotOptimize(dx);
    benchmark::ClobberMemory();
  }
  report_allocations(st, count);
}

NLHINF_BENCH("plant_rhs/dahl", BM_PlantRhs<DahlPlant>(st, models().dahl, models().x_mid, models().w));
NLHINF_BENCH("plant_rhs/lugre", BM_PlantRhs<LuGrePlant>(st, models().lugre, models().x_lugre_slide, models().w_lugre));

// One plant step from the same state each time (the copy of 6 numbers is in the loop).
template <class P>
void BM_PlantStep(benchmark::State& st, const P& plant, const typename P::State& x_in,
                  const typename P::Disturbance& w) {
  const Models& m = models();
  auto d = plant.createData();
  typename P::State x;
  const Vec2 tau = m.tau_mid;
  const test::CountAllocations count;
  for (auto _ : st) {
    x = x_in;
    benchmark::DoNotOptimize(x);
    op_plant_step(plant, d, m.q_d, x, tau, w, m.dt);
    benchmark::DoNotOptimize(x);
    benchmark::ClobberMemory();
  }
  report_allocations(st, count);
}

NLHINF_BENCH("plant_step/dahl", BM_PlantStep<DahlPlant>(st, models().dahl, models().x_mid, models().w));
NLHINF_BENCH("plant_step/lugre_stick",
             BM_PlantStep<LuGrePlant>(st, models().lugre, models().x_lugre_stick, models().w_lugre));
NLHINF_BENCH("plant_step/lugre_slide",
             BM_PlantStep<LuGrePlant>(st, models().lugre, models().x_lugre_slide, models().w_lugre));

void BM_RegulatorRhs(benchmark::State& st) {
  const Models& m = models();
  auto d = m.hinf->createData();
  State xi = m.x_mid, dxi;
  const Vec2 y = m.q_d + Vec2(0.01, -0.02);
  const test::CountAllocations count;
  for (auto _ : st) {
    benchmark::DoNotOptimize(xi);
    op_regulator_rhs(*m.hinf, d, xi, y, dxi);
    benchmark::DoNotOptimize(dxi);
    benchmark::ClobberMemory();
  }
  report_allocations(st, count);
}

NLHINF_BENCH("regulator_rhs/hinf", BM_RegulatorRhs(st));

// --- controllers ---------------------------------------------------------------------------------

// step(y, dt) along episodes of 2000 steps from the reset state, the measurement on a slow ramp
// (y1 = 1e-4·j rad, y2 = 0), as the old benchmark did.
template <class C>
void BM_ControllerStep(benchmark::State& st, const C& ctrl, bool checked) {
  const Models& m = models();
  auto d = ctrl.createData();
  Eigen::VectorXd saved(ctrl.state_size());
  Vec2 y = Vec2::Zero();
  ctrl.reset(d, y);
  int j = 0;
  const test::CountAllocations count;
  for (auto _ : st) {
    y[0] = 1e-4 * j;
    benchmark::DoNotOptimize(y);
    const Vec2& tau = checked ? op_checked_step(ctrl, d, saved, y, m.dt) : op_controller_step(ctrl, d, y, m.dt);
    benchmark::DoNotOptimize(tau);
    benchmark::ClobberMemory();
    if (++j == kEpisode) {
      j = 0;
      y[0] = 0.0;
      ctrl.reset(d, y);
    }
  }
  report_allocations(st, count);
}

NLHINF_BENCH("controller_step/hinf", BM_ControllerStep<Hinf>(st, *models().hinf, false));
NLHINF_BENCH("controller_step/hinf_exponential", BM_ControllerStep<Hinf>(st, *models().hinf_exponential, false));
NLHINF_BENCH("controller_step/hinf_limited", BM_ControllerStep<Hinf>(st, *models().hinf_limited, false));
NLHINF_BENCH("controller_step/hinf_limited_exponential",
             BM_ControllerStep<Hinf>(st, *models().hinf_limited_exponential, false));
NLHINF_BENCH("controller_step/any_hinf", BM_ControllerStep<Any>(st, models().any, false));
NLHINF_BENCH("controller_step/hinf_checked", BM_ControllerStep<Hinf>(st, *models().hinf, true));
NLHINF_BENCH("controller_step/pd_gravity", BM_ControllerStep<PD>(st, *models().pd, false));
NLHINF_BENCH("controller_step/any_pd_gravity", BM_ControllerStep<Any>(st, models().any_pd, false));

// One sampled closed-loop step (controller step + plant step) along episodes of 2000 steps from
// q(0) = 0 with the disturbance w = 0.1 held, as the old benchmark did.
template <class C>
void BM_ClosedLoopStep(benchmark::State& st, const C& ctrl) {
  const Models& m = models();
  auto pd = m.dahl.createData();
  auto cd = ctrl.createData();
  State x = m.x0;
  const Vec2 y0 = ctrl.target() + m.x0.head<2>() + m.w.head<2>();
  ctrl.reset(cd, y0);
  int j = 0;
  const test::CountAllocations count;
  for (auto _ : st) {
    benchmark::DoNotOptimize(x);
    op_closed_loop_step(m.dahl, pd, ctrl, cd, x, m.w, m.dt);
    benchmark::DoNotOptimize(x);
    benchmark::ClobberMemory();
    if (++j == kEpisode) {
      j = 0;
      x = m.x0;
      ctrl.reset(cd, y0);
    }
  }
  report_allocations(st, count);
}

NLHINF_BENCH("closed_loop_step/hinf", BM_ClosedLoopStep<Hinf>(st, *models().hinf));
NLHINF_BENCH("closed_loop_step/any_hinf", BM_ClosedLoopStep<Any>(st, models().any));

// --- simulate_into: a fixture holding the trajectory (allocated outside the timing) -------------

class Simulation : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State&) override {
    opt.dt = models().dt;
    opt.steps = 20000;  // 20 s at 1 ms
    tr.resize(opt.steps, 2, 6);
  }
  void TearDown(const benchmark::State&) override { tr = Trajectory<DahlPlant>{}; }

  template <class C>
  void run(benchmark::State& st, const C& ctrl) {
    const Models& m = models();
    auto pd = m.dahl.createData();
    auto cd = ctrl.createData();
    const test::CountAllocations count;
    for (auto _ : st) {
      op_simulate(m.dahl, pd, ctrl, cd, m.x0, opt, tr);
      benchmark::DoNotOptimize(tr.x.data());
      benchmark::ClobberMemory();
    }
    report_allocations(st, count);
    st.SetItemsProcessed(st.iterations() * opt.steps);  // plant steps per second
    st.counters["per_step"] =
        benchmark::Counter(static_cast<double>(opt.steps), benchmark::Counter::kIsIterationInvariantRate |
                                                               benchmark::Counter::kInvert);  // seconds per step
  }

  SimulationOptions opt;
  Trajectory<DahlPlant> tr;
};

BENCHMARK_DEFINE_F(Simulation, Hinf)(benchmark::State& st) { run(st, *models().hinf); }
BENCHMARK_DEFINE_F(Simulation, AnyHinf)(benchmark::State& st) { run(st, models().any); }

// --- the batch: 16 runs of 20 s, each its own ±5 % plant, the H∞ regulator through AnyController -

class Batch : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State&) override {
    const Models& m = models();
    opt.dt = m.dt;
    opt.steps = 20000;
    // Each coefficient of each run's plant times a factor drawn uniformly in [0.95, 1.05].
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> f(0.95, 1.05);
    const TwoLinkArm& a = m.dahl.arm();
    const DahlFriction<2>& fr = m.dahl.friction();
    plants.clear();
    plants.reserve(kBatchRuns);
    for (int i = 0; i < kBatchRuns; ++i) {
      TwoLinkArm arm(a.m11() * f(rng), a.m12() * f(rng), a.m22() * f(rng), a.b() * f(rng), a.g1() * f(rng),
                     a.g2() * f(rng));
      DahlFriction<2> friction(fr.fv().unaryExpr([&](double v) { return v * f(rng); }),
                               fr.sigma1().unaryExpr([&](double v) { return v * f(rng); }),
                               fr.fc().unaryExpr([&](double v) { return v * f(rng); }));
      plants.emplace_back(arm, friction);
    }
    runs.assign(kBatchRuns, BatchRun<DahlPlant>{});
    for (int i = 0; i < kBatchRuns; ++i) {
      runs[i].plant = &plants[i];
      runs[i].x0 = m.x0;
    }
    const std::size_t rows = static_cast<std::size_t>(opt.steps + 1) * kBatchRuns;
    x.assign(rows * 6, 0.0);
    c.assign(rows * 6, 0.0);
    u.assign(rows * 2, 0.0);
    tau.assign(rows * 2, 0.0);
    out = BatchOutput{x.data(), c.data(), u.data(), tau.data()};
  }
  void TearDown(const benchmark::State&) override {
    plants.clear();
    runs.clear();
    for (auto* v : {&x, &c, &u, &tau}) std::vector<double>().swap(*v);
  }

  double seconds(int threads) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<RunStatus> status = op_batch(runs, models().any, opt, out, threads);
    benchmark::DoNotOptimize(status.data());
    benchmark::ClobberMemory();
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }

  SimulationOptions opt;
  std::vector<DahlPlant> plants;
  std::vector<BatchRun<DahlPlant>> runs;
  std::vector<double> x, c, u, tau;
  BatchOutput out;
};

// The batch at state.range(0) threads; runs_per_s is the throughput (wall clock).
BENCHMARK_DEFINE_F(Batch, Threads)(benchmark::State& st) {
  const int threads = static_cast<int>(st.range(0));
  const test::CountAllocations count;
  for (auto _ : st) {
    std::vector<RunStatus> status = op_batch(runs, models().any, opt, out, threads);
    benchmark::DoNotOptimize(status.data());
    benchmark::ClobberMemory();
  }
  report_allocations(st, count);
  st.counters["runs_per_s"] = benchmark::Counter(kBatchRuns, benchmark::Counter::kIsIterationInvariantRate);
}

// 1 and 2 threads back to back in every iteration: the median ratio of each pair cancels load
// changes slower than one pair (on a shared machine the two separate benchmarks above may see
// different load).
BENCHMARK_DEFINE_F(Batch, Speedup)(benchmark::State& st) {
  std::vector<double> t1, t2, ratio;
  for (auto _ : st) {
    t1.push_back(seconds(1));
    t2.push_back(seconds(2));
    ratio.push_back(t1.back() / t2.back());
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  st.counters["speedup"] = median(ratio);
  st.counters["runs_per_s_1"] = kBatchRuns / median(t1);
  st.counters["runs_per_s_2"] = kBatchRuns / median(t2);
  st.counters["hw_threads"] = std::thread::hardware_concurrency();
}

// --- statistics and registration -----------------------------------------------------------------

BENCHMARK_REGISTER_F(Simulation, Hinf)
    ->Name("simulate_20s/hinf")
    ->Unit(benchmark::kMillisecond)
    ->ComputeStatistics("min", minimum);
BENCHMARK_REGISTER_F(Simulation, AnyHinf)
    ->Name("simulate_20s/any_hinf")
    ->Unit(benchmark::kMillisecond)
    ->ComputeStatistics("min", minimum);
BENCHMARK_REGISTER_F(Batch, Threads)
    ->Name("batch_16x20s")
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond)
    ->ComputeStatistics("min", minimum);
BENCHMARK_REGISTER_F(Batch, Speedup)
    ->Name("batch_16x20s_speedup")
    ->Iterations(8)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

std::string build_description() {
  std::string s;
#if defined(__clang__)
  s += "clang " __clang_version__;
#elif defined(__GNUC__)
  s += "gcc " __VERSION__;
#endif
#ifdef __OPTIMIZE__
  s += ", optimised";
#else
  s += ", NOT optimised";
#endif
#ifdef NDEBUG
  s += ", NDEBUG";
#endif
#ifdef EIGEN_NO_DEBUG
  s += ", EIGEN_NO_DEBUG";
#endif
#ifdef __AVX2__
  s += ", AVX2";
#elif defined(__AVX__)
  s += ", AVX";
#else
  s += ", SSE2 only (no -march=native)";
#endif
#ifdef __FMA__
  s += ", FMA";
#endif
#ifdef __FAST_MATH__
  s += ", -ffast-math";
#endif
  s += "; Eigen " + std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
       std::to_string(EIGEN_MINOR_VERSION);
  return s;
}

void print_help() {
  std::printf(
      "bench_core [--design=FILE] [Google Benchmark flags]\n"
      "  --design=FILE   72 numbers, P row by row then Z (`nlhinf synthesize --format txt`);\n"
      "                  default: a stand-in SPD pair\n\n");
  benchmark::PrintDefaultHelp();
}

}  // namespace

int main(int argc, char** argv) {
  // --design=FILE (or --design FILE) is ours: take it out before Google Benchmark parses the rest.
  const char* design = nullptr;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--design=", 9) == 0) {
      design = argv[i] + 9;
    } else if (std::strcmp(argv[i], "--design") == 0 && i + 1 < argc) {
      design = argv[++i];
    } else {
      argv[kept++] = argv[i];
    }
  }
  argc = kept;
  argv[argc] = nullptr;

  Mat<6> P = Mat<6>::Constant(0.1), Z = Mat<6>::Constant(0.2);  // stand-in SPD pair
  P.diagonal().setConstant(3.0);
  Z.diagonal().setConstant(2.0);
  if (design != nullptr && !read_design(design, P, Z)) return 1;
  try {
    g_models = std::make_unique<const Models>(P, Z);
  } catch (const ArgumentError& e) {
    std::fprintf(stderr, "bench_core: %s\n", e.what());
    return 1;
  }

  benchmark::Initialize(&argc, argv, print_help);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::AddCustomContext("nlhinf_design", design ? design : "stand-in SPD P, Z");
  benchmark::AddCustomContext("nlhinf_build", build_description());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
