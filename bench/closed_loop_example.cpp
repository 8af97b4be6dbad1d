// A closed loop of the paper's arm and the H∞ regulator, in plain C++ (no Python).
//
// P and Z are read from a file of 72 numbers (P row by row, then Z), as written by
// `nlhinf synthesize --format txt`; without a file a placeholder SPD pair is used so the
// program still shows the API.
#include <cstdio>

#include "nlhinf/nlhinf.hpp"
#include "design_file.hpp"

int main(int argc, char** argv) {
  using namespace nlhinf;
  using PlantT = Plant<TwoLinkArm>;
  PlantT plant;                       // the paper's arm (default coefficients)
  plant.friction = paper_friction();  // fv = diag(1, 1.2), σ1 = I, FC = diag(5, 1)

  Mat<6> P = 2.0 * Mat<6>::Identity(), Z = Mat<6>::Identity();
  if (argc > 1 && !read_design(argv[1], P, Z)) return 1;
  const Vec2 q_d(0.1, 0.3);
  Regulator<TwoLinkArm> reg(plant, P, Z, /*gamma=*/350.0, q_d, /*rho=*/1.45);

  SimulationOptions opt;
  opt.dt = 1e-3;
  opt.steps = 20000;  // 20 s
  Trajectory<TwoLinkArm> tr;
  tr.resize(opt.steps);
  PlantT::State x0 = PlantT::State::Zero();
  x0.head<2>() = -q_d;  // start at q = 0: e = q − q_d = −q_d
  simulate_into(plant, reg, x0, opt, DisturbanceSignal{}, tr);

  for (std::int64_t k = 0; k <= opt.steps; k += 2000) {
    std::printf("t = %5.1f s  q = (%+.4f, %+.4f)  tau = (%+8.3f, %+8.3f)\n", tr.t[k],
                tr.x(k, 0) + q_d[0], tr.x(k, 1) + q_d[1], tr.tau(k, 0), tr.tau(k, 1));
  }
  return 0;
}
