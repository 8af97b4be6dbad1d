// Any fixed-base arm from a URDF file: the rigid-body dynamics computed by Pinocchio (an arm in
// the sense of arm/two_link.hpp, with the joint count known at run time).
//
//   M(q)      pinocchio::crba (upper triangle; mirrored here)
//   C(q,q̇)q̇+G  pinocchio::nonLinearEffects (one recursive pass)
//   C(q,q̇)    pinocchio::computeCoriolisMatrix (Ṁ − 2C skew-symmetric)
//   G(q)      pinocchio::computeGeneralizedGravity
//   ∂G/∂q     pinocchio::computeGeneralizedGravityDerivatives
//   U(q)      pinocchio::computePotentialEnergy (∂U/∂q = G)
//
// The model is constant and shared between copies (a Plant, the regulator's nominal plant and
// every batch run refer to one pinocchio::Model); each PinocchioArm::Data holds its own
// pinocchio::Data, made once, so every call above is allocation-free.
//
// Joints: an arm joint is a revolute, continuous (an unbounded revolute joint: Pinocchio stores
// it as (cos θ, sin θ); here its coordinate is the angle θ) or prismatic joint of the URDF. Any
// other joint of the file is locked (pinocchio::buildReducedModel) at a given position, or at 0
// (its neutral configuration for a multi-DoF joint). q is in the URDF's kinematic-tree order.
//
// Link to pinocchio::pinocchio_default and (for from_urdf) pinocchio::pinocchio_parsers.
#pragma once

#include <algorithm>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/energy.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>

#include "nlhinf/check.hpp"
#include "nlhinf/types.hpp"

namespace nlhinf {

class PinocchioArm {
 public:
  static constexpr int dof = Dynamic;
  using JointVec = Eigen::VectorXd;
  using JointMat = Eigen::MatrixXd;

  struct Data {
    pinocchio::Data pin;
    Eigen::VectorXd config;  // Pinocchio's configuration (nq), used when a joint is continuous
    Eigen::MatrixXd dG;      // ∂G/∂q
    explicit Data(const pinocchio::Model& m)
        : pin(m), config(pinocchio::neutral(m)), dG(Eigen::MatrixXd::Zero(m.nv, m.nv)) {}
  };

  // A model whose joints are all 1-DoF revolute, continuous or prismatic joints (throws
  // ArgumentError "joints" naming the first that is not), with M(q) positive definite at the
  // neutral configuration. inertia_scale (empty or one entry > 0 per joint) multiplies the
  // inertia (mass and rotational inertia, the centre of mass kept) of the body each joint moves:
  // a parameter variation that keeps the model physical.
  explicit PinocchioArm(pinocchio::Model model, const Eigen::VectorXd& inertia_scale = Eigen::VectorXd())
      : model_(std::make_shared<pinocchio::Model>(std::move(model))) {
    auto& m = *model_;
    if (m.nv < 1) check::fail("joints", "[]", "the arm must have at least one joint");
    for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(m.njoints); ++j) {
      const auto& jm = m.joints[j];
      const std::string type = jm.shortname();
      const bool unbounded =
          type.find("RUB") != std::string::npos || type.find("RevoluteUnbounded") != std::string::npos;
      if (!(jm.nv() == 1 && (jm.nq() == 1 || (jm.nq() == 2 && unbounded))))
        check::fail(
            "joints", m.names[j],
            "is a " + type + " joint (" + std::to_string(jm.nq()) + " coordinates, " + std::to_string(jm.nv()) +
                " velocities): an arm joint must be revolute, continuous or prismatic; lock it or leave it out");
      idx_q_.push_back(jm.idx_q());
      continuous_.push_back(jm.nq() == 2);
      names_.push_back(m.names[j]);
    }
    has_continuous_ = std::any_of(continuous_.begin(), continuous_.end(), [](bool c) { return c; });
    if (inertia_scale.size() != 0) {
      check::size(inertia_scale, m.nv, 1, "inertia_scale");
      check::positive_entries(inertia_scale, "inertia_scale");
      for (int i = 0; i < m.nv; ++i) {
        auto& I = m.inertias[static_cast<std::size_t>(i + 1)];
        I = pinocchio::Inertia(inertia_scale[i] * I.mass(), I.lever(), inertia_scale[i] * I.inertia().matrix());
      }
    }
    for (int i = 0; i < m.nv; ++i) {
      const auto& I = m.inertias[static_cast<std::size_t>(i + 1)];
      const Eigen::Matrix3d rot = I.inertia().matrix();
      if (!std::isfinite(I.mass()) || !I.lever().allFinite() || !rot.allFinite() || I.mass() < 0.0 ||
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(rot).eigenvalues().minCoeff() <
              -1e-12 * std::max(1.0, rot.norm()))
        check::fail(
            "arm", names_[static_cast<std::size_t>(i)],
            "the body this joint moves has a negative or non-finite mass or rotational inertia (check the URDF's "
            "<inertial> of its links)");
    }
    Data d = createData();
    const Eigen::VectorXd q0 = Eigen::VectorXd::Zero(m.nv);
    const Eigen::MatrixXd M = mass(d, q0);
    Eigen::LLT<Eigen::MatrixXd> llt(M);
    if (llt.info() != Eigen::Success || !(M.diagonal().minCoeff() > 0.0)) {
      Eigen::Index worst = 0;
      M.diagonal().minCoeff(&worst);
      check::fail(
          "arm", names_[static_cast<std::size_t>(worst)],
          "M(q) is not positive definite at q = 0: the bodies this joint moves have no mass or inertia about its "
          "axis (a massless link at the end of the chain?)");
    }
  }

