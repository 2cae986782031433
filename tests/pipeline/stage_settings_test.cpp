// The typed stage settings (stage_settings.hpp): each field is the resolved configuration's
// key, the servo defaults differ between consolidation and reconsolidation as the schema says,
// and a loading loop keeps the settings it was given when the configuration changes under it.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

#include "dem/boundary_control.hpp"
#include "dem/neighbor_search.hpp"
#include "dem/pipeline/configuration/config.hpp"
#include "dem/pipeline/configuration/stage_settings.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/runtime/loading_loop.hpp"
#include "dem/pipeline/runtime/stage.hpp"
#include "dem/time_step.hpp"
#include "scenes.hpp"

namespace dem::pipeline {
namespace {

using nlohmann::json;

json settings_config() {
  json c = json::parse(R"({"name": "unit", "material": {}, "specimen": {"n_grains": 48}})");
  c["numerics"] = {{"sample_interval", 7},        {"guard_interval", 3},
                   {"max_inertial_number", 2e-3}, {"energy_closure_warning", 0.05},
                   {"max_overlap_fraction", 0.2}, {"max_energy_creation", 0.3}};
  c["cyclic"] = {{"control", "strain"},
                 {"csr", 0.2},
                 {"max_strain", 0.08},
                 {"strain_amplitude", 3e-4},
                 {"cycles", 4},
                 {"samples_per_cycle", 40},
                 {"stop_at_liquefaction", true},
                 {"end", "residual_strain"},
                 {"end_strain", -0.05},
                 {"max_cycles", 12},
                 {"strain_rate", 2.5},
                 {"rate_mode", "inertial"},
                 {"target_inertial_number", 1e-4},
                 {"rate_floor_pressure", 500.0}};
  c["monotonic"] = {{"strain_rate", 4.0}, {"max_strain", 0.03}};
  c["reconsolidation"] = {{"p_target", 5e4}, {"hold_steps", 123}};
  return resolve(c);
}

TEST(StageSettings, EachFieldIsItsResolvedKey) {
  const json c = settings_config();
  const LoopSettings loop = loop_settings(c);
  EXPECT_EQ(loop.sample_interval, 7u);
  EXPECT_EQ(loop.guard_interval, 3u);
  EXPECT_EQ(loop.max_inertial_number, 2e-3);
  EXPECT_EQ(loop.energy_closure_warning, 0.05);
  EXPECT_EQ(loop.limits.max_overlap_fraction, 0.2);
  EXPECT_EQ(loop.limits.max_energy_creation, 0.3);

  const CyclicSettings cyclic = cyclic_settings(c);
  EXPECT_TRUE(cyclic.strain_control);
  EXPECT_EQ(cyclic.csr, 0.2);
  EXPECT_EQ(cyclic.max_strain, 0.08);
  EXPECT_EQ(cyclic.strain_amplitude, 3e-4);
  EXPECT_EQ(cyclic.cycles, 4);
  EXPECT_EQ(cyclic.samples_per_cycle, 40);
  EXPECT_TRUE(cyclic.stop_at_liquefaction);
  EXPECT_TRUE(cyclic.end_on_residual_strain);
  EXPECT_EQ(cyclic.end_strain, -0.05);
  EXPECT_EQ(cyclic.max_cycles, 12);
  EXPECT_TRUE(cyclic.rate.inertial);
  EXPECT_EQ(cyclic.rate.max_rate_per_s, 2.5);
  EXPECT_EQ(cyclic.rate.target_inertial, 1e-4);
  EXPECT_EQ(cyclic.rate.floor_pressure_pa, 500.0);

  const MonotonicSettings monotonic = monotonic_settings(c);
  EXPECT_EQ(monotonic.max_strain, 0.03);
  EXPECT_FALSE(monotonic.rate.inertial);  // the schema's default rate_mode is "fixed"
  EXPECT_EQ(monotonic.rate.max_rate_per_s, 4.0);
}

TEST(StageSettings, ServoSectionsKeepTheirOwnDefaults) {
  const json c = settings_config();
  const ServoSettings first = servo_settings(c, "consolidation");
  const ServoSettings again = servo_settings(c, "reconsolidation");
  // The reconsolidation takes a sheared specimen back to isotropic stress by default.
  EXPECT_FALSE(first.zero_shear_stress);
  EXPECT_TRUE(again.zero_shear_stress);
  EXPECT_EQ(again.p_target_pa, 5e4);
  EXPECT_EQ(again.hold_steps, 123u);
  EXPECT_EQ(first.p_target_pa, number_at(c, "consolidation.p_target"));
  EXPECT_EQ(first.max_steps, static_cast<uint64_t>(integer_at(c, "consolidation.max_steps")));
  EXPECT_EQ(first.record_pressures_pa, numbers_at(c, "consolidation.record_pressures"));
}

TEST(StageSettings, AServoIsRefusedWhereNoDashpotCanAct) {
  // The law dissipates by its dashpots or not at all in a packing at rest; dashpot_mode 2 and 3
  // cut the shear dashpot while sliding, which without friction is always.
  auto refused = [](double beta_n, double beta_s, int mode, double mu) {
    json c = settings_config();
    c["material"]["beta_n"] = beta_n;
    c["material"]["beta_s"] = beta_s;
    c["material"]["dashpot_mode"] = mode;
    c["specimen"]["generation_mu"] = mu;
    try {
      require_reachable_equilibrium(c, "consolidation", "specimen.generation_mu");
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refused(0.0, 0.0, 0, 0.36).find("material.beta_n = 0 and material.beta_s = 0"),
            std::string::npos);
  for (int mode : {2, 3}) {
    const std::string why = refused(0.0, 0.9, mode, 0.0);
    EXPECT_NE(why.find("material.dashpot_mode = " + std::to_string(mode)), std::string::npos);
    EXPECT_NE(why.find("specimen.generation_mu = 0"), std::string::npos);
    EXPECT_EQ(refused(0.0, 0.9, mode, 0.1), "");  // stuck contacts are damped
  }
  EXPECT_EQ(refused(0.0, 0.9, 0, 0.0), "");
  EXPECT_EQ(refused(0.0, 0.9, 1, 0.0), "");
  EXPECT_EQ(refused(0.01, 0.0, 3, 0.0), "");
}

TEST(StageSettings, ALoopSamplesAtTheIntervalItWasGivenWhateverTheConfigurationSaysLater) {
  StageRun run;
  run.stage = "stage_settings_test";
  run.config = settings_config();
  run.system = test::make_scene(test::Boundary::walls);
  LoadingLoop loop(run, loop_settings(run.config), "t", shear_displacement(run.system));
  // A protocol that went back to the configuration would see this.
  run.config["numerics"]["sample_interval"] = 1;
  for (int k = 0; k < 15; ++k) {
    loop.compute_forces();
    loop.advance();
  }
  loop.finish();
  // Samples at steps 0, 7 and 14.
  ASSERT_EQ(run.extras.series.size(), 1u);
  EXPECT_EQ(run.extras.series[0].rows.size(), 3u);
}

// The walled test scene after 20 steps, written as a consolidated checkpoint in dir: a stage's
// input.
std::string write_consolidated_scene(const test::ScratchDir& dir) {
  System s = test::make_scene(test::Boundary::walls);
  s.run(20);
  const std::string path = dir.file("in.h5");
  CheckpointExtras extras;
  extras.experiment = "unit";
  extras.kind = "consolidated";
  extras.controller = json::object();
  write_checkpoint(path, s, extras);
  return path;
}

// A stage whose skin is larger than its input's lists the pairs within its own: the rebuild
// criterion counts on that, and with the input's list pairs between the two skins came into
// contact unlisted.
TEST(StageNumerics, ALargerSkinThanTheInputsListsEveryPairWithinIt) {
  test::ScratchDir dir;
  const std::string path = write_consolidated_scene(dir);

  StageRun run;
  run.input = read_checkpoint(path);
  run.system = run.input->system;
  json c = json::parse(R"({"name": "unit", "material": {}, "specimen": {"n_grains": 48}})");
  // The scene's grains sit on a lattice of one diameter: the diagonal neighbours, 0.41
  // diameters apart, are within half a diameter and not within the input's 0.05.
  c["numerics"] = {{"skin_fraction", 0.5}};
  c["cyclic"] = {{"strain_rate", 10.0}};
  c["monotonic"] = {{"strain_rate", 10.0}};
  run.config = resolve(c);
  const size_t listed_before = run.system.pairs.size();
  apply_numerics(run);
  const System& t = run.system;
  std::vector<PairCandidate> within;
  find_pairs(t.reference_positions, t.particles.radius, t.particles.kind, t.reference_cell,
             t.numerics.skin, within);
  EXPECT_GT(within.size(), listed_before);
  EXPECT_EQ(t.pairs.size(), within.size());
}

// A stage of a nearly frictionless law with a weak normal dashpot runs at the step its
// accuracy needs (the generation's weakly damped collapse, fuzz-scenes random 178: a
// frictionless shear at beta_n 0.073 closed to 0.024 at dt_factor 0.8); Table 1's friction
// keeps dt_factor, and the carried basis names the factor used.
TEST(StageNumerics, AWeaklyDampedFrictionlessLawRunsAtItsAccurateStep) {
  test::ScratchDir dir;
  const std::string path = write_consolidated_scene(dir);
  for (double mu : {0.0, 0.36}) {
    StageRun run;
    run.input = read_checkpoint(path);
    run.system = run.input->system;
    json c = json::parse(R"({"name": "unit", "specimen": {"n_grains": 48}})");
    c["material"] = {{"mu", mu}, {"beta_n", 0.073}, {"beta_s", 0.0}};
    c["cyclic"] = {{"strain_rate", 10.0}};
    c["monotonic"] = {{"strain_rate", 10.0}};
    run.config = resolve(c);
    apply_numerics(run);
    const double factor = mu == 0.0 ? weakly_damped_collapse_dt_factor(0.073) : 0.8;
    EXPECT_NEAR(run.system.numerics.dt / critical_time_step(run.system), factor, 1e-12)
        << "mu " << mu;
    ASSERT_TRUE(run.carried.dt_basis.has_value());
    EXPECT_DOUBLE_EQ(run.carried.dt_basis->dt_factor, factor);
  }
  EXPECT_NEAR(weakly_damped_collapse_dt_factor(0.073), 0.4 * std::exp(1.65 * 0.073), 1e-12);
}

}  // namespace
}  // namespace dem::pipeline
