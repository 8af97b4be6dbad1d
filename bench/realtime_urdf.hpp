// A 1 kHz real-time loop for a URDF arm (-DNLHINF_PINOCCHIO=ON): the UR5 of example-robot-data
// (or any URDF), Pinocchio's dynamics in the C++ core, the H∞ regulator (or PD + gravity) stepped
// once per tick against a simulated arm standing in for the robot.
//
//   bench_urdf --realtime [--seconds 2] [--rate 1000] [--design ur5_design.txt] [--urdf arm.urdf]
//
// (a mode of bench_urdf, so that one Pinocchio translation unit fewer is compiled)
//
// The design file (written by examples/ur5_regulation.py --design-out FILE) holds, separated by
// white space: n, γ, q_d (n numbers), P (3n × 3n, row by row), Z (3n × 3n); the plant's Dahl
// friction is the example's. Without a design the loop runs PD + gravity to q_d = 0.3 rad.
//
// Each tick k at deadline t_k = t_0 + k·T: read y = q (the simulated encoders), τ = step(y, T),
// apply τ (here: one RK4 step of the simulated arm), sleep_until(t_{k+1}). Nothing in the loop
// allocates, locks or does I/O (the controller and plant data are made before it). It reports the
// wake-up latency, the compute time of the controller step and of the whole tick, and overruns.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <thread>
#include <vector>

#include <sys/prctl.h>

#include "nlhinf/arm/pinocchio_urdf.hpp"
#include "nlhinf/nlhinf.hpp"