  int nv() const { return model_->nv; }
  Data createData() const { return Data(*model_); }

  // (v may be any contiguous vector expression, e.g. a segment of the plant state: Pinocchio
  // takes it by Eigen::Ref, without a copy.)
  const JointMat& mass(Data& d, const JointVec& q) const {
    pinocchio::crba(*model_, d.pin, config(d, q));
    auto& M = d.pin.M;
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    return M;
  }

  template <class V>
  const JointVec& bias(Data& d, const JointVec& q, const Eigen::MatrixBase<V>& v) const {
    return pinocchio::nonLinearEffects(*model_, d.pin, config(d, q), v);
  }

  const JointVec& gravity(Data& d, const JointVec& q) const {
    return pinocchio::computeGeneralizedGravity(*model_, d.pin, config(d, q));
  }

  template <class V>
  const JointMat& coriolis(Data& d, const JointVec& q, const Eigen::MatrixBase<V>& v) const {
    return pinocchio::computeCoriolisMatrix(*model_, d.pin, config(d, q), v);
  }

  const JointMat& gravity_jacobian(Data& d, const JointVec& q) const {
    pinocchio::computeGeneralizedGravityDerivatives(*model_, d.pin, config(d, q), d.dG);
    return d.dG;
  }

  double potential_energy(Data& d, const JointVec& q) const {
    return pinocchio::computePotentialEnergy(*model_, d.pin, config(d, q));
  }

  // Pinocchio's configuration of the joint coordinates q: q itself unless a joint is continuous.
  const Eigen::VectorXd& config(Data& d, const JointVec& q) const {
    if (!has_continuous_) return q;
    for (std::size_t i = 0; i < idx_q_.size(); ++i) {
      if (continuous_[i]) {
        d.config[idx_q_[i]] = std::cos(q[static_cast<Eigen::Index>(i)]);
        d.config[idx_q_[i] + 1] = std::sin(q[static_cast<Eigen::Index>(i)]);
      } else {
        d.config[idx_q_[i]] = q[static_cast<Eigen::Index>(i)];
      }
    }
    return d.config;
  }

  const pinocchio::Model& model() const { return *model_; }
  const std::vector<std::string>& joint_names() const { return names_; }
  bool continuous(int i) const { return continuous_[static_cast<std::size_t>(i)]; }
  // The URDF's <limit lower upper> per joint (±inf for a continuous joint).
  JointVec lower_limit() const { return position_limit(true); }
  JointVec upper_limit() const { return position_limit(false); }
  // <limit effort> [N m or N] and <limit velocity> [rad/s or m/s] (0 in the file: none, +inf here).
  JointVec effort_limit() const { return positive_or_inf(model_->effortLimit); }
  JointVec velocity_limit() const { return positive_or_inf(model_->velocityLimit); }
  // <dynamics damping friction>: for information (friction belongs to the friction model).
  const JointVec& damping() const { return model_->damping; }
  const JointVec& coulomb_friction() const { return model_->friction; }
  const Eigen::Vector3d gravity_vector() const { return model_->gravity.linear(); }
  double body_mass(int i) const { return model_->inertias[static_cast<std::size_t>(i + 1)].mass(); }

  // Parses the URDF at `path` (a fixed base), keeps `joints` (by name, in the file's kinematic
  // order; empty: every joint that is not locked), locks every other joint at its entry of
  // `locked` (name, position) or at 0, sets gravity [m/s²]. Throws ArgumentError naming "path",
  // "joints", "locked" or "gravity". Defined in arm/pinocchio_urdf.hpp (needs Pinocchio's URDF
  // parser, pinocchio::pinocchio_parsers).
  static PinocchioArm from_urdf(const std::string& path, const std::vector<std::string>& joints,
                                const std::vector<std::pair<std::string, double>>& locked,
                                const Eigen::Vector3d& gravity,
                                const Eigen::VectorXd& inertia_scale = Eigen::VectorXd());

