// The velocity estimate of the output-feedback baselines (PID, friction observer + PD): the
// filtered derivative s/(T_f s + 1) of the measured position y, one joint at a time.
//
//   v̂ = (y − y_f)/T_f,     ẏ_f = (y − y_f)/T_f
//
// y_f starts at y(0) (the controllers' reset), so v̂(0) = 0: no derivative kick. Over a controller
// period h with y held (zero-order hold) y_f advances by the exact update
// y_f ← y + (y_f − y) e^{−h/T_f}, stable for any h/T_f. (PD + gravity, control/pd_gravity.hpp,
// writes the same two lines inline.)
#pragma once

#include <cmath>

namespace nlhinf::filtered_derivative {

// v̂ from the measurement y and the filter state y_f, time constant tf > 0.
inline double rate(double y, double y_f, double tf) { return (y - y_f) / tf; }

// y_f after a period h with y held.
inline double advance(double y, double y_f, double tf, double h) { return y + (y_f - y) * std::exp(-h / tf); }

}  // namespace nlhinf::filtered_derivative
