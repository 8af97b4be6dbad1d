// The velocity estimate of the output-feedback baselines (PID, friction observer + PD): a
// filtered derivative of the measured position y with time constant T_f, one joint at a time.
//
// The filter state y_f is a first-order lag of y, advanced over each controller period h with y
// held (y_f ← y + (y_f − y) a, a = e^{−h/T_f}, stable for any h/T_f), and
//
//   v̂ = (y − y_f) (1 − a)/h,    equivalently   v̂_k = a v̂_{k−1} + (1 − a)(y_k − y_{k−1})/h,
//
// the filtered backward difference: exact for a ramp y = v t in steady state (v̂ = v) and
// → (y − y_f)/T_f, the continuous s/(T_f s + 1), as h/T_f → 0. (Scaling (y − y_f) by 1/T_f
// instead, as PD + gravity in control/pd_gravity.hpp does, over-estimates a steady velocity by
// the factor (h/T_f)/(1 − e^{−h/T_f}): 5 % at h/T_f = 0.1, 27 % at 0.5.) y_f starts at y(0)
// (the controllers' reset), so v̂(0) = 0: no derivative kick.
#pragma once

#include <cmath>

namespace nlhinf::filtered_derivative {

// (1 − e^{−h/T_f})/h, the gain from y − y_f to v̂; tf > 0, h > 0.
inline double gain(double tf, double h) { return -std::expm1(-h / tf) / h; }

// v̂ from the measurement y and the filter state y_f over a period h.
inline double rate(double y, double y_f, double tf, double h) { return (y - y_f) * gain(tf, h); }

// y_f after a period h with y held.
inline double advance(double y, double y_f, double tf, double h) { return y + (y_f - y) * std::exp(-h / tf); }

}  // namespace nlhinf::filtered_derivative
