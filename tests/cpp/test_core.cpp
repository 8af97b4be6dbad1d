// Tests of the C++ core without Python: physics identities, allocation-free hot path, divergence.
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <new>
#include <string>

#include "nlhinf/nlhinf.hpp"
#include "harness.hpp"


namespace {

using test::expect;
using test::spd;

using namespace nlhinf;
using PlantT = Plant<TwoLinkArm>;
using RegulatorT = Regulator<TwoLinkArm>;

PlantT paper_plant() {
  PlantT p;
  p.friction = paper_friction();
  return p;
}

void test_mass_is_spd_and_christoffel() {
  const PlantT p = paper_plant();
  const double h = 1e-6;
  for (double q2 = -3.0; q2 <= 3.0; q2 += 0.5) {
    const Vec2 q(0.3, q2), v(0.7, -1.1);
    const Mat2 M = p.arm.mass(q);
    expect((M - M.transpose()).norm() == 0.0, "M symmetric");
    expect(M(0, 0) > 0 && M.determinant() > 0, "M positive definite at q2=" + std::to_string(q2));
    // Ṁ along q̇ by central differences; Ṁ − 2C must be skew-symmetric.
    const Mat2 Mdot = (p.arm.mass(q + h * v) - p.arm.mass(q - h * v)) / (2 * h);
    const Mat2 N = Mdot - 2.0 * p.arm.coriolis(q, v);
    expect((N + N.transpose()).norm() < 1e-8, "Mdot - 2C skew-symmetric at q2=" + std::to_string(q2));
    // ∂G/∂q against central differences.
    Mat2 K;
    for (int j = 0; j < 2; ++j) {
      Vec2 dq = Vec2::Zero();
      dq[j] = h;
      K.col(j) = (p.arm.gravity(q + dq) - p.arm.gravity(q - dq)) / (2 * h);
    }
    expect((K - p.arm.gravity_jacobian(q)).norm() < 1e-6, "dG/dq matches finite differences");
  }
}

void test_unforced_plant_loses_energy() {
  const PlantT p = paper_plant();
  const Vec2 q_d(0.1, 0.3), zero2 = Vec2::Zero();
  const Vec<6> w = Vec<6>::Zero();
  PlantT::State x;
  x << 0.5, -0.4, 0.8, -1.5, 0.2, -0.1;
  Rk4<6> rk4;
  double E = p.stored_energy(q_d, x);
  bool never_gains = true;
  for (int k = 0; k < 5000; ++k) {
    rk4.step([&](const PlantT::State& s, PlantT::State& ds) { p.rhs(q_d, s, zero2, w, ds); }, x, 1e-3);
    const double E_next = p.stored_energy(q_d, x);
    never_gains = never_gains && E_next <= E + 1e-10;
    E = E_next;
  }
  expect(never_gains, "unforced plant never gains stored energy");
}

void test_regulator_equilibrium() {
  const PlantT p = paper_plant();
  const Vec2 q_d(0.1, 0.3);
  RegulatorT reg(p, spd(3.0, 0.1), spd(2.0, 0.2), 350.0, q_d, 1.45);
  PlantT::State dxi;
  reg.rhs(PlantT::State::Zero(), q_d, dxi);
  expect(dxi.norm() == 0.0, "xi = 0, y = q_d is an equilibrium of (33)");
  expect(reg.control(PlantT::State::Zero()).norm() == 0.0, "u(0) = 0");
  expect((reg.torque(Vec2::Zero()) - p.arm.gravity(q_d)).norm() == 0.0, "tau = G(q_d) + u");
}

void test_no_heap_allocation_in_hot_path() {
  const PlantT p = paper_plant();
  const Vec2 q_d(0.1, 0.3);
  RegulatorT reg(p, spd(3.0, 0.1), spd(2.0, 0.2), 350.0, q_d, 1.45);
  SimulationOptions opt;
  opt.steps = 2000;
  opt.control_every = 2;
  Trajectory<TwoLinkArm> tr;
  tr.resize(opt.steps);
  PlantT::State x0 = PlantT::State::Zero();
  x0.head<2>() = -q_d;
  const double w[6] = {0.1, 0.1, 0.1, 0.1, 0.1, 0.1};
  DisturbanceSignal signal{w, 1};

  const long before = g_allocations.load();
  Eigen::internal::set_is_malloc_allowed(false);
  Vec2 u = Vec2::Zero();
  for (int k = 0; k < 1000; ++k) u += reg.step(Vec2(0.01 * k, 0.2), 1e-3);
  reg.reset();
  simulate_into(p, reg, x0, opt, signal, tr);
  Eigen::internal::set_is_malloc_allowed(true);
  const long seen = g_allocations.load() - before;
  expect(seen == 0, "no heap allocation in step() or simulate_into() (" + std::to_string(seen) + " seen)");
  expect(std::isfinite(u.sum()) && std::isfinite(tr.x.sum()), "hot path results finite");
}

void test_divergence_is_reported() {
  const PlantT p = paper_plant();
  const Vec2 q_d(0.1, 0.3);
  // A destabilising "design": negative P makes u push away from q_d.
  RegulatorT reg(p, -50.0 * Mat<6>::Identity(), 5.0 * Mat<6>::Identity(), 350.0, q_d, 1.45);
  SimulationOptions opt;
  opt.steps = 20000;
  opt.state_bound = 10.0;
  Trajectory<TwoLinkArm> tr;
  tr.resize(opt.steps);
  PlantT::State x0 = PlantT::State::Zero();
  x0[0] = 0.05;
  bool thrown = false;
  try {
    simulate_into(p, reg, x0, opt, DisturbanceSignal{}, tr);
  } catch (const DivergenceError& err) {
    std::printf("  (expected) %s\n", err.what());
    thrown = err.time() > 0.0 && err.last_state().size() == 12 && !err.component().empty();
    for (double s : err.last_state()) thrown = thrown && std::abs(s) <= opt.state_bound;
  }
  expect(thrown, "a diverging run throws DivergenceError with time, component and last state");
}

}  // namespace

int main() {
  test_mass_is_spd_and_christoffel();
  test_unforced_plant_loses_energy();
  test_regulator_equilibrium();
  test_no_heap_allocation_in_hot_path();
  test_divergence_is_reported();
  return test::finish();
}
