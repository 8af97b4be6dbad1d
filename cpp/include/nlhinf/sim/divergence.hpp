// Stopping a simulation that leaves the finite (or bounded) region, with the facts to say why.
#pragma once

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "nlhinf/types.hpp"

namespace nlhinf {

class DivergenceError : public std::runtime_error {
 public:
  DivergenceError(double time, std::string component, double value, std::vector<double> last_state)
      : std::runtime_error(describe(time, component, value)),
        time_(time),
        component_(std::move(component)),
        value_(value),
        last_state_(std::move(last_state)) {}

  double time() const { return time_; }
  const std::string& component() const { return component_; }
  double value() const { return value_; }
  // The last state that was finite and within the bound: the plant's x, then the controller's.
  const std::vector<double>& last_state() const { return last_state_; }

 private:
  static std::string describe(double time, const std::string& component, double value) {
    std::ostringstream os;
    os << "simulation diverged at t = " << time << " s: state " << component << " = " << value
       << (std::isfinite(value) ? " exceeds the state bound" : " is not finite");
    return os.str();
  }
  double time_;
  std::string component_;
  double value_;
  std::vector<double> last_state_;
};

// Index of the first component that is not finite or exceeds bound in magnitude, or −1.
template <class Derived>
int first_out_of_bounds(const Eigen::MatrixBase<Derived>& s, double bound) {
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    const double value = s[i];
    if (!(std::abs(value) <= bound)) return static_cast<int>(i);  // also catches NaN
  }
  return -1;
}

}  // namespace nlhinf
