// The loop measures against closed forms: a linear elastic path (no area), the Masing loop of
// an elastic-perfectly plastic element, and a Kelvin-Voigt ellipse.
#include "dem/pipeline/runtime/hysteresis_loop.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace dem::pipeline {
namespace {

// Strain of a triangle wave that starts at +amplitude: one cycle +a -> -a -> +a in `steps`.
double triangle(double amplitude, int step, int steps) {
  const double phase = std::fmod(double(step) / steps, 1.0);
  return phase < 0.5 ? amplitude * (1 - 4 * phase) : amplitude * (-3 + 4 * phase);
}

TEST(HysteresisLoop, AnElasticPathHasTheSpringsModulusAndNoDamping) {
  const double modulus = 80e6, amplitude = 1e-5;
  HysteresisLoop loop;
  const int steps = 4000;
  for (int k = 0; k <= steps; ++k) {
    const double strain = triangle(amplitude, k, steps);
    loop.add(k, strain, modulus * strain);
  }
  const LoopMeasures m = loop.close();
  EXPECT_NEAR(m.secant_modulus_pa, modulus, 1e-9 * modulus);
  EXPECT_NEAR(m.damping_ratio, 0.0, 1e-12);
  EXPECT_EQ(m.points, size_t(steps + 1));
}

// Elastic-perfectly plastic element (modulus G0, yield stress tau_y) on its stable loop:
// a parallelogram of area 4 tau_y (gamma_a - gamma_y), so G = tau_y / gamma_a and
// h = (2 / pi) (1 - gamma_y / gamma_a).
TEST(HysteresisLoop, TheMasingLoopOfAnElasticPlasticElement) {
  const double g0 = 100e6, tau_y = 20e3, amplitude = 1e-3;
  const double yield_strain = tau_y / g0;
  double tau = tau_y;  // at +amplitude on the loading branch
  double strain = amplitude;
  HysteresisLoop loop;
  loop.add(0, strain, tau);
  const int steps = 200000;
  for (int k = 1; k <= steps; ++k) {
    const double next = triangle(amplitude, k, steps);
    tau = std::clamp(tau + g0 * (next - strain), -tau_y, tau_y);
    strain = next;
    loop.add(k, strain, tau);
  }
  const LoopMeasures m = loop.close();
  EXPECT_NEAR(m.secant_modulus_pa, tau_y / amplitude, 1e-9 * tau_y / amplitude);
  const double expected = 2 / std::numbers::pi * (1 - yield_strain / amplitude);
  // The trapezoid rule cuts the corners of the parallelogram by one step's strain.
  EXPECT_NEAR(m.damping_ratio, expected, 1e-4);
  EXPECT_NEAR(m.dissipated_work_j_per_m3, 4 * tau_y * (amplitude - yield_strain),
              1e-4 * 4 * tau_y * amplitude);
}

// tau = G gamma + eta d(gamma)/dt on gamma = a cos(theta): the loop is an ellipse of area
// pi a^2 eta omega, so dW / (4 pi W) with the half range of tau, G a sqrt(1 + (eta omega / G)^2),
// is (eta omega / 2G) / sqrt(1 + (eta omega / G)^2).
TEST(HysteresisLoop, AKelvinVoigtEllipse) {
  const double modulus = 50e6, amplitude = 2e-4, loss = 0.1;  // loss = eta omega / G
  HysteresisLoop loop;
  const int steps = 100000;
  for (int k = 0; k <= steps; ++k) {
    const double theta = 2 * std::numbers::pi * k / steps;
    // d(gamma)/d(theta) = -a sin(theta); the specimen is loaded as theta grows.
    loop.add(theta, amplitude * std::cos(theta),
             modulus * amplitude * (std::cos(theta) - loss * std::sin(theta)));
  }
  const LoopMeasures m = loop.close();
  EXPECT_NEAR(m.dissipated_work_j_per_m3, std::numbers::pi * amplitude * amplitude * loss * modulus,
              1e-6 * modulus * amplitude * amplitude);
  EXPECT_NEAR(m.damping_ratio, loss / 2 / std::sqrt(1 + loss * loss), 1e-6);
  EXPECT_NEAR(m.secant_modulus_pa, modulus * std::sqrt(1 + loss * loss), 1e-3 * modulus);
}

// A drift of tau linear in time on the elastic-plastic loop (a specimen still relaxing) leaves
// the loop open; detrended, its area and range are the loop's own.
TEST(HysteresisLoop, ADriftLinearInTimeIsNotReadAsDamping) {
  const double g0 = 100e6, tau_y = 20e3, amplitude = 1e-3, drift = -3e3;  // Pa per cycle
  for (const bool cosine : {false, true}) {
    double tau = tau_y, strain = amplitude;
    HysteresisLoop loop;
    loop.add(0, strain, tau);
    const int steps = 200000;
    for (int k = 1; k <= steps; ++k) {
      const double next = cosine ? amplitude * std::cos(2 * std::numbers::pi * k / steps)
                                 : triangle(amplitude, k, steps);
      tau = std::clamp(tau + g0 * (next - strain), -tau_y, tau_y);
      strain = next;
      loop.add(k, strain, tau + drift * k / steps);
    }
    const LoopMeasures m = loop.close();
    EXPECT_NEAR(m.tau_drift_pa, drift, 1e-9);
    EXPECT_NEAR(m.secant_modulus_pa, tau_y / amplitude, 1e-6 * tau_y / amplitude);
    EXPECT_NEAR(m.dissipated_work_j_per_m3, 4 * tau_y * (amplitude - tau_y / g0),
                1e-4 * 4 * tau_y * amplitude)
        << (cosine ? "cosine" : "triangle");
  }
}

TEST(HysteresisLoop, ConsecutiveLoopsShareTheirEndPoints) {
  HysteresisLoop loop;
  for (int k = 0; k <= 100; ++k) loop.add(k, triangle(1e-3, k, 100), 1e8 * triangle(1e-3, k, 100));
  EXPECT_EQ(loop.close().points, 101u);
  EXPECT_EQ(loop.points(), 1u);  // the next loop starts at the last point
  for (int k = 101; k <= 200; ++k)
    loop.add(k, triangle(1e-3, k, 100), 1e8 * triangle(1e-3, k, 100));
  const LoopMeasures second = loop.close();
  EXPECT_EQ(second.points, 101u);
  EXPECT_NEAR(second.strain_max - second.strain_min, 2e-3, 1e-12);
  EXPECT_NEAR(second.secant_modulus_pa, 1e8, 1e-3);
}

}  // namespace
}  // namespace dem::pipeline
