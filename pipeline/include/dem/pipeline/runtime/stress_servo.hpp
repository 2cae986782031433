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
  // The largest loop gain of the dashpots over the controlled axes, before the bound
  // (max_viscous_loop_gain; dimensionless).
  double viscous_loop_gain = 0.0;
};

// The servo reads the stress with its dashpots' part, and a rate it sets changes that part at
// once (the affine kick of set_rates): axis a reads back b_a = gain sum_j |C_aj| / (K_aa
// control_time) of its own correction within the same control step (C: affine_damping). As
// b_a nears 1 - gain/2 the loop flips its rates every control step and grows to the rate
// clamp: the boundaries then shake at the clamp for ever, and the stress or the unbalanced
// ratio never meets its criterion (strong dashpots at a small step, or large grains whose
// dashpots scale with their mass at the step of the small ones). Where b_a would pass this
// bound, the axis's gain is scaled down to meet it; below it the gain is the configured one,
// bit for bit. 0.5 lies between Table 1's law at the default step (b <= 0.27) and the scenes
// that converged without it (up to 0.87; those that never did, 1.4 and more): a margin for the
// non-affine part of the response and the coupling of the axes, which the one-axis threshold
// leaves out.
inline constexpr double max_viscous_loop_gain = 0.5;

// Sets the boundary rates for one control step of length control_time (s): rate_i =
// gain (sigma_ii - target) / (K_ii control_time), K the affine stiffness (floored at 1e3
// target so that a gas is not driven at an infinite rate), clamped to |rate_i| at most
// max_rate (1/s) and the loop's quasi-static rate at the p' read. Under zero_shear the shear
// rate is -gain tau_zx / (K_zx control_time), clamped alike. An axis's gain is held to
// max_viscous_loop_gain's bound. Returns what it read.
ServoReading servo_control_step(dem::System& s, const LoadingLoop& loop, double target, double gain,
                                double control_time, double max_rate, bool zero_shear = false);

// Name of a ServoReading's worst_axis: "xx", "yy", "zz" or "zx".
const char* servo_axis_name(int axis);

}  // namespace dem::pipeline
