#include "dem/pipeline/runtime/stress_servo.hpp"

#include <algorithm>
#include <cmath>

#include "dem/boundary_control.hpp"

namespace dem::pipeline {

ServoReading servo_control_step(dem::System& s, const LoadingLoop& loop, double target, double gain,
                                double control_time, double max_rate_config, bool zero_shear) {
  ServoReading reading;
  reading.stress = stress_state(s);
  const double max_rate = std::min(max_rate_config, loop.quasi_static_rate(reading.stress.p));
  const dem::AffineResponse response = dem::affine_response(s);
  const dem::AffineStiffness& stiffness = response.stiffness;
  const double stiffness_floor = 1e3 * target;
  const Eigen::Matrix4d& viscous = response.damping.response;
  const int controlled = zero_shear ? 4 : 3;
  // The gain of axis a, held where its dashpots' loop gain would pass the bound.
  const auto axis_gain = [&](int a, double axis_stiffness) {
    double response = 0.0;
    for (int j = 0; j < controlled; ++j) response += std::abs(viscous(a, j));
    const double loop_gain = gain * response / (axis_stiffness * control_time);
    reading.viscous_loop_gain = std::max(reading.viscous_loop_gain, loop_gain);
    return loop_gain > max_viscous_loop_gain ? gain * (max_viscous_loop_gain / loop_gain) : gain;
  };
  dem::BoundaryRates rates;
  for (int a = 0; a < 3; ++a) {
    const double error = reading.stress.sigma(a, a) - target;
    if (std::abs(error) / target >= reading.worst_error) {
      reading.worst_error = std::abs(error) / target;
      reading.worst_axis = a;
    }
    const double axis_stiffness = std::max(stiffness.normal[a], stiffness_floor);
    // Extension-positive rate, compression-positive stress: compress while below target.
    const double rate = axis_gain(a, axis_stiffness) * error / (axis_stiffness * control_time);
    rates.normal[a] = std::clamp(rate, -max_rate, max_rate);
  }
  if (zero_shear) {
    const double tau = reading.stress.tau;
    if (std::abs(tau) / target >= reading.worst_error) {
      reading.worst_error = std::abs(tau) / target;
      reading.worst_axis = 3;
    }
    const double axis_stiffness = std::max(stiffness.shear_zx, stiffness_floor);
    // A positive shear rate raises tau_zx: shear against the stress the specimen carries.
    const double rate = -axis_gain(3, axis_stiffness) * tau / (axis_stiffness * control_time);
    rates.shear = std::clamp(rate, -max_rate, max_rate);
  }
  dem::set_rates(s, rates, true);
  return reading;
}

const char* servo_axis_name(int axis) {
  static const char* names[4] = {"xx", "yy", "zz", "zx"};
  return names[std::clamp(axis, 0, 3)];
}

}  // namespace dem::pipeline
