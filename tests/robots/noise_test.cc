// Sensor noise (docs/robots.md "Sensor noise"): white noise is the plain uniform draw, coloured
// noise has the stationary standard deviation and lag-1 correlation of its low-pass.

#include "homeo/robots/noise.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "homeo/core/rng.h"
#include "homeo/robots/rover.h"

namespace homeo::robots {
namespace {

TEST(SensorNoise, WhiteIsExactlyTheUniformDrawInTheSameOrder) {
  Rng a(7), b(7);
  SensorNoise noise(3, 0.1, 1.0);
  for (int k = 0; k < 1000; ++k)
    for (int i = 0; i < 3; ++i) ASSERT_EQ(noise.Next(i, a), b.Uniform(-0.1, 0.1));
}

TEST(SensorNoise, ColouredHasTheStationaryStdAndLag1CorrelationOfItsLowPass) {
  for (double tau : {0.1, 0.5}) {
    Rng rng(11);
    SensorNoise noise(2, 0.1, tau);
    const int n = 400000, burn = 1000;
    double s0 = 0, s00 = 0, s01 = 0, prev = 0, other = 0;
    for (int k = 0; k < n + burn; ++k) {
      const double v = noise.Next(0, rng);
      other += noise.Next(1, rng);  // channels are independent low-passes
      if (k >= burn) {
        s0 += v;
        s00 += v * v;
        if (k > burn) s01 += v * prev;
      }
      prev = v;
    }
    const double mean = s0 / n, var = s00 / n - mean * mean;
    const double lag1 = (s01 / (n - 1) - mean * mean) / var;
    EXPECT_NEAR(mean, 0.0, 0.002) << tau;
    EXPECT_NEAR(std::sqrt(var), SensorNoise::StationaryStd(0.1, tau), 0.02 * SensorNoise::StationaryStd(0.1, tau))
        << tau;
    EXPECT_NEAR(lag1, 1.0 - tau, 0.01) << tau;
  }
  // The reference simulator's setting: τ = 0.1, amplitude 0.1 → std ≈ 0.042 (white: 0.058).
  EXPECT_NEAR(SensorNoise::StationaryStd(0.1, 0.1), 0.0419, 0.0001);
  EXPECT_NEAR(SensorNoise::StationaryStd(0.1, 1.0), 0.1 / std::sqrt(3.0), 1e-15);
}

TEST(SensorNoise, TheRoversSensorsCarryIt) {
  // A rover at rest: its sensors are the noise alone (wheel rates ≈ 0), white or coloured.
  for (double tau : {1.0, 0.1}) {
    RoverParams p;
    p.sensor_noise = 0.1;
    p.sensor_noise_tau = tau;
    Rng rng(3);
    RoverWorld w(p, rng);
    Eigen::VectorXd x(4), y = Eigen::VectorXd::Zero(4);
    double s01 = 0, s00 = 0, prev = 0;
    const int n = 20000;
    for (int k = 0; k < n; ++k) {
      w.Sense(x);
      w.Act(y);
      s00 += x[0] * x[0];
      s01 += x[0] * prev;
      prev = x[0];
    }
    const double lag1 = s01 / s00;
    if (tau == 1.0)
      EXPECT_NEAR(lag1, 0.0, 0.05);
    else
      EXPECT_NEAR(lag1, 0.9, 0.03);
    EXPECT_NEAR(std::sqrt(s00 / n), SensorNoise::StationaryStd(0.1, tau), 0.1 * SensorNoise::StationaryStd(0.1, tau));
  }
}

}  // namespace
}  // namespace homeo::robots
