// Many sampled-data closed-loop runs at once (a Monte Carlo over plants, disturbances, starts),
// spread over std::threads. Every run is exactly simulate_into() with its own true plant,
// initial state and disturbance and the one controller model, reset at the run's first
// measurement (or set to the run's given controller state), so a run's samples are
// bit-identical to a single run's and do not depend on the number of threads or the order in
// which the runs are picked up.
//
// Allocation: each worker makes one Trajectory and one controller Data before its first run
// and the plant's Data at each run; the simulation loop itself allocates nothing. A diverged
// run allocates its DivergenceError facts (message, last state) only.
//
// Threads: link Threads::Threads (or -pthread) into programs that include this header.
#pragma once

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "nlhinf/sim/simulate.hpp"

namespace nlhinf {

// One run of a batch: the true plant (not owned), the initial plant state (e, v, s), the
// disturbance (not owned), optionally the controller's initial state (not owned; nullptr: the
// controller's reset() at the run's first measurement), and the seed of the run's sensor noise
// and tick jitter (it replaces SimulationOptions::effects.seed for this run).
template <class PlantT>
struct BatchRun {
  const PlantT* plant = nullptr;
  typename PlantT::State x0;
  DisturbanceSignal disturbance;
  const double* controller_state0 = nullptr;
  std::uint64_t seed = 0;
};

// Where the samples go: row-major arrays of shape (runs, steps + 1, cols) with the columns of
// Trajectory (x: 3n, c: controller states, y: n, u: n, tau: n; t: 1, the row times, which differ
// per run only under tick jitter). Not owned; a null pointer skips a signal. The rows of a
// diverged run after its last finite sample are set to NaN.
struct BatchOutput {
  double* x = nullptr;
  double* c = nullptr;
  double* u = nullptr;
  double* tau = nullptr;
  double* y = nullptr;
  double* t = nullptr;
};

// What happened to one run. On divergence: the DivergenceError's facts and message.
struct RunStatus {
  bool diverged = false;
  std::int64_t rows = 0;  // rows holding samples: steps + 1, or fewer when diverged
  double time = 0.0;      // DivergenceError::time()
  double value = 0.0;     // DivergenceError::value()
  std::string component;  // DivergenceError::component()
  std::string message;    // DivergenceError::what()
  std::vector<double> last_state;
};

// Threads actually used for `runs` runs when asked for `threads` (≤ 0: all hardware threads).
inline int batch_threads(std::size_t runs, int threads) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return static_cast<int>(std::max<std::size_t>(1, std::min<std::size_t>(runs, static_cast<std::size_t>(threads))));
}

// Runs every run of `runs` with the controller `ctrl` and writes run i's samples at offset i of
// each array of `out`. Returns one status per run; a DivergenceError stops only its own run.
// Any other exception (e.g. std::bad_alloc) stops the batch and is rethrown once every thread
// has finished.
template <class PlantT, class ControllerT>
std::vector<RunStatus> simulate_batch(const std::vector<BatchRun<PlantT>>& runs, const ControllerT& ctrl,
                                      const SimulationOptions& opt, const BatchOutput& out, int threads = 0) {
  opt.validate();
  const int n = ctrl.nv();
  const int nx = 3 * n, nc = ctrl.state_size();
  const std::int64_t rows = opt.steps + 1;
  std::vector<RunStatus> status(runs.size());
  std::atomic<std::size_t> next{0};
  std::atomic<bool> abort{false};
  std::exception_ptr failure;
  std::mutex failure_mutex;

  // Copies rows [0, filled) of one signal into its slab of out and fills the rest with NaN.
  auto store = [rows](double* slab, std::size_t run, int cols, const double* src, std::int64_t filled) {
    if (slab == nullptr || cols == 0) return;
    double* dst = slab + static_cast<std::int64_t>(run) * rows * cols;
    std::memcpy(dst, src, sizeof(double) * static_cast<std::size_t>(filled * cols));
    std::fill(dst + filled * cols, dst + rows * cols, std::numeric_limits<double>::quiet_NaN());
  };

  auto worker = [&]() {
    try {
      Trajectory<PlantT> tr;
      tr.resize(opt.steps, n, nc);
      typename ControllerT::Data cd = ctrl.createData();
      typename PlantT::JointVec y0(n);
      for (std::size_t i = next++; i < runs.size() && !abort.load(std::memory_order_relaxed); i = next++) {
        const BatchRun<PlantT>& run = runs[i];
        RunStatus& s = status[i];
        s.rows = rows;
        typename PlantT::Data pd = run.plant->createData();
        SimulationOptions run_opt = opt;
        run_opt.effects.seed = run.seed;
        y0 = ctrl.target() + run.x0.template segment<PlantT::dof>(0, n);
        if (run.disturbance.data != nullptr) y0 += Eigen::Map<const typename PlantT::JointVec>(run.disturbance.data, n);
        Measurement(run_opt.effects).apply(y0, 0);  // the first measurement, as the loop's first tick sees it
        ctrl.reset(cd, y0);
        if (run.controller_state0 != nullptr)
          ctrl.set_state(cd, Eigen::Map<const Eigen::VectorXd>(run.controller_state0, nc));
        try {
          simulate_into(*run.plant, pd, ctrl, cd, run.x0, run_opt, run.disturbance, tr);
        } catch (const DivergenceError& err) {
          s.diverged = true;
          s.rows = std::llround(err.time() / opt.dt);  // samples t_0 .. t_{k-1} were recorded
          s.time = err.time();
          s.value = err.value();
          s.component = err.component();
          s.message = err.what();
          s.last_state = err.last_state();
        }
        store(out.x, i, nx, tr.x.data(), s.rows);
        store(out.c, i, nc, tr.c.data(), s.rows);
        store(out.u, i, n, tr.u.data(), s.rows);
        store(out.tau, i, n, tr.tau.data(), s.rows);
        store(out.y, i, n, tr.y.data(), s.rows);
        store(out.t, i, 1, tr.t.data(), s.rows);
      }
    } catch (...) {
      abort = true;
      std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
    }
  };

  const int used = batch_threads(runs.size(), threads);
  if (used == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    pool.reserve(static_cast<std::size_t>(used - 1));
    try {
      for (int k = 1; k < used; ++k) pool.emplace_back(worker);
    } catch (...) {  // could not start a thread: the ones that did (and this one) do the work
    }
    worker();
    for (std::thread& t : pool) t.join();
  }
  if (failure) std::rethrow_exception(failure);
  return status;
}

}  // namespace nlhinf
