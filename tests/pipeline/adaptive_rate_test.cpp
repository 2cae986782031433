// The inertial rate mode of the shear stages (monotonic.rate_mode / cyclic.rate_mode =
// "inertial"): the rate follows I_target / (d sqrt(rho / max(p', floor))) capped by the
// section's strain_rate, is set from the sampled p' only, and so survives a checkpoint split at
// a sampling step bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "dem/boundary_control.hpp"
#include "dem/measure.hpp"
#include "dem/pipeline/configuration/config.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/formats/state_hash.hpp"
#include "dem/pipeline/runtime/loading_loop.hpp"
#include "scenes.hpp"

namespace dem::pipeline {
namespace {

using nlohmann::json;
using test::Boundary;
using test::make_scene;
using test::ScratchDir;

constexpr uint64_t kSampleInterval = 50;  // steps
constexpr double kTarget = 2e-4;          // inertial number
constexpr double kFloorPa = 1e3;
constexpr double kCapPerS = 40.0;

json adaptive_config(const std::string& mode) {
  json c = json::parse(R"({"name": "unit", "material": {}, "specimen": {"n_grains": 48},
                           "cyclic": {"strain_rate": 2.0}})");
  c["numerics"] = {{"sample_interval", kSampleInterval}, {"max_inertial_number", 1e-3}};
  c["monotonic"] = {{"strain_rate", kCapPerS},
                    {"rate_mode", mode},
                    {"target_inertial_number", kTarget},
                    {"rate_floor_pressure", kFloorPa}};
  return resolve(c);
}

StageRun walls_run(const std::string& mode) {
  StageRun run;
  run.stage = "adaptive_rate_test";
  run.config = adaptive_config(mode);
  run.system = make_scene(Boundary::walls);
  return run;
}

// The stage protocol's loop body, as dem-shear runs it (positive shear).
void shear_steps(LoadingLoop& loop, const ShearRateControl& control, uint64_t steps) {
  for (uint64_t k = 0; k < steps; ++k) {
    loop.compute_forces();
    loop.adapt_shear_rate(control, +1);
    loop.advance();
  }
}

TEST(AdaptiveRate, FollowsTheInertialNumberFromPressureWithFloorAndCap) {
  StageRun run = walls_run("inertial");
  const ShearRateControl control = shear_rate_control(run.config, "monotonic");
  ASSERT_TRUE(control.inertial);
  EXPECT_EQ(control.max_rate_per_s, kCapPerS);
  EXPECT_EQ(control.target_inertial, kTarget);
  EXPECT_EQ(control.floor_pressure_pa, kFloorPa);
  LoadingLoop loop(run, loop_settings(run.config), "t", shear_displacement(run.system));
  const double d = mean_grain_diameter(run.system.particles);
  const double rho = run.system.material.density * run.system.numerics.mass_scale;
  const auto formula = [&](double p) { return kTarget / (d * std::sqrt(rho / p)); };
  for (double p : {1e5, 2e4, 3e3}) {
    ASSERT_LT(formula(p), kCapPerS) << p;
    EXPECT_DOUBLE_EQ(loop.controlled_shear_rate(control, p), formula(p)) << p;
    // The rate is the one whose inertial number (the series' definition) is the target.
    EXPECT_NEAR(inertial_number(loop.controlled_shear_rate(control, p), d, rho, p), kTarget,
                1e-12 * kTarget);
  }
  // Below the floor (a liquefied specimen) the rate stays at the floor's.
  EXPECT_DOUBLE_EQ(loop.controlled_shear_rate(control, 10.0), formula(kFloorPa));
  EXPECT_DOUBLE_EQ(loop.controlled_shear_rate(control, -5.0), formula(kFloorPa));
  // Stiff states are capped by the configured rate.
  EXPECT_EQ(loop.controlled_shear_rate(control, 1e12), kCapPerS);

  StageRun fixed_run = walls_run("fixed");
  const ShearRateControl fixed = shear_rate_control(fixed_run.config, "monotonic");
  EXPECT_FALSE(fixed.inertial);
  LoadingLoop fixed_loop(fixed_run, loop_settings(fixed_run.config), "t", 0.0);
  EXPECT_EQ(fixed_loop.controlled_shear_rate(fixed, 1e5), kCapPerS);
  EXPECT_EQ(fixed_loop.controlled_shear_rate(fixed, 1.0), kCapPerS);
}

// Every sample sets the rate that the next sample records: rate_k = f(p_{k-1}).
TEST(AdaptiveRate, EachSampleSetsTheRateFromItsPressure) {
  StageRun run = walls_run("inertial");
  const ShearRateControl control = shear_rate_control(run.config, "monotonic");
  const double scene_rate = current_rates(run.system).shear;  // the scene's own wall motion
  LoadingLoop loop(run, loop_settings(run.config), "t", shear_displacement(run.system));
  shear_steps(loop, control, 6 * kSampleInterval + 1);
  loop.finish();
  const CheckpointExtras::Series& series = run.extras.series.back();
  ASSERT_EQ(series.rows.size(), 7u);
  const auto column = [&](const std::string& name) {
    const auto it = std::find(series.columns.begin(), series.columns.end(), name);
    EXPECT_NE(it, series.columns.end()) << name;
    return static_cast<size_t>(it - series.columns.begin());
  };
  const size_t rate = column("shear_rate"), p = column("p"), step = column("step");
  EXPECT_EQ(series.rows[0][rate], scene_rate) << "the first forces see the input's rate";
  double lowest = kCapPerS, highest = 0.0;
  for (size_t k = 1; k < series.rows.size(); ++k) {
    EXPECT_EQ(series.rows[k][step] - series.rows[k - 1][step], double(kSampleInterval));
    const double pk = series.rows[k - 1][p];
    ASSERT_GT(pk, kFloorPa) << "the scene should be loaded above the floor";
    const double expected = loop.controlled_shear_rate(control, pk);
    // Read back from the wall velocities: equal to rounding.
    EXPECT_NEAR(series.rows[k][rate], expected, 1e-12 * expected) << k;
    lowest = std::min(lowest, series.rows[k][rate]);
    highest = std::max(highest, series.rows[k][rate]);
  }
  EXPECT_LT(highest, kCapPerS);
  EXPECT_GT(highest, lowest) << "p' changed, so should the rate";
}

// 2n steps in one run and n + checkpoint + restore + n (n a multiple of the sample interval,
// where a stage's first sample falls on a scheduled one) give the same state, bit for bit.
TEST(AdaptiveRate, CheckpointSplitAtASampleContinuesBitExactly) {
  ScratchDir dir;
  constexpr uint64_t n = 8 * kSampleInterval;
  StageRun whole = walls_run("inertial");
  const ShearRateControl control = shear_rate_control(whole.config, "monotonic");
  const double reference = shear_displacement(whole.system);
  {
    LoadingLoop loop(whole, loop_settings(whole.config), "whole", reference);
    shear_steps(loop, control, 2 * n);
  }

  StageRun first = walls_run("inertial");
  {
    LoadingLoop loop(first, loop_settings(first.config), "first", reference);
    shear_steps(loop, control, n);
  }
  const std::string path = dir.file("split.h5");
  write_checkpoint(path, first.system, first.extras);
  LoadedCheckpoint loaded = read_checkpoint(path);
  StageRun second;
  second.stage = "adaptive_rate_test";
  second.config = first.config;
  second.system = std::move(loaded.system);
  {
    LoadingLoop loop(second, loop_settings(second.config), "second", reference);
    shear_steps(loop, control, n);
  }
  ASSERT_NE(current_rates(whole.system).shear, 0.0);
  EXPECT_EQ(current_rates(second.system).shear, current_rates(whole.system).shear);
  EXPECT_EQ(second.system.step, whole.system.step);
  EXPECT_EQ(state_hash(second.system), state_hash(whole.system));
}

}  // namespace
}  // namespace dem::pipeline
