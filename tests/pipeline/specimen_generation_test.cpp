// Generation to a pressure (specimen.generation_target = "pressure"): the jammed packing is
// held at generation_pressure by the consolidation servo until it is in equilibrium, so the
// specimen carries that stress, and its void ratio follows from the generation friction.
// Oracles: the servo's tolerance on the stress; and friction lets looser packings carry the
// load with fewer contacts, between the isostatic limits 2d = 6 (frictionless) and d + 1 = 4
// (infinite friction) per load-bearing grain (O'Hern et al. 2003; Silbert 2010).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../analysis/tool_runner.hpp"
#include "dem/measure.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/time_step.hpp"
#include "scenes.hpp"

namespace dem::pipeline {
namespace {

using analysis::test::run_command;
using analysis::test::tool;
using nlohmann::json;

constexpr double generation_pressure = 5e3;  // Pa
constexpr double servo_tolerance = 5e-3;     // consolidation.tolerance's default

// An 80-grain fully periodic specimen (no walls, whose contacts would not count as grain
// contacts) generated to a pressure, slowly, with the `specimen` and `consolidation` keys given.
json pressure_generation_config(const std::string& name, const json& specimen,
                                const json& consolidation = json::object()) {
  json config = {
      {"name", name},
      {"material", json::object()},
      {"numerics", {{"max_inertial_number", 0.01}, {"threads", 1}}},
      {"specimen", {{"n_grains", 80}, {"walls", false}, {"generation_target", "pressure"}}},
      {"cyclic", {{"strain_rate", 5.0}}},
      {"monotonic", {{"strain_rate", 5.0}}}};
  config["specimen"].update(specimen);
  if (!consolidation.empty()) config["consolidation"] = consolidation;
  return config;
}

// dem-specimen on `config`, written to dir/<name>.json, into dir/<name>.h5, its events into
// dir/<name>.jsonl.
auto generate_specimen(const test::ScratchDir& dir, const std::string& name, const json& config) {
  std::ofstream(dir.file(name + ".json")) << config.dump(2);
  return run_command(tool("dem-specimen") + " --config " + dir.file(name + ".json") + " --out " +
                         dir.file(name + ".h5") + " --events " + dir.file(name + ".jsonl"),
                     dir.path().string());
}

// A specimen generated at friction mu, from friction_onset_e on (0: from the start).
Measurements generate(const test::ScratchDir& dir, double mu, double friction_onset_e = 0.0) {
  json config = pressure_generation_config(
      "generation",
      {{"generation_pressure", generation_pressure},
       {"generation_mu", mu},
       {"friction_onset_void_ratio", friction_onset_e}},
      // A looser equilibrium than a consolidation's, which is not what is tested here.
      {{"unbalanced_ratio", 1e-3}, {"hold_steps", 500}});
  config["numerics"]["sample_interval"] = 500;
  const std::string name = "mu" + std::to_string(mu) + "_onset" + std::to_string(friction_onset_e);
  const auto result = generate_specimen(dir, name, config);
  EXPECT_EQ(result.status, 0) << result.err;
  if (result.status != 0) return {};
  LoadedCheckpoint loaded = read_checkpoint(dir.file(name + ".h5"));
  loaded.system.compute_forces();
  return measure(loaded.system);
}

TEST(SpecimenGeneration, FrictionLoosensThePackingAndLowersItsCoordination) {
  test::ScratchDir dir;
  const Measurements frictionless = generate(dir, 0.0);
  const Measurements frictional = generate(dir, 0.5);
  std::printf("[ info ] mu 0: e %.4f Z_m %.2f p %.0f Pa; mu 0.5: e %.4f Z_m %.2f p %.0f Pa\n",
              frictionless.void_ratio, frictionless.mechanical_coordination, frictionless.p,
              frictional.void_ratio, frictional.mechanical_coordination, frictional.p);
  // The servo's tolerance, and a little for the forces evaluated once more on reloading.
  for (const Measurements* m : {&frictionless, &frictional}) {
    EXPECT_NEAR(m->p, generation_pressure, 2 * servo_tolerance * generation_pressure);
    EXPECT_LT(m->mean_unbalanced_ratio, 1e-3);
  }
  EXPECT_GT(frictional.void_ratio, frictionless.void_ratio + 0.05);
  EXPECT_GT(frictional.mechanical_coordination, 4.0);
  EXPECT_LT(frictional.mechanical_coordination, frictionless.mechanical_coordination - 0.5);
  EXPECT_LT(frictionless.mechanical_coordination, 6.5);
}

// A frictionless gas compressed to e_s, denser than the frictional packing's jamming point but
// looser than the frictionless one's, is unjammed there; with friction switched on it jams at
// or below e_s, as a frictional packing: the onset sets the density, the friction the network.
TEST(SpecimenGeneration, FrictionOnsetVoidRatioSetsTheDensityOfAFrictionalPacking) {
  test::ScratchDir dir;
  const Measurements frictionless = generate(dir, 0.0);
  const Measurements frictional = generate(dir, 0.5);
  const double onset =
      frictional.void_ratio - 0.25 * (frictional.void_ratio - frictionless.void_ratio);
  const Measurements late = generate(dir, 0.5, onset);
  std::printf("[ info ] e: mu 0 %.4f, mu 0.5 %.4f, onset %.4f -> %.4f (Z_m %.2f)\n",
              frictionless.void_ratio, frictional.void_ratio, onset, late.void_ratio,
              late.mechanical_coordination);
  EXPECT_NEAR(late.p, generation_pressure, 2 * servo_tolerance * generation_pressure);
  // Jamming only compresses further; 0.005 for the servo's last adjustments.
  EXPECT_LT(late.void_ratio, onset + 0.005);
  EXPECT_GT(late.void_ratio, frictionless.void_ratio);
  // Between the frictional and the frictionless isostatic limits.
  EXPECT_GT(late.mechanical_coordination, 4.0);
  EXPECT_LT(late.mechanical_coordination, frictionless.mechanical_coordination);
}

TEST(SpecimenGeneration, AFrictionlessGasThatJamsAboveTheOnsetIsAnError) {
  test::ScratchDir dir;
  // A frictionless gas jams near e 0.6; an onset at 0.4 is never reached.
  const auto result =
      generate_specimen(dir, "onset",
                        pressure_generation_config(
                            "onset", {{"generation_mu", 0.5}, {"friction_onset_void_ratio", 0.4}}));
  EXPECT_EQ(result.status, 1);
  EXPECT_NE(result.err.find("raise the onset void ratio"), std::string::npos) << result.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("onset.h5")));
}

