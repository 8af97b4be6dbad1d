// Eigen aliases used throughout the core. Sizes are compile-time where the arm is fixed (the
// paper's two joints) and Eigen::Dynamic where it is known only at run time (URDF arms).
#pragma once

#include <Eigen/Dense>

namespace nlhinf {

constexpr int Dynamic = Eigen::Dynamic;

template <int N>
using Vec = Eigen::Matrix<double, N, 1>;

template <int R, int C = R>
using Mat = Eigen::Matrix<double, R, C>;

using Vec2 = Vec<2>;
using Mat2 = Mat<2>;

// k·n for a compile-time size n that may be Dynamic.
constexpr int times(int k, int n) { return n == Dynamic ? Dynamic : k * n; }

}  // namespace nlhinf
