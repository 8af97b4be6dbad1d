// Classic fixed-step fourth-order Runge–Kutta with preallocated stages.
#pragma once

#include "nlhinf/types.hpp"

namespace nlhinf {

template <int NX>
struct Rk4 {
  using State = Vec<NX>;
  State k1, k2, k3, k4, stage;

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