// A pressure hold cut short before its stresses ever hold within tolerance says so, and by how
// much they missed, instead of an unbalanced ratio that was never measured.
TEST(SpecimenGeneration, AHoldOutOfStepsSaysWhichCriterionItMissed) {
  test::ScratchDir dir;
  const auto result = generate_specimen(
      dir, "hold",
      pressure_generation_config("hold", {{"generation_mu", 0.0}}, {{"max_steps", 20}}));
  EXPECT_EQ(result.status, 1);
  EXPECT_NE(result.err.find("never held within consolidation.tolerance"), std::string::npos)
      << result.err;
  EXPECT_NE(result.err.find("worst axis error"), std::string::npos) << result.err;
  EXPECT_EQ(result.err.find("-1.0"), std::string::npos) << result.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("hold.h5")));
}

// The last provenance event's summary of a stage's events file.
json last_summary(const std::string& events_path) {
  const std::vector<std::string> lines =
      analysis::test::lines_of(test::read_whole_file(events_path));
  return lines.empty() ? json::object()
                       : json::parse(lines.back()).value("summary", json::object());
}

// Strong dashpots (beta 0.9, k_s = k_n) carry a stress that grows with the compression rate,
// 2 beta I sqrt(kappa) of p' in the affine estimate: here it passes 20 x the generation
// pressure at e ~ 0.8, far above any jamming point of mu 0.013. The stage stops the cell, sees
// the stress go, and reaches the target at a fraction of the rate, where a test of the stress
// alone would call it jammed.
TEST(SpecimenGeneration, TheDashpotsStressIsNotAJam) {
  test::ScratchDir dir;
  json config = pressure_generation_config(
      "viscous",
      {{"generation_target", "void_ratio"}, {"void_ratio", 0.70}, {"generation_mu", 0.013}});
  config["material"] = {{"beta_n", 0.9}, {"beta_s", 0.9}, {"dashpot_mode", 0}, {"ks", 3.3e4}};
  const auto result = generate_specimen(dir, "viscous", config);
  ASSERT_EQ(result.status, 0) << result.err;
  const json summary = last_summary(dir.file("viscous.jsonl"));
  EXPECT_NEAR(summary.at("void_ratio").get<double>(), 0.70, 1e-3);
  EXPECT_LT(summary.at("compression_rate_scale").get<double>(), 1.0);
}

// A frictional skeleton keeps its stress when the cell stops: still a jam, and the message
// says the cell was held.
TEST(SpecimenGeneration, AJamKeepsItsStressWithTheCellHeld) {
  test::ScratchDir dir;
  const auto result = generate_specimen(
      dir, "jam",
      pressure_generation_config(
          "jam",
          {{"generation_target", "void_ratio"}, {"void_ratio", 0.55}, {"generation_mu", 0.5}}));
  EXPECT_EQ(result.status, 1);
  EXPECT_NE(result.err.find("jammed at e"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("with the cell held"), std::string::npos) << result.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("jam.h5")));
}

