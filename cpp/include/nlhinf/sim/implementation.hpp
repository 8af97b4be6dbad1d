// Implementation effects of a sampled-data loop (formulation §11: a control claim holds for the
// loop as it runs): computation delay, encoder quantization, sensor noise and tick jitter. One
// option set, applied in one place (simulate_into, sim/simulate.hpp); every study takes it.
//
// At controller tick k (nominal time k·T, T = control_every·dt):
//   measurement  y_k = Q(q(t_k) + w0 + n_k): the noise n_k ~ N(0, noise_rms²) per joint is added
//                to the position first, then the encoder quantizes,
//                Q(y) = round(y·(N/2π))·(2π/N) (N = counts_per_rev; round half away from zero;
//                the two factors computed once). counts_per_rev = 0: no quantization.
//   delay        the torque computed from y_k (clipped to the plant's limits) is applied on
//                [t_{k+d}, t_{k+d+1}), d = delay; on the first d intervals the actuator holds
//                the controller's equilibrium torque τ_eq (clipped), i.e. u = 0.
//   jitter       tick k happens at t_k = k·T + δ_k, δ_0 = 0, δ_k uniform in [−J·T, J·T] (J =
//                jitter < 1/2, independent per tick: a late or early activation of a correct
//                clock, no drift), so the interval T_k = t_{k+1} − t_k lies in [(1 − 2J)T,
//                (1 + 2J)T]. The plant integrates each interval in control_every steps of
//                T_k/control_every; the controller is told the nominal T (a regulator is built
//                for its period and refuses another, formulation §11).
// The draws are counter-based (a hash of seed, stream and index): n_k and δ_k depend only on the
// seed and k, not on which other effects are on, and nothing is allocated.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include "nlhinf/check.hpp"

namespace nlhinf {

struct ImplementationEffects {
  int delay = 0;                    // computation delay [controller samples], in [0, max_delay]
  std::int64_t counts_per_rev = 0;  // encoder counts per revolution; 0: no quantization
  double noise_rms = 0.0;           // [rad] rms of the white Gaussian sensor noise, in [0, π]
  double jitter = 0.0;              // tick-time jitter half-width, a fraction of the period, in [0, 1/2)
  std::uint64_t seed = 0;           // of the noise and the jitter

  static constexpr int max_delay = 64;
  static constexpr double kPi = 3.141592653589793;
  static constexpr std::int64_t max_counts = std::int64_t{1} << 48;  // 48-bit encoder; q·N stays exact-ish

  void validate() const {
    check::count(delay, 0, max_delay, "delay", "controller samples");
    if (counts_per_rev != 0 && (counts_per_rev < 2 || counts_per_rev > max_counts))
      check::fail("counts_per_rev", std::to_string(counts_per_rev),
                  "must be 0 (no quantization) or an integer in [2, 2^48]");
    check::nonnegative(noise_rms, "noise_rms");
    if (!(noise_rms <= kPi))
      check::fail("noise_rms", check::show(noise_rms),
                  "must be <= pi rad (beyond half a revolution rms a measurement carries no position)");
    check::nonnegative(jitter, "jitter");
    if (!(jitter < 0.5))
      check::fail("jitter", check::show(jitter),
                  "must be < 0.5 (a fraction of the control period: ticks keep their order)");
  }
  bool jittered() const { return jitter > 0.0; }
};

namespace effects {

// splitmix64's finalizer: a bijective 64-bit mix (Steele, Lea, Flood 2014).
inline std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

constexpr std::uint64_t kNoiseStream = 0x6E6F697365ULL;     // "noise"
constexpr std::uint64_t kJitterStream = 0x6A6974746572ULL;  // "jitter"

// A uniform draw in (0, 1) (never 0 or 1: 53 random bits, centred in their cell), number
// `index` of `stream` under `seed`.
inline double uniform(std::uint64_t seed, std::uint64_t stream, std::uint64_t index) {
  const std::uint64_t bits = mix(mix(seed ^ mix(stream)) + index) >> 11;
  return (static_cast<double>(bits) + 0.5) * 0x1.0p-53;
}

// A standard normal draw for joint j at tick k (Box–Muller of draws 2(k·n + j) and 2(k·n + j) + 1).
inline double normal(std::uint64_t seed, std::int64_t tick, int n, int j) {
  const std::uint64_t i = 2 * (static_cast<std::uint64_t>(tick) * static_cast<std::uint64_t>(n) + j);
  const double u1 = uniform(seed, kNoiseStream, i), u2 = uniform(seed, kNoiseStream, i + 1);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

// δ_k / T of tick k (0 for k = 0 and without jitter).
inline double tick_offset(const ImplementationEffects& fx, std::int64_t tick) {
  if (!fx.jittered() || tick == 0) return 0.0;
  return fx.jitter * (2.0 * uniform(fx.seed, kJitterStream, static_cast<std::uint64_t>(tick)) - 1.0);
}

}  // namespace effects

// The measurement chain (noise, then quantization) of one tick, in place on y = q + w0.
class Measurement {
 public:
  explicit Measurement(const ImplementationEffects& fx)
      : fx_(fx),
        per_rad_(fx.counts_per_rev > 0 ? static_cast<double>(fx.counts_per_rev) / 6.283185307179586 : 0.0),
        per_count_(fx.counts_per_rev > 0 ? 6.283185307179586 / static_cast<double>(fx.counts_per_rev) : 0.0) {}

  template <class Vec>
  void apply(Vec& y, std::int64_t tick) const {
    const int n = static_cast<int>(y.size());
    if (fx_.noise_rms > 0.0)
      for (int j = 0; j < n; ++j) y[j] += fx_.noise_rms * effects::normal(fx_.seed, tick, n, j);
    if (per_rad_ > 0.0)
      for (int j = 0; j < n; ++j) y[j] = std::round(y[j] * per_rad_) * per_count_;
  }

 private:
  ImplementationEffects fx_;
  double per_rad_, per_count_;
};

}  // namespace nlhinf
