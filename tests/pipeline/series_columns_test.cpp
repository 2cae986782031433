// Each column of a sampled series holds the quantity its name says: a row written by the
// loading loop against the measurements of the same state, the inertial number against its
// formula at the sample's own p'.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include <nlohmann/json.hpp>

#include "dem/boundary_control.hpp"
#include "dem/measure.hpp"
#include "dem/pipeline/configuration/config.hpp"
#include "dem/pipeline/configuration/stage_settings.hpp"
#include "dem/pipeline/runtime/loading_loop.hpp"
#include "dem/pipeline/runtime/series_recorder.hpp"
#include "scenes.hpp"

namespace dem::pipeline {
namespace {

double column(const CheckpointExtras::Series& series, size_t row, const std::string& name) {
  const auto at = std::find(series.columns.begin(), series.columns.end(), name);
  EXPECT_NE(at, series.columns.end()) << name;
  return series.rows.at(row).at(at - series.columns.begin());
}

TEST(SeriesColumns, ASampleRowHoldsTheMeasurementsOfItsState) {
  StageRun run;
  run.stage = "series_columns_test";
  run.config = resolve(nlohmann::json::parse(
      R"({"name": "unit", "material": {}, "specimen": {"n_grains": 48},
          "cyclic": {"strain_rate": 3.0}, "monotonic": {"strain_rate": 3.0},
          "numerics": {"sample_interval": 1000000}})"));
  run.system = test::make_scene(test::Boundary::walls);
  const double rate = 3.0;  // 1/s
  set_rates(run.system, BoundaryRates{Vec3::Zero(), rate}, true);
  LoadingLoop loop(run, loop_settings(run.config), "t", shear_displacement(run.system));
  for (int k = 0; k < 20; ++k) {
    loop.compute_forces();
    loop.advance();
  }
  loop.compute_forces();
  const Measurements m = loop.sample();
  const Measurements again = measure(run.system);
  loop.finish();
  const CheckpointExtras::Series& series = run.extras.series.back();
  const size_t last = series.rows.size() - 1;
  EXPECT_EQ(column(series, last, "step"), static_cast<double>(run.system.step));
  EXPECT_EQ(column(series, last, "p"), m.p);
  EXPECT_EQ(column(series, last, "kinetic_energy"), again.kinetic_energy);
  EXPECT_EQ(column(series, last, "strain_energy"), again.strain_energy);
  EXPECT_EQ(column(series, last, "p_viscous"), again.p_viscous);
  EXPECT_EQ(column(series, last, "coordination"), again.coordination);
  // The rate is read back from the walls' velocities: equal to a few units in the last place.
  EXPECT_DOUBLE_EQ(column(series, last, "shear_rate"), rate);
  const double d = mean_grain_diameter(run.system.particles);
  const double rho = run.system.material.density * run.system.numerics.mass_scale;
  EXPECT_DOUBLE_EQ(column(series, last, "inertial_number"), inertial_number(rate, d, rho, m.p));
  EXPECT_GT(column(series, last, "inertial_number"), 0.0);
}

}  // namespace
}  // namespace dem::pipeline
