// The paper's 2-DOF arm in the vertical plane (formulation §1, paper §3.3).
//
//   M(q)    = [[m11 + 2 b cos q2, m12 + b cos q2], [m12 + b cos q2, m22]]
//   C(q,q̇) = b sin q2 [[−q̇2, −(q̇1 + q̇2)], [q̇1, 0]]     (Christoffel matrix of M)
//   G(q)    = [g1 sin q1 + g2 sin(q1 + q2), g2 sin(q1 + q2)]
//
// Any other arm model used with Plant/Regulator provides the same members with its own dof.
#pragma once

#include <cmath>

#include "nlhinf/types.hpp"

namespace nlhinf {

struct TwoLinkArm {
  static constexpr int dof = 2;

  // Paper's values by default.
  double m11 = 8.77;
  double m12 = 0.76;
  double m22 = 0.62;
  double b = 0.51;
  double g1 = 74.48;
  double g2 = 6.174;

  // Inertia matrix M(q), 2×2, symmetric positive definite.
  Mat2 mass(const Vec2& q) const {
    const double c2 = std::cos(q[1]);
    Mat2 M;
    M << m11 + 2.0 * b * c2, m12 + b * c2,
         m12 + b * c2,       m22;
    return M;
  }

  // Coriolis/centrifugal matrix C(q, q̇), 2×2, with Ṁ − 2C skew-symmetric.
  Mat2 coriolis(const Vec2& q, const Vec2& v) const {
    const double h = b * std::sin(q[1]);
    Mat2 C;
    C << -h * v[1], -h * (v[0] + v[1]),
          h * v[0],  0.0;
    return C;
  }

  // Gravity torque G(q), 2×1.
  Vec2 gravity(const Vec2& q) const {
    const double s12 = g2 * std::sin(q[0] + q[1]);
    return Vec2(g1 * std::sin(q[0]) + s12, s12);
  }

  // ∂G/∂q (q), 2×2 (symmetric: G is the gradient of the potential).
  Mat2 gravity_jacobian(const Vec2& q) const {
    const double c12 = g2 * std::cos(q[0] + q[1]);
    Mat2 K;
    K << g1 * std::cos(q[0]) + c12, c12,
         c12,                       c12;
    return K;
  }

  // Potential energy U(q) with ∂U/∂q = G(q).
  double potential_energy(const Vec2& q) const {
    return -g1 * std::cos(q[0]) - g2 * std::cos(q[0] + q[1]);
  }
};

}  // namespace nlhinf
