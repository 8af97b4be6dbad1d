// A closed loop of the paper's arm and the H∞ regulator, in plain C++ (no Python).
//
//   closed_loop_example [design.txt]
//
// P and Z are read from a file of 72 numbers (P row by row, then Z), as written by
// `nlhinf synthesize --format txt`; without a file a placeholder SPD pair is used so the
// program still shows the API.
//
// The core's pattern (Model/Data, as in Pinocchio): a plant or controller object is a constant
// model; everything a computation writes lives in a Data made by createData(). A controller's
// step(data, y, dt) returns the absolute torque τ to hold for dt from the measured absolute
// position y, then advances its state.
#include <cstdio>

#include "design_file.hpp"
#include "nlhinf/nlhinf.hpp"

int main(int argc, char** argv) {
  using namespace nlhinf;
  using PlantT = Plant<TwoLinkArm, DahlFriction<2>>;
  const PlantT plant(TwoLinkArm(), paper_friction());  // the paper's arm; fv = diag(1, 1.2), σ1 = I, FC = diag(5, 1)

  Mat<6> P = 2.0 * Mat<6>::Identity(), Z = Mat<6>::Identity();
  if (argc > 1 && !read_design(argv[1], P, Z)) return 1;
  const Vec2 q_d(0.1, 0.3);
  try {
    // The regulator's model: the nominal plant (here the same as the simulated one), P, Z, γ, q_d.
    const HinfRegulator<PlantT> reg(plant, P, Z, /*gamma=*/350.0, q_d);

    SimulationOptions opt;
    opt.dt = 1e-3;
    opt.steps = 20000;  // 20 s
    Trajectory<PlantT> tr;
    tr.resize(opt.steps, plant.nv(), reg.state_size());  // all memory up front: simulate_into allocates nothing
    PlantT::State x0 = PlantT::State::Zero();
    x0.head<2>() = -q_d;  // start at q = 0: e = q − q_d = −q_d

    auto plant_data = plant.createData();
    auto reg_data = reg.createData();
    reg.reset(reg_data, q_d + x0.head<2>());  // the first measurement (ξ(0) = 0 for the H∞ regulator)
    simulate_into(plant, plant_data, reg, reg_data, x0, opt, DisturbanceSignal{}, tr);

    for (std::int64_t k = 0; k <= opt.steps; k += 2000) {
      std::printf("t = %5.1f s  q = (%+.4f, %+.4f)  tau = (%+8.3f, %+8.3f)\n", tr.t[k], tr.x(k, 0) + q_d[0],
                  tr.x(k, 1) + q_d[1], tr.tau(k, 0), tr.tau(k, 1));
    }
  } catch (const ArgumentError& e) {  // e.g. a P or Z that is not symmetric
    std::fprintf(stderr, "closed_loop_example: %s\n", e.what());
    return 1;
  } catch (const DivergenceError& e) {
    std::fprintf(stderr, "closed_loop_example: %s\n", e.what());
    return 1;
  }
  return 0;
}
