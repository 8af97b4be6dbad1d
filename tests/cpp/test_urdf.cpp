// The URDF arm (arm/pinocchio.hpp) in the C++ core, without Python: built only with
// -DNLHINF_PINOCCHIO=ON. What is checked here is what Python cannot see: a plant step, a
// controller step and a whole closed loop allocate nothing — neither through operator new
// (allocation_counter.cpp) nor through malloc directly (Eigen's and Pinocchio's own buffers),
// counted by the malloc below — and the arm's results against the hand-written TwoLinkArm.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>

#include "allocation_counter.hpp"
#include "nlhinf/arm/pinocchio_urdf.hpp"
#include "nlhinf/control/adrc.hpp"
#include "nlhinf/nlhinf.hpp"

// Every malloc of the program (libpinocchio's included) goes through here.
namespace {
std::atomic<long> g_mallocs{0};
}
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void* malloc(std::size_t n) {
  ++g_mallocs;
  return __libc_malloc(n);
}
extern "C" void* realloc(void* p, std::size_t n) {
  ++g_mallocs;
  return __libc_realloc(p, n);
}

namespace {

using namespace nlhinf;
using Arm = PinocchioArm;
using DahlX = DahlFriction<Dynamic>;
using LuGreX = LuGreFriction<Dynamic>;

// Counts operator new and malloc while it lives.
struct CountAll {
  test::CountAllocations news;
  long mallocs = g_mallocs.load();
  long count() const { return news.count() + (g_mallocs.load() - mallocs); }
};

std::string two_link_path() { return std::string(NLHINF_TEST_DATA) + "/two_link_arm.urdf"; }

// The arm of the test: the UR5 of example-robot-data when it is installed, else the 2-link URDF.
Arm test_arm() {
  const std::string ur5 = NLHINF_UR5_URDF;
  if (!ur5.empty() && std::ifstream(ur5)) return Arm::from_urdf(ur5, {}, {}, Eigen::Vector3d(0, 0, -9.81));
  return Arm::from_urdf(two_link_path(), {}, {}, Eigen::Vector3d(0, 0, -9.81));
}

Eigen::VectorXd constant(int n, double v) { return Eigen::VectorXd::Constant(n, v); }

DahlX dahl(int n) { return DahlX(constant(n, 1.0), constant(n, 50.0), constant(n, 3.0)); }
LuGreX lugre(int n) {
  return LuGreX(constant(n, 1e4), constant(n, 10.0), constant(n, 1.0), constant(n, 2.0), constant(n, 2.5),
                constant(n, 0.01));
}

// A symmetric positive definite 3n×3n matrix (the test needs a regulator, not a good one).
Eigen::MatrixXd spd(int m, double scale) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(m, m);
  return scale * (A * A.transpose() / m + Eigen::MatrixXd::Identity(m, m));
}