namespace realtime {

using namespace nlhinf;
using Arm = PinocchioArm;
using Dahl = DahlFriction<Dynamic>;
using P = Plant<Arm, Dahl>;

struct Design {
  double gamma = 0.0;
  Eigen::VectorXd q_d;
  Eigen::MatrixXd P, Z;
};

bool read_design(const char* path, int n, Design& d) {
  std::ifstream in(path);
  int file_n = 0;
  if (!(in >> file_n >> d.gamma) || file_n != n) {
    std::fprintf(stderr, "%s: not a design for %d joints\n", path, n);
    return false;
  }
  d.q_d.resize(n);
  d.P.resize(3 * n, 3 * n);
  d.Z.resize(3 * n, 3 * n);
  for (int i = 0; i < n; ++i) in >> d.q_d[i];
  for (auto* M : {&d.P, &d.Z})
    for (int i = 0; i < 3 * n; ++i)
      for (int j = 0; j < 3 * n; ++j) in >> (*M)(i, j);
  if (!in) std::fprintf(stderr, "%s: too few numbers\n", path);
  return static_cast<bool>(in);
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

inline int main(int argc, char** argv) {
  using Clock = std::chrono::steady_clock;
  double seconds = 2.0, rate = 1000.0;
  const char* design_path = nullptr;
  std::string urdf = NLHINF_UR5_URDF;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--realtime") == 0) continue;
    if (std::strcmp(argv[i], "--seconds") == 0 && i + 1 < argc)
      seconds = std::atof(argv[++i]);
    else if (std::strcmp(argv[i], "--rate") == 0 && i + 1 < argc)
      rate = std::atof(argv[++i]);
    else if (std::strcmp(argv[i], "--design") == 0 && i + 1 < argc)
      design_path = argv[++i];
    else if (std::strcmp(argv[i], "--urdf") == 0 && i + 1 < argc)
      urdf = argv[++i];
    else {
      std::fprintf(stderr, "usage: bench_urdf --realtime [--seconds S] [--rate HZ] [--design FILE] [--urdf FILE]\n");
      return 2;
    }
  }
  if (!(seconds > 0.0) || !(rate > 0.0) || urdf.empty()) {
    std::fprintf(stderr, "--seconds and --rate must be > 0 and a URDF must be given (--urdf)\n");
    return 2;
  }
  try {
    const Arm arm = Arm::from_urdf(urdf, {}, {}, Eigen::Vector3d(0, 0, -9.81));
    const int n = arm.nv();
    Eigen::VectorXd fv(n), sigma1(n), fc(n);  // examples/ur5_regulation.py's friction for 6 joints
    for (int i = 0; i < n; ++i) {
      const bool big = i < 3;
      fv[i] = big ? (i == 2 ? 1.5 : 2.0) : 0.5;
      sigma1[i] = big ? 50.0 : 20.0;
      fc[i] = big ? (i == 2 ? 3.0 : 5.0) : 1.0;
    }
    const P plant(arm, Dahl(fv, sigma1, fc), arm.effort_limit());
    Design d;
    std::unique_ptr<AnyController<Dynamic>> ctrl;
    if (design_path != nullptr) {
      if (!read_design(design_path, n, d)) return 1;
      ctrl = std::make_unique<AnyController<Dynamic>>(
          std::make_shared<const HinfRegulator<P>>(plant, d.P, d.Z, d.gamma, d.q_d));
    } else {
      d.q_d = Eigen::VectorXd::Constant(n, 0.3);
      const Eigen::VectorXd inf = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
      ctrl = std::make_unique<AnyController<Dynamic>>(std::make_shared<const PdGravity<Arm>>(
          arm, d.q_d, Eigen::VectorXd::Constant(n, 300.0), Eigen::VectorXd::Constant(n, 30.0),
          Eigen::VectorXd::Constant(n, 0.005), inf));
    }
    const double T = 1.0 / rate;
    const long ticks = static_cast<long>(seconds * rate);
    auto pd = plant.createData();
    auto cd = ctrl->createData();
    Eigen::VectorXd x = Eigen::VectorXd::Zero(3 * n), w = Eigen::VectorXd::Zero(3 * n), y(n), tau(n);
    x.head(n) = -d.q_d;  // start at the zero configuration
    ctrl->reset(cd, Eigen::VectorXd::Zero(n));
    std::vector<double> late(static_cast<std::size_t>(ticks)), step_us(static_cast<std::size_t>(ticks)),
        tick_us(static_cast<std::size_t>(ticks));
    long overruns = 0;
    prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0);
    const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(T));
    auto deadline = Clock::now() + period;
    for (long k = 0; k < ticks; ++k) {
      std::this_thread::sleep_until(deadline);
      const auto t0 = Clock::now();
      y = d.q_d + x.head(n);       // 1. read the encoders
      tau = ctrl->step(cd, y, T);  // 2. the controller
      const auto t1 = Clock::now();
      plant.saturate(tau);
      plant.step(pd, d.q_d, x, tau, w, T);  // 3. "apply" τ: the simulated arm moves one period
      const auto t2 = Clock::now();
      late[static_cast<std::size_t>(k)] = std::chrono::duration<double, std::micro>(t0 - deadline).count();
      step_us[static_cast<std::size_t>(k)] = std::chrono::duration<double, std::micro>(t1 - t0).count();
      tick_us[static_cast<std::size_t>(k)] = std::chrono::duration<double, std::micro>(t2 - t0).count();
      deadline += period;
      if (t2 > deadline) {  // overran the next deadline: re-base rather than catch up in a burst
        ++overruns;
        deadline = t2 + period;
      }
    }
    std::printf("%s: %d joints, %s, %.0f Hz for %.3g s (%ld ticks)\n", urdf.c_str(), n,
                design_path ? "H-infinity regulator" : "PD + gravity", rate, seconds, ticks);
    std::printf("%-34s %9s %9s %9s\n", "", "p50", "p99", "max");
    std::printf("%-34s %9.2f %9.2f %9.2f\n", "wake-up latency [us]", percentile(late, 0.5), percentile(late, 0.99),
                percentile(late, 1.0));
    std::printf("%-34s %9.2f %9.2f %9.2f\n", "controller step [us]", percentile(step_us, 0.5),
                percentile(step_us, 0.99), percentile(step_us, 1.0));
    std::printf("%-34s %9.2f %9.2f %9.2f\n", "tick: controller + arm [us]", percentile(tick_us, 0.5),
                percentile(tick_us, 0.99), percentile(tick_us, 1.0));
    std::printf("overruns: %ld;  max |q - q_d| at the end: %.4g rad\n", overruns, x.head(n).cwiseAbs().maxCoeff());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_urdf --realtime: %s\n", e.what());
    return 1;
  }
}

}  // namespace realtime