// The first p' >= p_cap of a frictionless compression at the quasi-static rate is a cluster
// that these 80 grains let go of under the hold's servo (p' below a quarter of p_cap): it was
// not jammed, so the compression goes on at half the rate, and the packing that then reaches
// p_cap carries it in equilibrium.
TEST(SpecimenGeneration, AHoldThePackingLetsGoOfHandsBackToTheCompression) {
  test::ScratchDir dir;
  const auto result = generate_specimen(
      dir, "unjammed",
      pressure_generation_config("unjammed", {{"generation_mu", 0.0}},
                                 {{"unbalanced_ratio", 1e-3}, {"hold_steps", 500}}));
  ASSERT_EQ(result.status, 0) << result.err;
  const json summary = last_summary(dir.file("unjammed.jsonl"));
  EXPECT_EQ(summary.at("compression_rate_scale").get<double>(), 0.5);
  EXPECT_NEAR(summary.at("p").get<double>() / generation_pressure, 1.0, servo_tolerance);
}

// A weakly damped frictionless packing (fuzz-scenes random 236: beta_n 0.028, no shear
// dashpot, walls and a size ratio of 3; tiny with its settings) holds p_cap within the
// tolerance while the servo's corrections keep it vibrating: at the configured gain its
// unbalanced ratio stayed at 3.2e-3 from 2e7 to 5e7 steps. The hold halves its gain after 1e6
// steps held out of equilibrium, and this packing then settles within 2.5e6 steps. The scene
// is one trajectory: should an engine change let it settle before the patience runs out, the
// step count says so and the test needs another scene.
TEST(SpecimenGeneration, AHoldTheServoKeepsVibratingSettlesAtALowerGain) {
  test::ScratchDir dir;
  json config = {
      {"name", "vibrating"},
      {"material",
       {{"density", 2656.0},
        {"kn", 5951.07077367267},
        {"ks", 4524.359073912963},
        {"mu", 0.9638092459053009},
        {"mu_r", 0.22195868640805555},
        {"beta_n", 0.028471626879532353},
        {"beta_s", 0.0},
        {"dashpot_mode", 1}}},
      {"numerics",
       {{"max_inertial_number", 0.006329599982889905},
        {"skin_fraction", 0.27153177097318243},
        {"sample_interval", 500},
        {"threads", 1},
        {"seed", 959153}}},
      {"specimen",
       {{"n_grains", 200},
        {"void_ratio", 0.8270422937796353},
        {"walls", true},
        {"diameters", {1.0e-4, 1.7e-4, 3.0e-4}},
        {"mass_fractions", {0.29621005129102573, 0.2534962746755458, 0.45029367403342846}},
        {"wall_pebble_diameter", 1.7e-4},
        {"generation_target", "pressure"},
        {"generation_mu", 0.0},
        {"generation_mu_r", 0.0}}},
      {"consolidation", {{"tolerance", 1e-2}, {"hold_steps", 200}, {"max_steps", 2500000}}},
      {"cyclic", {{"strain_rate", 5.0}}},
      {"monotonic", {{"strain_rate", 5.0}}}};
  const auto result = generate_specimen(dir, "vibrating", config);
  ASSERT_EQ(result.status, 0) << result.err;
  const std::vector<std::string> events =
      analysis::test::lines_of(test::read_whole_file(dir.file("vibrating.jsonl")));
  ASSERT_FALSE(events.empty());
  EXPECT_GT(json::parse(events.back()).at("steps").get<uint64_t>(), 1000000u)
      << "settled before the hold's patience: the scene no longer tests the lower gain";
  const json summary = last_summary(dir.file("vibrating.jsonl"));
  EXPECT_NEAR(summary.at("p").get<double>() / generation_pressure, 1.0, 1e-2);
}

// A frictionless collapse that only a weak normal dashpot damps (beta_n 0.036, no shear
// dashpot while sliding) runs at weakly_damped_collapse_dt_factor: its closure is then 0.014
// on these 80 grains. At the default 0.8 the closure's measured (dt_factor)^2 law puts it at
// 0.05, as on the fuzz scene it was fitted on (0.044).
TEST(SpecimenGeneration, AWeaklyDampedFrictionlessCollapseClosesItsEnergy) {
  test::ScratchDir dir;
  json config = pressure_generation_config("weak", {{"generation_mu", 0.0}});
  config["material"] = {{"beta_n", 0.036}, {"beta_s", 0.0}, {"dashpot_mode", 3}};
  const auto result = generate_specimen(dir, "weak", config);
  ASSERT_EQ(result.status, 0) << result.err;
  const json summary = last_summary(dir.file("weak.jsonl"));
  EXPECT_NEAR(summary.at("dt_factor").get<double>(), weakly_damped_collapse_dt_factor(0.036),
              1e-12);
  EXPECT_LT(std::abs(summary.at("energy_closure").get<double>()), 0.02);
}

}  // namespace
}  // namespace dem::pipeline
