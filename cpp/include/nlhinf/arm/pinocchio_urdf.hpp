// PinocchioArm::from_urdf: a PinocchioArm read from a URDF file by Pinocchio's parser (link to
// pinocchio::pinocchio_parsers, which needs the urdfdom headers to compile).
#pragma once

#include <cerrno>
#include <cstring>
#include <fstream>

#include <pinocchio/parsers/urdf.hpp>

#include "nlhinf/arm/pinocchio.hpp"

namespace nlhinf {

// The URDF's every joint as a fixed-base pinocchio::Model; ArgumentError "path" when the file
// cannot be read or is not a URDF.
inline pinocchio::Model parse_urdf(const std::string& path) {
  {
    std::ifstream probe(path);
    if (!probe) check::fail("path", path, std::string("cannot be read (") + std::strerror(errno) + ")");
  }
  pinocchio::Model full;
  try {
    pinocchio::urdf::buildModel(path, full);
  } catch (const std::exception& e) {
    std::string what = e.what();
    if (what.size() > 300) what = what.substr(0, 297) + "...";
    check::fail("path", path, "is not a URDF model Pinocchio can read (" + what + ")");
  }
  return full;
}

inline PinocchioArm PinocchioArm::from_urdf(const std::string& path, const std::vector<std::string>& joints,
                                            const std::vector<std::pair<std::string, double>>& locked,
                                            const Eigen::Vector3d& gravity, const Eigen::VectorXd& inertia_scale) {
  return reduced(parse_urdf(path), joints, locked, gravity, inertia_scale);
}

}  // namespace nlhinf
