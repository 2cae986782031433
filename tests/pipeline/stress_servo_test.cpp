// The stress servo (physics.md 3.4) reads the Love stress with its dashpots' part, and the rate it
// sets reaches that part at once through the affine kick of set_rates. Oracles:
//  - affine_damping is that part's response to an affine rate: at a step small against the
//    contacts' damping time, the dashpot force is c times the relative velocity G l;
//  - with strong dashpots at a small step the servo's loop, bounded by max_viscous_loop_gain,
//    settles on the target, where an unbounded one flips its rates every control step and
//    shakes at the rate clamp with the stress off the target (fuzz-scenes: four consolidations
//    stuck so for 2e7 steps, an unbalanced ratio of 6e-4 to 9e-3 against 1e-4).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "dem/boundary_control.hpp"
#include "dem/measure.hpp"
#include "dem/pipeline/configuration/config.hpp"
#include "dem/pipeline/runtime/loading_loop.hpp"
#include "dem/pipeline/runtime/stress_servo.hpp"
#include "dem/time_step.hpp"
#include "scenes.hpp"

namespace dem::pipeline {
namespace {

using nlohmann::json;
using test::Boundary;
using test::make_scene;

// The lattice scene at rest with dashpots of its own.
System still_scene(Boundary boundary, double beta_n, double beta_s, double dt_factor) {
  System s = make_scene(boundary);
  s.material.beta_n = beta_n;
  s.material.beta_s = beta_s;
  s.material.ks = 0.7 * s.material.kn;
  for (size_t i = 0; i < s.particles.size(); ++i) {
    s.particles.v[i].setZero();
    s.particles.w[i].setZero();
  }
  for (Wall& w : s.walls.list) w.velocity.setZero();
  s.numerics.dt = dt_factor * critical_time_step(s);
  return s;
}

// The viscous stress (Pa) that an affine kick at `rate` along column j of AffineDamping adds to
// `base`, in the order xx, yy, zz, zx.
Eigen::Vector4d kick_response(const System& base, int j, double rate) {
  const Mat3 at_rest = viscous_stress(base);
  System kicked = base;
  BoundaryRates rates;
  if (j < 3)
    rates.normal[j] = rate;
  else
    rates.shear = rate;
  set_rates(kicked, rates, true);
  kicked.compute_forces();
  const Mat3 change = viscous_stress(kicked) - at_rest;
  return {change(0, 0), change(1, 1), change(2, 2), change(0, 2)};
}

TEST(StressServo, AffineDampingIsTheDashpotsStressAtAnAffineKick) {
  // Normal and shear dashpots of different strength: the lattice's contacts lie along the axes,
  // so a normal rate reaches the normal dashpots of one axis and the shear rate the shear
  // dashpots of the z contacts. At 1e-3 of the critical step the implicit centring of the
  // normal dashpot, 1/(1 + c_n dt / (2 m_c)), is 1 to about 1e-3.
  const double rate = 50.0;  // 1/s
  System periodic = still_scene(Boundary::periodic, 0.6, 0.3, 1e-3);
  periodic.compute_forces();  // the pairs touch now, with their histories at rest
  const Eigen::Matrix4d response = affine_damping(periodic).response;
  for (int j = 0; j < 4; ++j) {
    const Eigen::Vector4d measured = kick_response(periodic, j, rate);
    const double scale = response.col(j).cwiseAbs().maxCoeff() * rate;
    ASSERT_GT(scale, 0.0) << j;
    for (int i = 0; i < 4; ++i)
      EXPECT_NEAR(measured[i], response(i, j) * rate, 1e-2 * scale) << "row " << i << " col " << j;
  }
  // Between walls the stress of a wall contact has the grain's lever only, about half its
  // branch, and the pebbles move with the walls: the affine response bounds the kick's from
  // above (zz 0.41 and zx 0.16 of it on this lattice, half of whose z contacts touch a wall).
  System walls = still_scene(Boundary::walls, 0.6, 0.3, 1e-3);
  walls.compute_forces();
  const Eigen::Matrix4d bound = affine_damping(walls).response;
  for (int j : {2, 3}) {
    const double measured = kick_response(walls, j, rate)[j];
    EXPECT_LE(std::abs(measured), 1.01 * std::abs(bound(j, j)) * rate) << j;
    EXPECT_GT(std::abs(measured), 0.1 * std::abs(bound(j, j)) * rate) << j;
  }
}

// dem-consolidate's loop: forces, every 10 steps the servo, then the leap-frog update.
struct ServoRun {
  double worst_error = 0.0;        // at the last control step
  double viscous_loop_gain = 0.0;  // largest over the run
  int flips = 0;  // sign changes of the zz rate over the last 100 control steps, where it is
                  // above 1e-6 of the clamp (below, its sign is round-off)
  double largest_late_rate = 0.0;  // largest |rate| over the last 100 control steps (1/s)
  double max_rate = 0.0;           // the clamp (1/s)
};

ServoRun run_servo(System system, double target, uint64_t control_steps) {
  StageRun run;
  run.stage = "stress_servo_test";
  run.config =
      resolve(json::parse(R"({"name": "servo", "material": {}, "specimen": {"n_grains": 48},
      "cyclic": {"strain_rate": 2.0}, "monotonic": {"strain_rate": 2.0},
      "numerics": {"sample_interval": 1000000, "max_inertial_number": 1e-2, "threads": 1}})"));
  run.system = std::move(system);
  LoadingLoop loop(run, loop_settings(run.config), "t", shear_displacement(run.system));
  const uint64_t interval = 10;
  const double gain = 0.3, max_rate = 1.0;  // consolidation's defaults
  ServoRun out;
  double last_rate = 0.0;
  for (uint64_t k = 0; k < control_steps * interval; ++k) {
    loop.compute_forces();
    if (loop.steps() % interval == 0) {
      const ServoReading r = servo_control_step(run.system, loop, target, gain,
                                                interval * run.system.numerics.dt, max_rate);
      out.worst_error = r.worst_error;
      out.viscous_loop_gain = std::max(out.viscous_loop_gain, r.viscous_loop_gain);
      out.max_rate = std::min(max_rate, loop.quasi_static_rate(r.stress.p));
      const double rate = current_rates(run.system).normal.z();
      if (loop.steps() >= (control_steps - 100) * interval) {
        out.flips += (rate > 0) != (last_rate > 0) && std::abs(rate) > 1e-6 * max_rate;
        out.largest_late_rate = std::max(out.largest_late_rate, std::abs(rate));
      }
      last_rate = rate;
    }
    loop.advance();
  }
  return out;
}

TEST(StressServo, StrongDashpotsAtASmallStepSettleOnTheTarget) {
  // beta 0.9 at a tenth of the critical step: the dashpots read back several times the
  // servo's correction within its control step, the regime of the fuzz scenes that never
  // converged (an affine loop gain of 1.5-4.7 measured there; they converge up to 0.87).
  System s = still_scene(Boundary::walls, 0.9, 0.9, 0.1);
  s.compute_forces();
  const double target = 1.3 * stress_state(s).p;
  const ServoRun r = run_servo(s, target, 3000);
  std::printf(
      "[ info ] affine viscous loop gain %.3g; last 100 control steps: %d flips, largest "
      "|rate| %.3g 1/s (clamp %.3g); worst error %.3g\n",
      r.viscous_loop_gain, r.flips, r.largest_late_rate, r.max_rate, r.worst_error);
  ASSERT_GT(r.viscous_loop_gain, 2 * max_viscous_loop_gain) << "the scene is not in the regime";
  // The servo's own tolerance for consolidation (5e-3) with room for the lattice's last creep.
  EXPECT_LT(r.worst_error, 5e-3);
  // Settled: no rate at the clamp, and no period-two flipping.
  EXPECT_LT(r.largest_late_rate, 0.1 * r.max_rate);
  EXPECT_LT(r.flips, 10);
}

TEST(StressServo, WeakDashpotsKeepTheConfiguredGain) {
  // Table 1's dashpots at the default step: the bound does not act, so the paper's stages keep
  // their bits. The lattice's loop gain sits far below it.
  System s = still_scene(Boundary::walls, 0.45, 0.45, 0.8);
  s.compute_forces();
  const ServoRun r = run_servo(s, 1.3 * stress_state(s).p, 300);
  std::printf("[ info ] affine viscous loop gain %.3g\n", r.viscous_loop_gain);
  EXPECT_LT(r.viscous_loop_gain, max_viscous_loop_gain);
}

}  // namespace
}  // namespace dem::pipeline
