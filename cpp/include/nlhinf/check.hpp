// The value rules of the core's inputs, written once. Model constructors and the bindings call
// them; a failure throws ArgumentError naming the argument, its value (short) and the rule, so a
// C++ caller gets the same clear message as a Python one. The hot code assumes checked input.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include "nlhinf/types.hpp"

namespace nlhinf {

class ArgumentError : public std::invalid_argument {
 public:
  ArgumentError(std::string name, std::string value, std::string rule)
      : std::invalid_argument(name + "=" + value + ": " + rule),
        name_(std::move(name)),
        value_(std::move(value)),
        rule_(std::move(rule)) {}
  const std::string& name() const { return name_; }
  const std::string& value() const { return value_; }  // at most ~80 characters
  const std::string& rule() const { return rule_; }

 private:
  std::string name_, value_, rule_;
};

namespace check {

inline std::string show(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

// A short text of a vector or matrix for messages: at most 8 entries.
template <class Derived>
std::string show(const Eigen::MatrixBase<Derived>& a) {
  std::ostringstream os;
  os.precision(6);
  os << "[";
  const Eigen::Index shown = std::min<Eigen::Index>(a.size(), 8);
  for (Eigen::Index i = 0; i < shown; ++i) os << (i ? ", " : "") << a.derived().reshaped()(i);
  if (a.size() > shown) os << ", ... (" << a.size() << " entries)";
  os << "]";
  return os.str();
}

[[noreturn]] inline void fail(const std::string& name, const std::string& value, const std::string& rule) {
  throw ArgumentError(name, value, rule);
}

inline double finite(double v, const std::string& name) {
  if (!std::isfinite(v)) fail(name, show(v), "must be finite");
  return v;
}

inline double positive(double v, const std::string& name) {
  finite(v, name);
  if (!(v > 0.0)) fail(name, show(v), "must be > 0");
  return v;
}

inline double nonnegative(double v, const std::string& name) {
  finite(v, name);
  if (!(v >= 0.0)) fail(name, show(v), "must be >= 0");
  return v;
}

// A positive number or +inf (a limit that may be absent).
inline double positive_or_inf(double v, const std::string& name) {
  if (std::isnan(v) || !(v > 0.0)) fail(name, show(v), "must be > 0 (inf for no limit)");
  return v;
}

template <class Derived>
void size(const Eigen::MatrixBase<Derived>& a, Eigen::Index rows, Eigen::Index cols, const std::string& name) {
  if (a.rows() != rows || a.cols() != cols) {
    std::ostringstream os;
    os << "must have shape (" << rows << (cols == 1 ? ",)" : ", " + std::to_string(cols) + ")") << ", got (" << a.rows()
       << (a.cols() == 1 ? ",)" : ", " + std::to_string(a.cols()) + ")");
    fail(name, "<" + std::to_string(a.size()) + " entries>", os.str());
  }
}

template <class Derived>
void finite_entries(const Eigen::MatrixBase<Derived>& a, const std::string& name) {
  if (!a.allFinite()) fail(name, show(a), "must be finite (no NaN or inf)");
}

template <class Derived>
void positive_entries(const Eigen::MatrixBase<Derived>& a, const std::string& name) {
  finite_entries(a, name);
  if (!(a.array() > 0.0).all()) fail(name, show(a), "every entry must be > 0");
}

template <class Derived>
void nonnegative_entries(const Eigen::MatrixBase<Derived>& a, const std::string& name) {
  finite_entries(a, name);
  if (!(a.array() >= 0.0).all()) fail(name, show(a), "every entry must be >= 0");
}

// Positive entries, +inf allowed (limits).
template <class Derived>
void limits(const Eigen::MatrixBase<Derived>& a, const std::string& name) {
  if (a.hasNaN() || !(a.array() > 0.0).all()) fail(name, show(a), "every entry must be > 0 (inf for no limit)");
}

template <class Derived>
void symmetric(const Eigen::MatrixBase<Derived>& a, const std::string& name, double rtol = 1e-10) {
  finite_entries(a, name);
  if (a.rows() != a.cols()) fail(name, "<matrix>", "must be square");
  const double scale = std::max(1.0, a.cwiseAbs().maxCoeff());
  if ((a - a.transpose()).cwiseAbs().maxCoeff() > rtol * scale)
    fail(name, "<matrix>", "must be symmetric (|A - A^T| <= " + show(rtol) + " max|A|)");
}

// An integer count in [lo, hi] (the bound says why, e.g. memory).
inline std::int64_t count(std::int64_t v, std::int64_t lo, std::int64_t hi, const std::string& name,
                          const std::string& why = "") {
  if (v < lo || v > hi)
    fail(name, std::to_string(v),
         "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]" +
             (why.empty() ? "" : " (" + why + ")"));
  return v;
}

}  // namespace check
}  // namespace nlhinf