  // The same from a parsed full model (the URDF's every joint): selection and locking as above.
  static PinocchioArm reduced(const pinocchio::Model& full, const std::vector<std::string>& joints,
                              const std::vector<std::pair<std::string, double>>& locked, const Eigen::Vector3d& gravity,
                              const Eigen::VectorXd& inertia_scale = Eigen::VectorXd());

 private:
  JointVec position_limit(bool lower) const {
    JointVec out(nv());
    for (int i = 0; i < nv(); ++i) {
      const double inf = std::numeric_limits<double>::infinity();
      if (continuous_[static_cast<std::size_t>(i)]) {
        out[i] = lower ? -inf : inf;
      } else {
        const double v =
            (lower ? model_->lowerPositionLimit : model_->upperPositionLimit)[idx_q_[static_cast<std::size_t>(i)]];
        out[i] = std::isfinite(v) ? v : (lower ? -inf : inf);
      }
    }
    return out;
  }
  static JointVec positive_or_inf(const Eigen::VectorXd& a) {
    return a.unaryExpr(
        [](double v) { return v > 0.0 && std::isfinite(v) ? v : std::numeric_limits<double>::infinity(); });
  }

  std::shared_ptr<pinocchio::Model> model_;
  std::vector<int> idx_q_;
  std::vector<bool> continuous_;
  std::vector<std::string> names_;
  bool has_continuous_ = false;
};

inline PinocchioArm PinocchioArm::reduced(const pinocchio::Model& full, const std::vector<std::string>& joints,
                                          const std::vector<std::pair<std::string, double>>& locked,
                                          const Eigen::Vector3d& gravity, const Eigen::VectorXd& inertia_scale) {
  check::finite_entries(gravity, "gravity");
  auto known = [&] {
    std::string s;
    for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(full.njoints); ++j)
      s += (j > 1 ? ", " : "") + full.names[j];
    return s.empty() ? std::string("none") : s;
  };
  auto index_of = [&](const std::string& name, const char* arg) {
    for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(full.njoints); ++j)
      if (full.names[j] == name) return j;
    check::fail(arg, name, "no such joint in the URDF (its moving joints: " + known() + ")");
  };
  std::vector<bool> keep(static_cast<std::size_t>(full.njoints), joints.empty());
  keep[0] = false;  // the universe
  pinocchio::JointIndex last = 0;
  for (const auto& name : joints) {
    const pinocchio::JointIndex j = index_of(name, "joints");
    if (keep[j]) check::fail("joints", name, "is listed twice");
    if (j < last)
      check::fail(
          "joints", name,
          "must be listed in the URDF's kinematic order (" + known() + "): it comes before " + full.names[last]);
    keep[j] = true;
    last = j;
  }
  Eigen::VectorXd reference = pinocchio::neutral(full);
  for (const auto& [name, value] : locked) {
    const pinocchio::JointIndex j = index_of(name, "locked");
    if (!joints.empty() && keep[j])
      check::fail("locked", name, "is also in joints: a joint is either an arm joint or locked");
    keep[j] = false;
    const auto& jm = full.joints[j];
    check::finite(value, "locked[" + name + "]");
    if (jm.nv() != 1) {
      if (value != 0.0)
        check::fail("locked[" + name + "]", check::show(value),
                    "a multi-DoF joint is locked at its neutral configuration: give 0 or leave it out of locked");
      continue;
    }
    if (jm.nq() == 2) {
      reference[jm.idx_q()] = std::cos(value);
      reference[jm.idx_q() + 1] = std::sin(value);
    } else {
      const double lo = full.lowerPositionLimit[jm.idx_q()], hi = full.upperPositionLimit[jm.idx_q()];
      if (!(value >= lo && value <= hi))
        check::fail("locked[" + name + "]", check::show(value),
                    "must lie within the joint's limits [" + check::show(lo) + ", " + check::show(hi) + "]");
      reference[jm.idx_q()] = value;
    }
  }
  std::vector<pinocchio::JointIndex> lock;
  for (pinocchio::JointIndex j = 1; j < static_cast<pinocchio::JointIndex>(full.njoints); ++j)
    if (!keep[j]) lock.push_back(j);
  if (lock.size() + 1 == static_cast<std::size_t>(full.njoints))
    check::fail("joints", joints.empty() ? "[]" : joints.front(),
                "no joint of the arm is left (every joint is locked)");
  pinocchio::Model model;
  pinocchio::buildReducedModel(full, lock, reference, model);
  model.gravity.linear(gravity);
  return PinocchioArm(std::move(model), inertia_scale);
}

}  // namespace nlhinf
