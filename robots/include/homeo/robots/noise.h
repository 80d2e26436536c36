#pragma once
// Sensor noise of the ODE robots (docs/robots.md "Sensor noise"): uniform noise of amplitude a on
// every sensor, white or coloured. Coloured noise is a per-channel first-order low-pass of uniform
// draws, m ← (1 − τ)·m + √τ·u with u uniform in (−a, a), added to the sensor; τ = 1 is white noise
// (m = u), smaller τ gives slower, weaker noise (stationary std a/√(3(2 − τ)), lag-1 correlation
// 1 − τ). This is the coloured noise the reference simulator adds by default (τ = 0.1, a = 0.1).

#include <cmath>
#include <vector>

#include "homeo/core/rng.h"

namespace homeo::robots {

class SensorNoise {
 public:
  /// `channels` sensors, amplitude a ≥ 0, colour τ ∈ (0, 1].
  SensorNoise(int channels, double amplitude, double tau)
      : amplitude_(amplitude), tau_(tau), sqrt_tau_(std::sqrt(tau)), state_(static_cast<std::size_t>(channels), 0.0) {}

  /// The noise of sensor `i` for this step: one uniform draw from `rng`, in the same order and
  /// number as plain white noise, so τ = 1 reproduces it exactly.
  double Next(int i, Rng& rng) {
    const double u = rng.Uniform(-amplitude_, amplitude_);
    if (tau_ >= 1.0) return u;
    double& m = state_[static_cast<std::size_t>(i)];
    m = (1.0 - tau_) * m + sqrt_tau_ * u;
    return m;
  }

  /// Stationary standard deviation of the noise (for documentation and tests).
  static double StationaryStd(double amplitude, double tau) { return amplitude / std::sqrt(3.0 * (2.0 - tau)); }

 private:
  double amplitude_, tau_, sqrt_tau_;
  std::vector<double> state_;
};

}  // namespace homeo::robots
