// Classic fixed-step fourth-order Runge–Kutta with its stages preallocated (a data object: make
// it once, reuse it every step; nothing is allocated in step()).
#pragma once

#include "nlhinf/types.hpp"

namespace nlhinf {

template <int NX>
struct Rk4 {
  using State = Vec<NX>;
  State k1, k2, k3, k4, stage;

  explicit Rk4(int nx = NX == Dynamic ? 0 : NX) : k1(nx), k2(nx), k3(nx), k4(nx), stage(nx) {}

  // Advances x by dt for the autonomous rhs f(x, dx) (inputs held over the step).
  template <class Rhs>
  void step(const Rhs& f, State& x, double dt) {
    f(x, k1);
    stage.noalias() = x + (0.5 * dt) * k1;
    f(stage, k2);
    stage.noalias() = x + (0.5 * dt) * k2;
    f(stage, k3);
    stage.noalias() = x + dt * k3;
    f(stage, k4);
    x += (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
};

}  // namespace nlhinf
