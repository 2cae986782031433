#pragma once
// The isotropic stress servo of physics.md 3.4, shared by consolidation and by a specimen
// generated to a pressure: each control step reads the Love stress and sets every axis's
// strain rate from its stress error, so the boundaries compress while sigma_ii < target.
// With `zero_shear` the boundaries also shear (the walls in opposite directions along x)
// until the shear stress tau_zx is zero: an isotropic state. Otherwise the walls hold their
// shear offset and whatever tau_zx the specimen carries.
#include "dem/pipeline/runtime/loading_loop.hpp"

namespace dem::pipeline {

struct ServoReading {
  StressState stress;
  double worst_error = 0.0;  // max of |sigma_ii - target| / target over the axes, and of
                             // |tau_zx| / target under zero_shear (dimensionless)
  int worst_axis = 0;        // 0, 1, 2 for xx, yy, zz; 3 for tau_zx
};

// Sets the boundary rates for one control step of length control_time (s): rate_i =
// gain (sigma_ii - target) / (K_ii control_time), K the affine stiffness (floored at 1e3
// target so that a gas is not driven at an infinite rate), clamped to |rate_i| at most
// max_rate (1/s) and the loop's quasi-static rate at the p' read. Under zero_shear the shear
// rate is -gain tau_zx / (K_zx control_time), clamped alike. Returns what it read.
ServoReading servo_control_step(dem::System& s, const LoadingLoop& loop, double target, double gain,
                                double control_time, double max_rate, bool zero_shear = false);

// Name of a ServoReading's worst_axis: "xx", "yy", "zz" or "zx".
const char* servo_axis_name(int axis);

}  // namespace dem::pipeline
