#include "dem/pipeline/stress_servo.hpp"

#include <algorithm>
#include <cmath>

#include "dem/boundary_control.hpp"

namespace dem::pipeline {

ServoReading servo_control_step(dem::System& s, const LoadingLoop& loop, double target, double gain,
                                double control_time, double max_rate_config) {
  ServoReading reading;
  reading.stress = stress_state(s);
  const double max_rate = std::min(max_rate_config, loop.quasi_static_rate(reading.stress.p));
  const dem::Vec3 stiffness = dem::affine_stiffness(s).cwiseMax(1e3 * target);
  dem::BoundaryRates rates;
  for (int a = 0; a < 3; ++a) {
    const double error = reading.stress.sigma(a, a) - target;
    if (std::abs(error) / target >= reading.worst_error) {
      reading.worst_error = std::abs(error) / target;
      reading.worst_axis = a;
    }
    // Extension-positive rate, compression-positive stress: compress while below target.
    const double rate = gain * error / (stiffness[a] * control_time);
    rates.normal[a] = std::clamp(rate, -max_rate, max_rate);
  }
  dem::set_rates(s, rates, true);
  return reading;
}

}  // namespace dem::pipeline
