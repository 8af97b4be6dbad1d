// The paper's 2-DOF arm in the vertical plane (formulation §1, paper (22)): the first arm model.
//
//   M(q)    = [[m11 + 2 b cos q2, m12 + b cos q2], [m12 + b cos q2, m22]]
//   C(q,q̇) = b sin q2 [[−q̇2, −(q̇1 + q̇2)], [q̇1, 0]]     (Christoffel matrix of M)
//   G(q)    = [g1 sin q1 + g2 sin(q1 + q2), g2 sin(q1 + q2)]
//
// The arm concept (what Plant and the controllers use), Model/Data in Pinocchio's sense: the arm
// is a constant model, and every result is written into an Arm::Data made by createData():
//   static constexpr int dof;                      joints at compile time (Dynamic: run time)
//   int nv() const;                                joints at run time
//   Data createData() const;
//   const JointMat& mass(Data&, q) const;          M(q), n×n
//   const JointVec& bias(Data&, q, v) const;       C(q, q̇) q̇ + G(q), n×1
//   const JointVec& gravity(Data&, q) const;       G(q), n×1
//   const JointMat& coriolis(Data&, q, v) const;   C(q, q̇), n×n, Ṁ − 2C skew-symmetric
//   const JointMat& gravity_jacobian(Data&, q) const;   ∂G/∂q, n×n
//   double potential_energy(Data&, q) const;       U(q) with ∂U/∂q = G
//
// Note: the paper's arm is not a rigid serial chain (its constant part of M12, 0.76, exceeds
// M22, 0.62); the equations are used as printed.
#pragma once

#include <cmath>
#include <string>
#include <utility>

#include "nlhinf/check.hpp"
#include "nlhinf/types.hpp"

namespace nlhinf {

class TwoLinkArm {
 public:
  static constexpr int dof = 2;
  using JointVec = Vec2;
  using JointMat = Mat2;

  struct Data {
    Mat2 M = Mat2::Zero(), C = Mat2::Zero(), dG = Mat2::Zero();
    Vec2 G = Vec2::Zero(), bias = Vec2::Zero();
  };

  // The paper's values.
  TwoLinkArm() = default;
  // Throws ArgumentError unless M(q) is positive definite for every q and g1, g2 are finite.
  TwoLinkArm(double m11, double m12, double m22, double b, double g1, double g2)
      : m11_(m11), m12_(m12), m22_(m22), b_(b), g1_(g1), g2_(g2) {
    for (const auto& [v, name] : {std::pair{m11, "m11"}, {m12, "m12"}, {m22, "m22"}, {b, "b"}, {g1, "g1"}, {g2, "g2"}})
      check::finite(v, name);
    check::positive(m11, "m11");
    check::positive(m22, "m22");
    // det M(q) is a concave quadratic in cos q2, so it is smallest at cos q2 = ±1: checking both
    // ends covers every q, hence q_d and every state along a run.
    for (double c : {-1.0, 1.0}) {
      const double a11 = m11 + 2.0 * b * c, a12 = m12 + b * c;
      if (!(a11 > 0.0 && a11 * m22 - a12 * a12 > 0.0))
        check::fail(
            "arm",
            "(m11=" + check::show(m11) + ", m12=" + check::show(m12) + ", m22=" + check::show(m22) +
                ", b=" + check::show(b) + ")",
            std::string("M(q) must be positive definite for all q; fails at cos q2 = ") + (c > 0 ? "+1" : "-1"));
    }
  }

  int nv() const { return dof; }
  Data createData() const { return Data{}; }

  const Mat2& mass(Data& d, const Vec2& q) const {
    const double c2 = std::cos(q[1]);
    d.M << m11_ + 2.0 * b_ * c2, m12_ + b_ * c2, m12_ + b_ * c2, m22_;
    return d.M;
  }

  const Mat2& coriolis(Data& d, const Vec2& q, const Vec2& v) const {
    const double h = b_ * std::sin(q[1]);
    d.C << -h * v[1], -h * (v[0] + v[1]), h * v[0], 0.0;
    return d.C;
  }

  const Vec2& gravity(Data& d, const Vec2& q) const {
    const double s12 = g2_ * std::sin(q[0] + q[1]);
    d.G << g1_ * std::sin(q[0]) + s12, s12;
    return d.G;
  }

  // C(q, q̇) q̇ + G(q) written out, without storing C and G (it runs at every RK4 stage): the
  // products of C q̇ in the order of coriolis(), C22 = 0 left out.
  const Vec2& bias(Data& d, const Vec2& q, const Vec2& v) const {
    const double h = b_ * std::sin(q[1]);
    const double s12 = g2_ * std::sin(q[0] + q[1]);
    d.bias << ((-h * v[1]) * v[0] + (-h * (v[0] + v[1])) * v[1]) + (g1_ * std::sin(q[0]) + s12),
        (h * v[0]) * v[0] + s12;
    return d.bias;
  }

  const Mat2& gravity_jacobian(Data& d, const Vec2& q) const {
    const double c12 = g2_ * std::cos(q[0] + q[1]);
    d.dG << g1_ * std::cos(q[0]) + c12, c12, c12, c12;
    return d.dG;
  }

  double potential_energy(Data&, const Vec2& q) const { return -g1_ * std::cos(q[0]) - g2_ * std::cos(q[0] + q[1]); }

  double m11() const { return m11_; }
  double m12() const { return m12_; }
  double m22() const { return m22_; }
  double b() const { return b_; }
  double g1() const { return g1_; }
  double g2() const { return g2_; }

 private:
  double m11_ = 8.77, m12_ = 0.76, m22_ = 0.62, b_ = 0.51, g1_ = 74.48, g2_ = 6.174;
};

}  // namespace nlhinf
