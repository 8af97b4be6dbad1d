// Benchmark of a URDF arm's closed-loop step (-DNLHINF_PINOCCHIO=ON): the UR5 (example-robot-data)
// with Dahl friction on every joint, the plant's RK4 step plus the H∞ regulator's step (4 + 4 rhs
// evaluations, each with CRBA, nonLinearEffects and a Cholesky of M), next to Pinocchio's own
// aba measured in the same run. The target (issue #11): closed-loop step ≤ 12 × aba and ≤ 15 µs.
//
//   build/cpp/bench/bench_urdf [path/to/arm.urdf] [--quick]
//   build/cpp/bench/bench_urdf --realtime [...]     the 1 kHz loop of realtime_urdf.hpp
//
// Each figure is the median over repeats of the mean time of a block of calls (steady clock).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <pinocchio/algorithm/aba.hpp>

#include "nlhinf/arm/pinocchio_urdf.hpp"
#include "nlhinf/nlhinf.hpp"
#include "realtime_urdf.hpp"

namespace {

using namespace nlhinf;
using Arm = PinocchioArm;
using Dahl = DahlFriction<Dynamic>;
using P = Plant<Arm, Dahl>;

volatile double g_sink = 0.0;

template <class F>
double median_ns(F&& f, int calls, int repeats) {
  std::vector<double> t;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < calls; ++i) f();
    const auto t1 = std::chrono::steady_clock::now();
    t.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / calls);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i)
    if (std::strcmp(argv[i], "--realtime") == 0) return realtime::main(argc, argv);
  std::string path = NLHINF_UR5_URDF;
  bool quick = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--quick") == 0)
      quick = true;
    else
      path = argv[i];
  }
  if (path.empty()) {
    std::fprintf(stderr, "bench_urdf: no URDF given and example-robot-data's UR5 was not found at build time\n");
    return 2;
  }
  const int calls = quick ? 2000 : 20000, repeats = quick ? 5 : 15;
  const Arm arm = Arm::from_urdf(path, {}, {}, Eigen::Vector3d(0, 0, -9.81));
  const int n = arm.nv();
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(n);
  const P plant(arm, Dahl(2.0 * ones, 50.0 * ones, 5.0 * ones));
  const Eigen::VectorXd q_d = Eigen::VectorXd::LinSpaced(n, 0.4, -0.3);
  // A regulator of the right shape with small gains, so that the loop below stays finite and away
  // from denormals (the step's cost does not depend on P, Z otherwise).
  const Eigen::MatrixXd Pm = 0.1 * Eigen::MatrixXd::Identity(3 * n, 3 * n);
  const HinfRegulator<P> reg(plant, Pm, Pm, 100.0, q_d);

  const pinocchio::Model& model = arm.model();
  pinocchio::Data data(model);
  Eigen::VectorXd q = q_d, v = 0.3 * ones, tau = ones;
  const double aba = median_ns([&] { g_sink += pinocchio::aba(model, data, q, v, tau)[0]; }, calls, repeats);
  const double crba = median_ns([&] { g_sink += pinocchio::crba(model, data, q)(0, 0); }, calls, repeats);
  const double nle = median_ns([&] { g_sink += pinocchio::nonLinearEffects(model, data, q, v)[0]; }, calls, repeats);

  auto pd = plant.createData();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(3 * n), dx(3 * n), w = Eigen::VectorXd::Zero(3 * n);
  x.segment(n, n) = v;
  const double rhs = median_ns(
      [&] {
        plant.rhs(pd, q_d, x, tau, w, dx);
        g_sink += dx[n];
      },
      calls, repeats);
  const double plant_step = median_ns(
      [&] {
        Eigen::VectorXd& s = x;
        plant.step(pd, q_d, s, tau, w, 1e-6);  // a tiny dt keeps the state where it is
        g_sink += s[0];
      },
      calls, repeats);
  auto rd = reg.createData();
  Eigen::VectorXd y = q_d;
  const double reg_step = median_ns([&] { g_sink += reg.step(rd, y, 1e-6)[0]; }, calls, repeats);
  // the closed-loop step as the simulator runs it: controller, then plant (1 kHz), from a state
  // set back every 1000 steps (1 s) so the arm keeps moving and stays finite
  Eigen::VectorXd x_start = Eigen::VectorXd::Zero(3 * n), u(n);
  x_start.head(n).setConstant(-0.1);
  long k = 0;
  const double loop = median_ns(
      [&] {
        if (k++ % 1000 == 0) {
          x = x_start;
          reg.reset(rd, q_d);
        }
        y = q_d + x.head(n);
        u = reg.step(rd, y, 1e-3);
        plant.saturate(u);
        plant.step(pd, q_d, x, u, w, 1e-3);
        g_sink += x[0];
      },
      quick ? 1000 : 5000, repeats);

  std::printf("URDF arm: %s (%d joints), Pinocchio %s, Eigen %d.%d.%d\n", path.c_str(), n, PINOCCHIO_VERSION,
              EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION);
  std::printf("%-48s %10s\n", "what", "ns");
  std::printf("%-48s %10.0f\n", "pinocchio::aba", aba);
  std::printf("%-48s %10.0f\n", "pinocchio::crba", crba);
  std::printf("%-48s %10.0f\n", "pinocchio::nonLinearEffects", nle);
  std::printf("%-48s %10.0f\n", "plant rhs (nle + crba + Cholesky + M^-1)", rhs);
  std::printf("%-48s %10.0f\n", "plant step (RK4, Dahl)", plant_step);
  std::printf("%-48s %10.0f\n", "regulator step (RK4 of (33))", reg_step);
  std::printf("%-48s %10.0f\n", "closed-loop step (regulator + plant)", loop);
  std::printf("closed-loop step / aba = %.2f (target <= 12); %.2f us (target <= 15): %s\n", loop / aba, loop / 1000.0,
              (loop <= 12.0 * aba && loop <= 15000.0) ? "met" : "NOT met");
  return 0;
}
