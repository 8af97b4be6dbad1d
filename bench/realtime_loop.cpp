// Real-time use of the regulator: a 1 kHz control loop paced by sleep_until, in plain C++.
//
//   realtime_loop [--seconds 2] [--rate 1000] [--rt] [design.txt]
//
// Each tick k at deadline t_k = t_0 + k·T:
//   1. read the measurement y (here: from a simulated arm standing in for the encoders),
//   2. u = reg.step(y, T)         — returns u(ξ_k) and advances ξ by one RK4 step of T,
//   3. write τ = reg.torque(u)    — here: held on the simulated arm for one period,
//   4. sleep_until(t_{k+1}).
// Nothing in the loop allocates, locks or does I/O; statistics are kept in a preallocated array
// and printed after the loop. It reports the wake-up latency (how late each tick started), the
// compute time of step(), and overruns (a tick whose work ended after the next deadline: the
// loop then re-bases on the clock instead of trying to catch up with a burst of ticks).
//
// The timer slack is set to 1 ns (prctl) so that sleep_until wakes on time rather than up to
// 50 us late. On a real controller: run with --rt (SCHED_FIFO priority 80 and mlockall; needs CAP_SYS_NICE
// or root), pin the thread to an isolated core (isolcpus / taskset), and use a PREEMPT_RT kernel
// if the worst-case latency matters. On a shared desktop/VM expect wake-up jitter of tens of µs.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <vector>

#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>

#include "nlhinf/nlhinf.hpp"
#include "design_file.hpp"

int main(int argc, char** argv) {
  using namespace nlhinf;
  using Clock = std::chrono::steady_clock;
  using PlantT = Plant<TwoLinkArm>;
  double seconds = 2.0, rate = 1000.0;
  bool rt = false;
  const char* design = nullptr;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) seconds = std::atof(argv[++i]);
    else if (std::strcmp(argv[i], "--rate") == 0 && i + 1 < argc) rate = std::atof(argv[++i]);
    else if (std::strcmp(argv[i], "--rt") == 0) rt = true;
    else design = argv[i];
  }
  if (!(seconds > 0.0) || !(rate > 0.0)) {
    std::fprintf(stderr, "--seconds and --rate must be > 0\n");
    return 2;
  }

  PlantT plant;
  plant.friction = paper_friction();
  Mat<6> P = 2.0 * Mat<6>::Identity(), Z = Mat<6>::Identity();
  if (design != nullptr && !read_design(design, P, Z)) return 1;
  const Vec2 q_d(0.1, 0.3);
  Regulator<TwoLinkArm> reg(plant, P, Z, /*gamma=*/350.0, q_d, /*rho=*/1.45);

  // Linux delays a normal thread's timer wake-ups by up to 50 us ("timer slack") to batch them;
  // 1 ns asks for exact wake-ups (SCHED_FIFO threads have no slack anyway).
  prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  if (rt) {
    sched_param sp{};
    sp.sched_priority = 80;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) std::perror("sched_setscheduler(SCHED_FIFO) (continuing)");
    if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) std::perror("mlockall (continuing)");
  }

  const double T = 1.0 / rate;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(T));
  const long ticks = static_cast<long>(seconds * rate + 0.5);
  std::vector<double> late_us(static_cast<std::size_t>(ticks)), work_ns(late_us.size());

  // The "hardware": the true arm (+5 % on its inertia) integrated over each period.
  PlantT arm = plant;
  arm.arm.m11 *= 1.05;
  PlantT::State x = PlantT::State::Zero();
  x.head<2>() = -q_d;  // starts at q = 0
  const PlantT::State w = PlantT::State::Zero();
  Rk4<6> rk4;
  Vec2 tau = reg.torque(Vec2::Zero());

  long overruns = 0;
  auto deadline = Clock::now() + period;
  for (long k = 0; k < ticks; ++k) {
    std::this_thread::sleep_until(deadline);
    const auto woke = Clock::now();
    late_us[k] = std::chrono::duration<double, std::micro>(woke - deadline).count();

    const Vec2 y = q_d + x.head<2>();    // 1. read the encoders
    const Vec2 u = reg.step(y, T);       // 2. the regulator
    tau = reg.torque(u);                 // 3. command the drives
    const auto done = Clock::now();
    work_ns[k] = std::chrono::duration<double, std::nano>(done - woke).count();

    // (simulated arm: advance one period under the held torque; not part of the controller)
    rk4.step([&](const PlantT::State& s, PlantT::State& ds) { arm.rhs(q_d, s, tau, w, ds); }, x, T);

    deadline += period;
    const auto now = Clock::now();
    if (now > deadline) {  // overrun: skip the missed deadline(s), re-base on the clock
      ++overruns;
      while (deadline < now) deadline += period;
    }
  }

  auto pct = [](std::vector<double> v, double p) {
    std::sort(v.begin(), v.end());
    return v[static_cast<std::size_t>(p * (v.size() - 1))];
  };
  const long late50 = std::count_if(late_us.begin(), late_us.end(), [&](double v) { return v > 50.0; });
  const long late_period = std::count_if(late_us.begin(), late_us.end(), [&](double v) { return v > 1e6 * T; });
  std::printf("realtime_loop: %ld ticks at %.0f Hz (%.3g s)%s\n", ticks, rate, seconds, rt ? ", SCHED_FIFO requested" : "");
  std::printf("  wake-up latency [us]: median %.1f, p99 %.1f, max %.1f; > 50 us: %ld, > one period: %ld\n",
              pct(late_us, 0.5), pct(late_us, 0.99), pct(late_us, 1.0), late50, late_period);
  std::printf("  step(y, dt) + torque [ns]: median %.0f, p99 %.0f, max %.0f\n", pct(work_ns, 0.5),
              pct(work_ns, 0.99), pct(work_ns, 1.0));
  std::printf("  overruns (work ended after the next deadline): %ld\n", overruns);
  std::printf("  final q = (%+.4f, %+.4f), q_d = (%.1f, %.1f)\n", x[0] + q_d[0], x[1] + q_d[1], q_d[0], q_d[1]);
  return 0;
}
