// The stage declarations (stages/declarations.json, compiled in), their replay words and the
// typed record a stage leaves for the next (CarriedState).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "dem/pipeline/runtime/carried_state.hpp"
#include "dem/pipeline/runtime/stage_arguments.hpp"
#include "dem/pipeline/runtime/stage_declaration.hpp"

namespace dem::pipeline {
namespace {

using nlohmann::json;

TEST(StageDeclaration, EveryStageIsDeclaredOnceWithItsArgumentsTypedAndItsUses) {
  const std::vector<StageDeclaration>& stages = stage_declarations();
  ASSERT_EQ(stages.size(), 5u);
  const StageDeclaration& shear = stage_declaration("dem-shear");
  EXPECT_EQ(shear.stage, "shear");
  ASSERT_NE(shear.argument("to_strain"), nullptr);
  EXPECT_EQ(shear.argument("to_strain")->type, ArgumentType::real);
  EXPECT_EQ(shear.argument("monotonic")->choices, (std::vector<std::string>{"+", "-"}));
  EXPECT_EQ(stage_declaration("dem-run").argument("steps")->type, ArgumentType::count);
  EXPECT_FALSE(stage_declaration("dem-specimen").needs_input);
  EXPECT_THROW(stage_declaration("dem-nothing"), std::invalid_argument);
  // The generation holds its pressure with the consolidation's servo: its stamp must say so.
  const StageUse& specimen = stage_declaration("dem-specimen").uses.at(0);
  EXPECT_NE(std::find(specimen.sections.begin(), specimen.sections.end(), "consolidation"),
            specimen.sections.end());
}

TEST(StageDeclaration, ReplayWordsGiveEachRecordedArgumentBackExactly) {
  const StageDeclaration& shear = stage_declaration("dem-shear");
  // The double read back is the one recorded.
  const double strain = -0.1 / 3.0;
  const std::vector<std::string> words = replay_words(shear, {{"to_strain", strain}});
  ASSERT_EQ(words.size(), 1u);
  EXPECT_EQ(std::stod(words[0].substr(std::string("--to-strain=").size())), strain);
  EXPECT_EQ(replay_words(shear, {{"monotonic", "-"}}), (std::vector<std::string>{"--monotonic=-"}));
  EXPECT_EQ(replay_words(stage_declaration("dem-run"), {{"steps", 40u}}),
            (std::vector<std::string>{"--steps=40"}));
  try {
    replay_words(shear, {{"speed", 3}});
    FAIL() << "an undeclared argument replayed";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "cannot replay argument speed = 3: dem-shear declares no such argument");
  }
  EXPECT_THROW(replay_words(shear, {{"to_strain", "-0.01"}}), std::invalid_argument);
  EXPECT_THROW(replay_words(stage_declaration("dem-run"), {{"steps", -4}}), std::invalid_argument);
}

TEST(StageDeclaration, TheDeclaredChecksNameTheFlag) {
  const StageDeclaration& shear = stage_declaration("dem-shear");
  try {
    check_declared_arguments(shear, json::object(), "cyclic");
    FAIL() << "no target accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "give one of --to-strain, --travel or --monotonic");
  }
  try {
    check_declared_arguments(shear, {{"travel", 1.5}}, "cyclic");
    FAIL() << "a travel beyond 1 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "--travel must be in (0, 1] [1 (gamma_zx as a fraction)], got 1.5");
  }
  try {
    check_declared_arguments(shear, {{"monotonic", "+"}}, "cyclic");
    FAIL() << "a monotonic shear of a cyclic state accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "--monotonic needs a consolidated or reconsolidated state, got 'cyclic'");
  }
  EXPECT_NO_THROW(check_declared_arguments(shear, {{"to_strain", -0.02}}, "sheared"));
}

TEST(CarriedState, RoundTripsTheControllerJsonByteForByteAndKeepsUnknownKeys) {
  const json controller = {{"dt_basis", {{"density_scaling", 1.0}, {"dt_factor", 0.8}}},
                           {"p0", 100000.0},
                           {"recorded_pressures", {{"50000", {{"void_ratio", 0.71}}}}},
                           {"residual_strain", -0.0395},
                           {"strain_reference_m", 1.25e-5},
                           {"void_ratio", 0.7086},
                           {"from_an_older_stage", {1, 2, 3}}};
  const CarriedState state = carried_state_from(controller, "test");
  EXPECT_EQ(state.p0_pa, 100000.0);
  EXPECT_EQ(state.dt_basis, (StepBasis{0.8, 1.0}));
  EXPECT_EQ(carried_state_json(state).dump(), controller.dump());
  EXPECT_EQ(carried_state_json(carried_state_from(json(), "test")).dump(), "{}");
  try {
    carried_state_from({{"p0", "high"}}, "x.h5");
    FAIL() << "a text p0 accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "x.h5: controller key p0 = \"high\" is not a number");
  }
}

}  // namespace
}  // namespace dem::pipeline
