// Fixed-size Eigen aliases used throughout the core.
#pragma once

#include <Eigen/Dense>

namespace nlhinf {

template <int N>
using Vec = Eigen::Matrix<double, N, 1>;

template <int R, int C = R>
using Mat = Eigen::Matrix<double, R, C>;

using Vec2 = Vec<2>;
using Mat2 = Mat<2>;

}  // namespace nlhinf