TEST(UrdfArm, MatchesTheHandWrittenTwoLinkArm) {
  const Arm urdf = Arm::from_urdf(two_link_path(), {}, {}, Eigen::Vector3d(0, 0, -9.81));
  const double g = 9.81;  // the coefficients of tests/data/two_link_arm.urdf, derived by hand there
  const TwoLinkArm hand(0.2 + 8 * 0.0625 + 0.05 + 2.5 * 0.29, 0.15, 0.15, 0.25, 3.25 * g, 0.5 * g);
  auto du = urdf.createData();
  TwoLinkArm::Data dh;
  for (int k = 0; k < 20; ++k) {
    const Eigen::Vector2d q = Eigen::Vector2d::Random() * 3.0, v = Eigen::Vector2d::Random() * 2.0;
    const Eigen::VectorXd qx = q, vx = v;
    EXPECT_LE((urdf.mass(du, qx) - hand.mass(dh, q)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LE((urdf.coriolis(du, qx, vx) - hand.coriolis(dh, q, v)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LE((urdf.gravity(du, qx) - hand.gravity(dh, q)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LE((urdf.gravity_jacobian(du, qx) - hand.gravity_jacobian(dh, q)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LE((urdf.bias(du, qx, vx) - hand.bias(dh, q, v)).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(UrdfArm, ErrorsNameTheArgument) {
  try {
    Arm::from_urdf(two_link_path(), {"shoulder", "wrist"}, {}, Eigen::Vector3d(0, 0, -9.81));
    FAIL() << "no error";
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.name(), "joints");
  }
  try {
    Arm::from_urdf("/nonexistent.urdf", {}, {}, Eigen::Vector3d(0, 0, -9.81));
    FAIL() << "no error";
  } catch (const ArgumentError& e) {
    EXPECT_EQ(e.name(), "path");
  }
}

// dt: the plant step (the LuGre bristles of a light wrist need a short one, see docs/urdf_example.md).
template <class Friction>
void expect_no_allocation(const Friction& friction, double dt) {
  const Arm arm = test_arm();
  const int n = arm.nv();
  using P = Plant<Arm, Friction>;
  const P plant(arm, friction);
  const Eigen::VectorXd q_d = constant(n, 0.3);
  // (small gains: the state must stay finite for the count to mean the normal path)
  const HinfRegulator<P> reg(plant, spd(3 * n, 0.1), spd(3 * n, 0.1), 50.0, q_d);
  const PdGravity<Arm> pd(arm, q_d, constant(n, 100.0), constant(n, 10.0), constant(n, 0.01),
                          constant(n, std::numeric_limits<double>::infinity()));
  const Adrc<Arm> adrc(arm, q_d, constant(n, 200.0), constant(n, 20.0),
                       constant(n, std::numeric_limits<double>::infinity()));
  auto pdata = plant.createData();
  auto rdata = reg.createData();
  auto pddata = pd.createData();
  auto adata = adrc.createData();  // its first step discretizes the ESO: counted too
  Eigen::VectorXd x = Eigen::VectorXd::Zero(3 * n), w = Eigen::VectorXd::Zero(3 * n), y = q_d;
  Eigen::VectorXd tau(n);
  x.head(n).setConstant(-0.2);
  x.segment(n, n).setConstant(0.5);  // moving, so the friction slides
  {
    CountAll count;
    for (int k = 0; k < 100; ++k) {
      y = q_d + x.head(n);
      tau = reg.step(rdata, y, dt);
      plant.step(pdata, q_d, x, tau, w, dt);
      tau = pd.step(pddata, y, dt);
      tau = adrc.step(adata, y, dt);
    }
    EXPECT_EQ(count.count(), 0) << "a plant or controller step allocated";
  }
  EXPECT_TRUE(x.allFinite());
  // the whole closed loop through AnyController, as nlhinf.simulate runs it: its working vectors
  // (state; applied, computed and idle torque; control; measurement; disturbance: run-time sized
  // here) are made once at the start, so the count does not grow with the number of steps
  const AnyController<Dynamic> any(std::make_shared<const HinfRegulator<P>>(reg));
  auto cd = any.createData();
  auto run = [&](std::int64_t steps) {
    SimulationOptions opt;
    opt.dt = dt;
    opt.steps = steps;
    Trajectory<P> tr;
    tr.resize(opt.steps, n, any.state_size());
    const Eigen::VectorXd x0 = Eigen::VectorXd::Zero(3 * n);
    any.reset(cd, q_d);
    CountAll count;
    simulate_into(plant, pdata, any, cd, x0, opt, DisturbanceSignal{}, tr);
    return count.count();
  };
  const long short_run = run(100), long_run = run(1000);
  EXPECT_EQ(short_run, long_run) << "the closed loop allocates per step";
  EXPECT_LE(long_run, 7) << "more than the loop's seven working vectors";
}

TEST(UrdfArm, StepsAllocateNothingDahl) { expect_no_allocation(dahl(test_arm().nv()), 1e-3); }
TEST(UrdfArm, StepsAllocateNothingLuGre) { expect_no_allocation(lugre(test_arm().nv()), 1e-4); }

}  // namespace
