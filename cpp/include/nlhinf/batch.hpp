// Many sampled-data closed-loop runs at once (a Monte Carlo over plants, disturbances, starts),
// spread over std::threads. Every run is exactly simulate_into() with its own true plant,
// initial state and disturbance and a fresh copy of one regulator, so a run's samples are
// bit-identical to a single run's and do not depend on the number of threads or the order in
// which the runs are picked up.
//
// Allocation: each worker allocates one Trajectory (and the statuses are allocated once) before
// any run starts; the simulation loop itself allocates nothing. A diverged run allocates its
// DivergenceError facts (message, last state) only.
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

#include "nlhinf/closed_loop.hpp"

namespace nlhinf {

// One run of a batch: the true plant, the initial plant state (e, v, F) and the disturbance
// (not owned; see DisturbanceSignal).
template <class Arm>
struct BatchRun {
  Plant<Arm> plant;
  typename Plant<Arm>::State x0 = Plant<Arm>::State::Zero();
  DisturbanceSignal disturbance;
};

// Where the samples go: row-major arrays of shape (runs, steps + 1, cols) with the columns of
// Trajectory (x: 3n, xi: 3n, u: n, tau: n, z: 2n). Not owned; a null pointer skips a signal.
// The rows of a diverged run after its last finite sample are set to NaN.
struct BatchOutput {
  double* x = nullptr;
  double* xi = nullptr;
  double* u = nullptr;
  double* tau = nullptr;
  double* z = nullptr;
};

// What happened to one run. On divergence: the DivergenceError's facts and message.
struct RunStatus {
  bool diverged = false;
  std::int64_t rows = 0;     // rows holding samples: steps + 1, or fewer when diverged
  double time = 0.0;         // DivergenceError::time()
  double value = 0.0;        // DivergenceError::value()
  std::string component;     // DivergenceError::component()
  std::string message;       // DivergenceError::what()
  std::vector<double> last_state;
};

// Threads actually used for `runs` runs when asked for `threads` (≤ 0: all hardware threads).
inline int batch_threads(std::size_t runs, int threads) {
  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return static_cast<int>(std::max<std::size_t>(1, std::min<std::size_t>(runs, static_cast<std::size_t>(threads))));
}

// Runs every run of `runs` with a copy of `reg` (its current state is every run's ξ(0); `reg`
// itself is not changed) and writes run i's samples at offset i of each array of `out`.
// Returns one status per run; a DivergenceError stops only its own run. Any other exception
// (e.g. std::bad_alloc) stops the batch and is rethrown once every thread has finished.
template <class Arm>
std::vector<RunStatus> simulate_batch(const std::vector<BatchRun<Arm>>& runs, const Regulator<Arm>& reg,
                                      const SimulationOptions& opt, const BatchOutput& out, int threads = 0) {
  constexpr int n = Arm::dof;
  constexpr int nx = 3 * n;
  const std::int64_t rows = opt.steps + 1;
  std::vector<RunStatus> status(runs.size());
  std::atomic<std::size_t> next{0};
  std::atomic<bool> abort{false};
  std::exception_ptr failure;
  std::mutex failure_mutex;

  // Copies rows [0, filled) of one signal of tr into its slab of out and fills the rest with NaN.
  auto store = [rows](double* slab, std::size_t run, int cols, const double* src, std::int64_t filled) {
    if (slab == nullptr) return;
    double* dst = slab + static_cast<std::int64_t>(run) * rows * cols;
    std::memcpy(dst, src, sizeof(double) * static_cast<std::size_t>(filled * cols));
    std::fill(dst + filled * cols, dst + rows * cols, std::numeric_limits<double>::quiet_NaN());
  };

  auto worker = [&]() {
    try {
      Trajectory<Arm> tr;
      tr.resize(opt.steps);
      for (std::size_t i = next++; i < runs.size() && !abort.load(std::memory_order_relaxed); i = next++) {
        Regulator<Arm> r = reg;
        RunStatus& s = status[i];
        s.rows = rows;
        try {
          simulate_into(runs[i].plant, r, runs[i].x0, opt, runs[i].disturbance, tr);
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
        store(out.xi, i, nx, tr.xi.data(), s.rows);
        store(out.u, i, n, tr.u.data(), s.rows);
        store(out.tau, i, n, tr.tau.data(), s.rows);
        store(out.z, i, 2 * n, tr.z.data(), s.rows);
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
