// Real-time use of the regulator: a 1 kHz control loop paced by sleep_until, in plain C++.
//
//   realtime_loop [--seconds 2] [--rate 1000] [--rt] [--fault-at K] [--design=FILE | design.txt]
//
// Each tick k at deadline t_k = t_0 + k·T:
//   1. read the measurement y (here: from a simulated arm standing in for the encoders),
//   2. τ = checked_step(reg, data, saved, y, T, bound)
//                               — the absolute torque τ_k = G(q_d) + u(ξ_k) to hold until t_{k+1};
//                                 ξ advances by one RK4 step of T. The checked form of
//                                 reg.step(data, y, T) (control/controller.hpp): it refuses a
//                                 measurement that is not finite or beyond ±bound and undoes a step
//                                 whose torque is not finite or whose state leaves ±bound, throwing
//                                 ControllerFault with the state as before the call,
//   3. write τ to the drives    — here: held on the simulated arm for one period,
//   4. sleep_until(t_{k+1}).
// Nothing in the loop allocates, locks or does I/O; statistics are kept in a preallocated array
// and printed after the loop. It reports the wake-up latency (how late each tick started), the
// compute time of the checked step, and overruns (a tick whose work ended after the next
// deadline: the loop then re-bases on the clock instead of trying to catch up with a burst of
// ticks). Model/Data: the regulator object is constant; its state and workspace live in `data`
// (createData() allocates nothing afterwards), and `saved` (the state before a step, for the
// undo) is made once here, so the step allocates nothing either.
//
// On a ControllerFault a real controller must not pass anything non-finite to the motors: it
// switches to its safe action (brake, safe torque off, or a supervisor's fallback). This example
// holds the equilibrium torque G(q_d) as a stand-in for that action and counts the faults;
// --fault-at K makes the encoder reading of tick K NaN (a broken sensor) to show the path.
// Throwing allocates (the exception and its message): that is the exit path to the safe action,
// not the normal tick.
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
#include <limits>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>

#include "design_file.hpp"
#include "nlhinf/nlhinf.hpp"

int main(int argc, char** argv) {
  using namespace nlhinf;
  using Clock = std::chrono::steady_clock;
  using PlantT = Plant<TwoLinkArm, DahlFriction<2>>;
  double seconds = 2.0, rate = 1000.0;
  bool rt = false;
  long fault_at = -1;
  const char* design = nullptr;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc)
      seconds = std::atof(argv[++i]);
    else if (std::strcmp(argv[i], "--rate") == 0 && i + 1 < argc)
      rate = std::atof(argv[++i]);
    else if (std::strcmp(argv[i], "--rt") == 0)
      rt = true;
    else if (std::strcmp(argv[i], "--fault-at") == 0 && i + 1 < argc)
      fault_at = std::atol(argv[++i]);
    else if (std::strncmp(argv[i], "--design=", 9) == 0)
      design = argv[i] + 9;
    else if (std::strcmp(argv[i], "--design") == 0 && i + 1 < argc)
      design = argv[++i];
    else if (argv[i][0] == '-') {
      std::fprintf(stderr,
                   "unknown option %s\nusage: realtime_loop [--seconds S] [--rate HZ] [--rt] [--fault-at K] "
                   "[--design=FILE | FILE]\n",
                   argv[i]);
      return 2;
    } else
      design = argv[i];
  }
  if (!(seconds > 0.0) || !(rate > 0.0)) {
    std::fprintf(stderr, "--seconds and --rate must be > 0\n");
    return 2;
  }

  const PlantT nominal(TwoLinkArm(), paper_friction());  // the regulator's model of the arm
  Mat<6> P = 2.0 * Mat<6>::Identity(), Z = Mat<6>::Identity();
  if (design != nullptr && !read_design(design, P, Z)) return 1;
  const Vec2 q_d(0.1, 0.3);
  const double bound = 1e6;  // |y| and |ξ_i| beyond this are faults
  std::optional<HinfRegulator<PlantT>> made;
  try {
    made.emplace(nominal, P, Z, /*gamma=*/350.0, q_d);
  } catch (const ArgumentError& e) {
    std::fprintf(stderr, "realtime_loop: %s\n", e.what());
    return 1;
  }
  const HinfRegulator<PlantT>& reg = *made;
  auto data = reg.createData();             // the regulator's state ξ and workspace
  Eigen::VectorXd saved(reg.state_size());  // checked_step's undo buffer, made once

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

  // The "hardware": the true arm (+5 % on its inertia m11) stepped over each period.
  const TwoLinkArm a = nominal.arm();
  const PlantT arm(TwoLinkArm(a.m11() * 1.05, a.m12(), a.m22(), a.b(), a.g1(), a.g2()), paper_friction());
  auto arm_data = arm.createData();
  PlantT::State x = PlantT::State::Zero();
  x.head<2>() = -q_d;  // starts at q = 0
  const PlantT::Disturbance w = PlantT::Disturbance::Zero();
  const Vec2 safe_torque = reg.equilibrium_torque();  // stand-in for the safe action on a fault
  reg.reset(data, q_d + x.head<2>());                 // start at the first measurement
  Vec2 tau = safe_torque;

  long overruns = 0, faults = 0, first_fault = -1;
  std::string first_fault_what;
  auto deadline = Clock::now() + period;
  for (long k = 0; k < ticks; ++k) {
    std::this_thread::sleep_until(deadline);
    const auto woke = Clock::now();
    late_us[k] = std::chrono::duration<double, std::micro>(woke - deadline).count();

    Vec2 y = q_d + x.head<2>();                                          // 1. read the encoders
    if (k == fault_at) y[0] = std::numeric_limits<double>::quiet_NaN();  // (--fault-at: a broken sensor)
    try {
      tau = checked_step(reg, data, saved, y, T, bound);  // 2. the regulator: τ, then ξ advanced
    } catch (const ControllerFault& e) {
      tau = safe_torque;  //    the safe action (state ξ is as before the call)
      if (faults++ == 0) {
        first_fault = k;
        first_fault_what = e.what();
      }
    }
    // 3. command the drives with tau (here: the simulated arm below)
    const auto done = Clock::now();
    work_ns[k] = std::chrono::duration<double, std::nano>(done - woke).count();

    // (simulated arm: advance one period under the held torque; not part of the controller)
    arm.step(arm_data, q_d, x, tau, w, T);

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
  std::printf("realtime_loop: %ld ticks at %.0f Hz (%.3g s)%s\n", ticks, rate, seconds,
              rt ? ", SCHED_FIFO requested" : "");
  std::printf("  wake-up latency [us]: median %.1f, p99 %.1f, max %.1f; > 50 us: %ld, > one period: %ld\n",
              pct(late_us, 0.5), pct(late_us, 0.99), pct(late_us, 1.0), late50, late_period);
  std::printf("  checked_step(y, dt) [ns]: median %.0f, p99 %.0f, max %.0f\n", pct(work_ns, 0.5), pct(work_ns, 0.99),
              pct(work_ns, 1.0));
  std::printf("  overruns (work ended after the next deadline): %ld\n", overruns);
  if (faults > 0)
    std::printf("  controller faults: %ld (safe torque held); first at tick %ld: %s\n", faults, first_fault,
                first_fault_what.c_str());
  else
    std::printf("  controller faults: 0\n");
  std::printf("  final q = (%+.4f, %+.4f), q_d = (%.1f, %.1f)\n", x[0] + q_d[0], x[1] + q_d[1], q_d[0], q_d[1]);
  return 0;
}
