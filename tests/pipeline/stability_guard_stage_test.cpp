// The stability guards seen from the command line: a stage whose integration blows up, or
// whose servo never converges, stops with a one-line error naming the step, leaves its state in
// <out>.diagnostic.h5, writes no output, records the failure and never touches its input.
#include <sys/wait.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dem/pipeline/configuration/config.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/runtime/stage.hpp"
#include "scenes.hpp"

namespace dem::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct StageOutcome {
  int exit_code = -1;
  std::string err;
};

// Runs `arguments` (no shell quoting needed: the scratch paths hold no spaces) with stderr
// captured.
StageOutcome run(const std::vector<std::string>& arguments, const test::ScratchDir& dir) {
  std::string command;
  for (const std::string& a : arguments) command += "'" + a + "' ";
  const std::string err = dir.file("stderr.txt");
  const int raw = std::system((command + ">/dev/null 2>'" + err + "'").c_str());
  StageOutcome outcome;
  if (raw != -1 && WIFEXITED(raw)) outcome.exit_code = WEXITSTATUS(raw);
  outcome.err = test::read_whole_file(err);
  return outcome;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// A specimen that takes about a second: few grains, a fast generation, a short relaxation.
class GuardStage : public ::testing::Test {
 protected:
  void SetUp() override {
    const json config = {
        {"name", "guard"},
        {"material", json::object()},
        {"numerics", {{"sample_interval", 200}, {"max_inertial_number", 0.01}, {"threads", 1}}},
        {"specimen", {{"n_grains", 150}, {"relax_steps", 500}, {"generation_pressure", 2e4}}},
        {"cyclic", {{"strain_rate", 5.0}}},
        {"monotonic", {{"strain_rate", 5.0}}}};
    std::ofstream(config_path()) << config.dump(2);
    const StageOutcome made =
        run({test::bin("dem-specimen"), "--config", config_path(), "--out", specimen()}, dir_);
    ASSERT_EQ(made.exit_code, 0) << made.err;
  }
  std::string config_path() const { return dir_.file("guard.json"); }
  std::string specimen() const { return dir_.file("specimen.h5"); }
  std::vector<json> events() const {
    std::vector<json> out;
    for (const std::string& line : lines_of(test::read_whole_file(dir_.file("events.jsonl"))))
      out.push_back(json::parse(line));
    return out;
  }
  // The failure contract shared by every trip; returns the error line.
  std::string expect_failed_without_output(const StageOutcome& outcome, const std::string& exe,
                                           const std::string& out, const std::string& input_bytes) {
    EXPECT_NE(outcome.exit_code, 0) << outcome.err;
    std::vector<std::string> errors;
    for (const std::string& line : lines_of(outcome.err))
      if (line.rfind(exe + ": error:", 0) == 0) errors.push_back(line);
    EXPECT_EQ(errors.size(), 1u) << outcome.err;
    if (errors.empty()) return "";
    const std::regex format(exe + ": error: step [0-9]+: [^:]+: [^=]+ = \\S+ \\(limit[^)]*\\).*");
    EXPECT_TRUE(std::regex_match(errors[0], format)) << errors[0];
    EXPECT_TRUE(fs::exists(diagnostic_path(out))) << outcome.err;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_EQ(test::read_whole_file(specimen()), input_bytes) << "the input was changed";
    const std::vector<json> log = events();
    EXPECT_FALSE(log.empty());
    if (!log.empty()) {
      const json& last = log.back();
      EXPECT_EQ(last["status"], "failed");
      EXPECT_TRUE(last.contains("guard")) << last.dump();
      EXPECT_EQ(last.value("diagnostic", ""), diagnostic_path(out));
      EXPECT_NE(errors[0].find(last["error"].get<std::string>()), std::string::npos);
    }
    return errors[0];
  }
  test::ScratchDir dir_;
};

TEST_F(GuardStage, BlownUpRunStopsWithADiagnosticFileAndNoOutput) {
  const std::string input_bytes = test::read_whole_file(specimen());
  const std::string out = dir_.file("run.h5");
  const StageOutcome outcome =
      run({test::bin("dem-run"), "--config", config_path(), "--in", specimen(), "--out", out,
           "--steps", "20000", "--set", "numerics.dt_factor=2", "--set", "numerics.force_dt=true"},
          dir_);
  const std::string error = expect_failed_without_output(outcome, "dem-run", out, input_bytes);
  std::printf("[ info ] %s\n", error.c_str());
  // The diagnostic file is a checkpoint of its own kind, never an input any stage accepts.
  if (fs::exists(diagnostic_path(out)) && error.find("non-finite") == std::string::npos) {
    const LoadedCheckpoint diagnostic = read_checkpoint(diagnostic_path(out));
    EXPECT_EQ(diagnostic.extras.kind, "diagnostic");
    EXPECT_EQ(diagnostic.extras.events.back()["status"], "failed");
    const StageOutcome refused =
        run({test::bin("dem-run"), "--config", config_path(), "--in", diagnostic_path(out), "--out",
             dir_.file("again.h5"), "--steps", "10"},
            dir_);
    EXPECT_NE(refused.exit_code, 0);
    EXPECT_NE(refused.err.find("is the diagnostic state of a failed stage"), std::string::npos)
        << refused.err;
    EXPECT_FALSE(fs::exists(dir_.file("again.h5")));
  }
}

TEST_F(GuardStage, SoundRunPassesTheGuardsEveryStep) {
  const std::string out = dir_.file("run.h5");
  const StageOutcome outcome =
      run({test::bin("dem-run"), "--config", config_path(), "--in", specimen(), "--out", out,
           "--steps", "300", "--set", "numerics.guard_interval=1"},
          dir_);
  EXPECT_EQ(outcome.exit_code, 0) << outcome.err;
  EXPECT_TRUE(fs::exists(out));
  EXPECT_FALSE(fs::exists(diagnostic_path(out)));
}

TEST_F(GuardStage, ServoOutOfStepsNamesTheStressReachedAndTheTarget) {
  const std::string input_bytes = test::read_whole_file(specimen());
  const std::string out = dir_.file("consolidated.h5");
  const StageOutcome outcome =
      run({test::bin("dem-consolidate"), "--config", config_path(), "--in", specimen(), "--out",
           out, "--set", "consolidation.max_steps=200"},
          dir_);
  const std::string error =
      expect_failed_without_output(outcome, "dem-consolidate", out, input_bytes);
  EXPECT_NE(error.find("consolidation stress servo"), std::string::npos) << error;
  EXPECT_NE(error.find("consolidation.max_steps = 200"), std::string::npos) << error;
  EXPECT_NE(error.find("vs target 100000 Pa"), std::string::npos) << error;
}

TEST(GuardConfig, DefaultsAndValidation) {
  const json minimal = {{"name", "unit"},
                        {"material", json::object()},
                        {"specimen", {{"n_grains", 10}}},
                        {"cyclic", {{"strain_rate", 1.0}}},
                        {"monotonic", {{"strain_rate", 1.0}}}};
  const json resolved = resolve(minimal);
  EXPECT_EQ(integer_at(resolved, "numerics.guard_interval"), 100);
  EXPECT_EQ(number_at(resolved, "numerics.max_energy_creation"), 0.5);
  const GuardLimits limits = guard_limits(resolved);
  EXPECT_EQ(limits.max_overlap_fraction, number_at(resolved, "numerics.max_overlap_fraction"));
  EXPECT_EQ(limits.max_energy_creation, 0.5);
  for (const char* bad : {"numerics.guard_interval=0", "numerics.max_energy_creation=0",
                          "numerics.max_energy_creation=-1", "numerics.guard_interval=1.5"}) {
    json config = minimal;
    EXPECT_THROW(
        {
          apply_override(config, bad);
          resolve(config);
        },
        ConfigError)
        << bad;
  }
}

}  // namespace
}  // namespace dem::pipeline
