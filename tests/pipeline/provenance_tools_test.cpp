// End-to-end tests of dem-inspect, dem-provenance and the XDMF sidecar on a tiny lineage made
// with the stage binaries themselves. Each test builds only the stages it needs: ctest runs
// every test in its own process, so nothing can be shared between them.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "dem/measure.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/formats/contact_lines.hpp"
#include "dem/pipeline/formats/hdf5_file.hpp"
#include "dem/pipeline/formats/xdmf.hpp"
#include "dem/pipeline/runtime/stage_declaration.hpp"
#include "scenes.hpp"

extern char** environ;

namespace dem::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A folder per test (named after it), removed afterwards.
class TestDir {
 public:
  TestDir() {
    const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("dem_provenance_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TestDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

struct Outcome {
  int exit_code = -1;
  std::string out, err;
};

// Runs a program without a shell; `environment` entries ("NAME=value") are added to ours.
Outcome run_program(const std::vector<std::string>& arguments, const fs::path& log_dir,
                    const std::vector<std::string>& environment = {}) {
  static int counter = 0;
  const std::string tag = std::to_string(counter++);
  const std::string out_path = (log_dir / ("out_" + tag + ".txt")).string();
  const std::string err_path = (log_dir / ("err_" + tag + ".txt")).string();
  std::vector<char*> argv;
  for (const std::string& a : arguments) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::vector<char*> envp;
  for (char** e = environ; *e != nullptr; ++e) envp.push_back(*e);
  for (const std::string& e : environment) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&actions);
  Outcome outcome;
  if (spawned != 0) {
    ADD_FAILURE() << "cannot start " << arguments[0];
    return outcome;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  outcome.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  outcome.out = read_text(out_path);
  outcome.err = read_text(err_path);
  fs::remove(out_path);
  fs::remove(err_path);
  return outcome;
}

using test::count_of;

// A lineage that runs in about a second per stage: few grains, a fast generation (a higher
// inertial-number limit and generation pressure), short relaxation, one cycle.
class Lineage {
 public:
  explicit Lineage(const TestDir& dir) : dir_(dir) {
    const json config = {
        {"name", "tiny"},
        {"material", json::object()},
        {"numerics", {{"sample_interval", 200}, {"max_inertial_number", 0.01}, {"threads", 1}}},
        {"specimen", {{"n_grains", 150}, {"relax_steps", 500}, {"generation_pressure", 2e4}}},
        {"cyclic", {{"strain_rate", 5.0}, {"cycles", 1}}},
        {"monotonic", {{"strain_rate", 5.0}, {"max_strain", 0.002}}}};
    std::ofstream(config_path()) << config.dump(2);
  }
  std::string config_path() const { return dir_.file("tiny.json"); }

  // Runs one stage from the last output (if any) to `out`; returns its path.
  std::string stage(const std::string& executable, const std::string& out,
                    const std::vector<std::string>& extra = {}) {
    std::vector<std::string> command = {test::bin(executable), "--config", config_path(), "--out",
                                        dir_.file(out)};
    if (!last_.empty()) {
      command.push_back("--in");
      command.push_back(last_);
    }
    command.insert(command.end(), extra.begin(), extra.end());
    const Outcome outcome = run_program(command, dir_.path());
    EXPECT_EQ(outcome.exit_code, 0) << executable << ": " << outcome.err;
    last_ = dir_.file(out);
    ++events_;
    return last_;
  }
  size_t events() const { return events_; }

 private:
  const TestDir& dir_;
  std::string last_;
  size_t events_ = 0;
};

// ---- dem-inspect --------------------------------------------------------------------------

TEST(ProvenanceTools, InspectJsonSummarizesTheCheckpoint) {
  TestDir dir;
  Lineage lineage(dir);
  lineage.stage("dem-specimen", "specimen.h5");
  const std::string path = lineage.stage("dem-consolidate", "consolidated.h5");

  const Outcome outcome = run_program({test::bin("dem-inspect"), path, "--json"}, dir.path());
  ASSERT_EQ(outcome.exit_code, 0) << outcome.err;
  const json summary = json::parse(outcome.out);
  for (const char* key : {"n_particles", "n_contacts", "step", "time", "strain_zx", "stress", "p",
                          "tau", "void_ratio", "coordination", "state_hash", "n_events"})
    EXPECT_TRUE(summary.contains(key)) << key;
  ASSERT_EQ(summary["stress"].size(), 6u);
  for (const char* component : {"xx", "yy", "zz", "xy", "xz", "yz"})
    EXPECT_TRUE(summary["stress"][component].is_number()) << component;

  const LoadedCheckpoint checkpoint = read_checkpoint(path);
  EXPECT_EQ(summary["state_hash"], checkpoint.state_hash);
  EXPECT_EQ(summary["n_events"], lineage.events());
  EXPECT_EQ(summary["n_particles"], checkpoint.system.particles.size());
  EXPECT_EQ(summary["step"], checkpoint.system.step);
  EXPECT_DOUBLE_EQ(summary["time"].get<double>(), checkpoint.system.time);
  EXPECT_EQ(summary["kind"], "consolidated");
  EXPECT_EQ(summary["experiment"], "tiny");
  EXPECT_EQ(summary["engine_version"], checkpoint.extras.events.back()["engine_version"]);

  // The same numbers as measuring the state directly; forces on a copy, as the tool does.
  System measured = checkpoint.system;
  measured.compute_forces();
  const Measurements m = measure(measured);
  EXPECT_DOUBLE_EQ(summary["p"].get<double>(), m.p);
  EXPECT_DOUBLE_EQ(summary["tau"].get<double>(), m.tau);
  EXPECT_DOUBLE_EQ(summary["stress"]["zz"].get<double>(), m.stress(2, 2));
  EXPECT_DOUBLE_EQ(summary["stress"]["xz"].get<double>(), m.stress(0, 2));
  EXPECT_DOUBLE_EQ(summary["void_ratio"].get<double>(), m.void_ratio);
  EXPECT_DOUBLE_EQ(summary["coordination"].get<double>(), m.coordination);
  EXPECT_EQ(summary["n_contacts"], m.grain_contacts + m.wall_contacts);
  EXPECT_EQ(summary["n_grains"], m.grains);
  // Consolidated to the default 100 kPa.
  EXPECT_NEAR(summary["p"].get<double>(), 1e5, 2e4);
  // A consolidation ends where its strain reference is set.
  EXPECT_NEAR(summary["strain_zx"].get<double>(), 0.0, 1e-12);

  // Inspecting changed nothing: the file still reads and hashes the same.
  EXPECT_EQ(read_checkpoint(path).state_hash, checkpoint.state_hash);

  const Outcome table = run_program({test::bin("dem-inspect"), path}, dir.path());
  EXPECT_EQ(table.exit_code, 0) << table.err;
  EXPECT_NE(table.out.find("void ratio"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find(" Pa"), std::string::npos) << table.out;
}

TEST(ProvenanceTools, InspectRefusesMissingAndDamagedFilesInOneLine) {
  TestDir dir;
  const std::string damaged = dir.file("damaged.h5");
  std::ofstream(damaged) << "not a checkpoint";
  for (const std::string& path : {dir.file("missing.h5"), damaged}) {
    const Outcome outcome = run_program({test::bin("dem-inspect"), path, "--json"}, dir.path());
    EXPECT_EQ(outcome.exit_code, 1) << path;
    EXPECT_TRUE(outcome.out.empty()) << outcome.out;
    EXPECT_EQ(outcome.err.rfind("dem-inspect: error: ", 0), 0u) << outcome.err;
    EXPECT_EQ(count_of(outcome.err, "\n"), 1u) << outcome.err;
  }
}

// ---- dem-provenance verify ----------------------------------------------------------------

TEST(ProvenanceTools, VerifyReplaysTheWholeLineage) {
  TestDir dir;
  Lineage lineage(dir);
  lineage.stage("dem-specimen", "specimen.h5");
  lineage.stage("dem-consolidate", "consolidated.h5", {"--section", "consolidation"});
  lineage.stage("dem-cyclic", "cyclic.h5");
  // A negative target: the replay must pass it so that it does not read as an option.
  lineage.stage("dem-shear", "sheared.h5", {"--to-strain=-0.0005"});
  const std::string leaf = lineage.stage("dem-run", "run.h5", {"--steps", "40"});

  const std::string scratch = dir.file("replay");
  const Outcome outcome =
      run_program({test::bin("dem-provenance"), "verify", leaf, "--scratch", scratch}, dir.path());
  EXPECT_EQ(outcome.exit_code, 0) << outcome.out << outcome.err;
  EXPECT_EQ(count_of(outcome.out, "✓"), lineage.events() + 1) << outcome.out;
  EXPECT_EQ(count_of(outcome.out, "✗"), 0u) << outcome.out;
  // Built together with the stages: the same engine, so no version warning.
  EXPECT_EQ(outcome.err.find("replayed with engine"), std::string::npos) << outcome.err;

  // A --scratch folder is kept: the replayed states are there and equal the originals.
  const LoadedCheckpoint original = read_checkpoint(leaf);
  const std::string last = std::to_string(lineage.events() - 1);
  EXPECT_TRUE(fs::exists(fs::path(scratch) / "config_0.json"));
  EXPECT_EQ(read_checkpoint(scratch + "/state_" + last + ".h5").state_hash, original.state_hash);
}

// Generated from stages/declarations.json: every stage, with each argument it declares (each
// choice of a choice), runs on a tiny lineage, records the argument, and dem-provenance verify
// replays the whole lineage to the same state hashes. A stage whose arguments are all optional
// also runs with none.
TEST(ProvenanceTools, VerifyReplaysEveryDeclaredArgumentOfEveryStage) {
  TestDir dir;
  Lineage lineage(dir);
  // The states the cases start from, by kind.
  std::map<std::string, std::string> state_of_kind;
  state_of_kind["specimen"] = lineage.stage("dem-specimen", "specimen.h5");
  state_of_kind["consolidated"] = lineage.stage("dem-consolidate", "consolidated.h5");
  state_of_kind["cyclic"] = lineage.stage("dem-cyclic", "cyclic.h5");
  // A packing for a file-path argument: 27 grains on a cubic lattice, 0.1 mm apart.
  {
    std::ofstream csv(dir.file("packing.csv"));
    csv << "# Lx Ly Lz = 3e-4 3e-4 3e-4\n";
    for (int i = 0; i < 27; ++i)
      csv << (0.5 + i % 3) * 1e-4 << "," << (0.5 + (i / 3) % 3) * 1e-4 << ","
          << (0.5 + i / 9) * 1e-4 << ",4e-5\n";
  }

  struct Case {
    std::string flag_text;  // "" for the stage without arguments
    json recorded;          // the argument as the event must record it
    std::vector<std::string> kinds;
  };
  size_t verified = 0, arguments_covered = 0, arguments_declared = 0;
  for (const StageDeclaration& stage : stage_declarations()) {
    std::vector<Case> cases;
    bool all_optional = stage.one_of.empty();
    for (const StageArgument& a : stage.arguments) {
      ++arguments_declared;
      all_optional = all_optional && !a.required;
      const std::vector<std::string>& kinds =
          a.input_kinds.empty() ? stage.input_kinds : a.input_kinds;
      if (a.type == ArgumentType::choice) {
        for (const std::string& choice : a.choices)
          cases.push_back({a.flag + "=" + choice, {{a.key, choice}}, kinds});
      } else if (a.type == ArgumentType::text) {
        ASSERT_EQ(a.unit, "file path") << stage.executable << " " << a.flag
                                       << ": the test makes only packings for text arguments";
        const std::string path = dir.file(a.example.get<std::string>());
        cases.push_back({a.flag + "=" + path, {{a.key, path}}, kinds});
      } else {
        cases.push_back({a.flag + "=" + a.example.dump(), {{a.key, a.example}}, kinds});
      }
      ++arguments_covered;
    }
    if (all_optional) cases.push_back({"", json::object(), stage.input_kinds});

    for (const Case& c : cases) {
      const std::string name = stage.stage + "_" + std::to_string(verified);
      std::vector<std::string> command = {test::bin(stage.executable), "--config",
                                          lineage.config_path(), "--out", dir.file(name + ".h5")};
      if (!c.flag_text.empty()) command.push_back(c.flag_text);
      if (stage.needs_input) {
        std::string input;
        for (const std::string& kind :
             c.kinds.empty() ? std::vector<std::string>{"cyclic"} : c.kinds)
          if (input.empty() && state_of_kind.count(kind)) input = state_of_kind[kind];
        ASSERT_FALSE(input.empty())
            << stage.executable << " " << c.flag_text << ": no tiny state of the kinds it needs";
        command.push_back("--in");
        command.push_back(input);
      }
      const Outcome ran = run_program(command, dir.path());
      ASSERT_EQ(ran.exit_code, 0) << stage.executable << " " << c.flag_text << ": " << ran.err;
      const LoadedCheckpoint out = read_checkpoint(dir.file(name + ".h5"));
      const json& arguments = out.extras.events.back()["arguments"];
      for (const auto& [key, value] : c.recorded.items())
        EXPECT_EQ(arguments.value(key, json()), value) << stage.executable << " " << c.flag_text;

      const Outcome verify =
          run_program({test::bin("dem-provenance"), "verify", dir.file(name + ".h5")}, dir.path());
      EXPECT_EQ(verify.exit_code, 0) << stage.executable << " " << c.flag_text << ":\n"
                                     << verify.out << verify.err;
      EXPECT_EQ(count_of(verify.out, "✗"), 0u) << verify.out;
      EXPECT_EQ(count_of(verify.out, "✓"), out.extras.events.size() + 1) << verify.out;
      ++verified;
    }
  }
  EXPECT_EQ(arguments_covered, arguments_declared);
  EXPECT_GE(verified, stage_declarations().size());
}

TEST(ProvenanceTools, VerifyFailsWhenTheRecordedLineageWasAltered) {
  TestDir dir;
  Lineage lineage(dir);
  lineage.stage("dem-specimen", "specimen.h5");
  const std::string leaf = lineage.stage("dem-consolidate", "consolidated.h5");
  const LoadedCheckpoint original = read_checkpoint(leaf);

  // Rewriting the provenance leaves the System, and so the stored state hash, valid: only
  // the replay can tell.
  CheckpointExtras altered = original.extras;
  const std::string forged(64, '0');
  altered.events[0]["output_state_hash"] = forged;
  const std::string forged_path = dir.file("forged_output.h5");
  write_checkpoint(forged_path, original.system, altered);
  ASSERT_EQ(read_checkpoint(forged_path).state_hash, original.state_hash);

  // The default scratch folder goes under TMPDIR and is removed afterwards.
  const fs::path tmpdir = dir.path() / "tmp";
  fs::create_directories(tmpdir);
  const Outcome forged_output = run_program({test::bin("dem-provenance"), "verify", forged_path},
                                            dir.path(), {"TMPDIR=" + tmpdir.string()});
  EXPECT_NE(forged_output.exit_code, 0) << forged_output.out;
  EXPECT_NE(forged_output.out.find("✗ 1/2 specimen"), std::string::npos) << forged_output.out;
  EXPECT_NE(forged_output.out.find("expected " + forged), std::string::npos) << forged_output.out;
  EXPECT_TRUE(fs::is_empty(tmpdir));

  // A broken input chain is caught even though every replay reproduces its own record.
  altered = original.extras;
  altered.events[1]["input_state_hash"] = forged;
  const std::string broken_chain = dir.file("forged_input.h5");
  write_checkpoint(broken_chain, original.system, altered);
  const Outcome chain =
      run_program({test::bin("dem-provenance"), "verify", broken_chain}, dir.path());
  EXPECT_NE(chain.exit_code, 0) << chain.out;
  EXPECT_NE(chain.out.find("input hash chain broken"), std::string::npos) << chain.out;

  // A lineage cannot name an arbitrary program to run.
  altered = original.extras;
  altered.events[0]["executable"] = "/bin/sh";
  const std::string foreign = dir.file("foreign.h5");
  write_checkpoint(foreign, original.system, altered);
  const Outcome refused = run_program({test::bin("dem-provenance"), "verify", foreign}, dir.path());
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("not a dem-* stage"), std::string::npos) << refused.err;

  const Outcome show = run_program({test::bin("dem-provenance"), "show", leaf}, dir.path());
  EXPECT_EQ(show.exit_code, 0) << show.err;
  EXPECT_NE(show.out.find("[1/2 specimen]"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find("[2/2 consolidate]"), std::string::npos) << show.out;
  EXPECT_NE(show.out.find(original.state_hash.substr(0, 12)), std::string::npos) << show.out;
}

// A checkpoint of a small scene whose lineage is one crafted specimen event: for the replay's
// refusals, which need no stage to have run.
std::string crafted_checkpoint(const TestDir& dir, const std::string& name, const json& arguments) {
  const System system = test::make_scene(test::Boundary::walls);
  CheckpointExtras extras;
  extras.experiment = "crafted";
  extras.kind = "specimen";
  extras.controller = json::object();
  extras.model = json::object();
  extras.events = {{{"stage", "specimen"},
                    {"executable", "dem-specimen"},
                    {"engine_version", "crafted"},
                    {"arguments", arguments},
                    {"config", {{"name", "crafted"}}},
                    {"output_state_hash", std::string(64, 'a')},
                    {"status", "ok"}}};
  const std::string path = dir.file(name);
  write_checkpoint(path, system, extras);
  return path;
}

TEST(ProvenanceTools, VerifyReportsArgumentsItCannotReplayAndStagesThatFail) {
  TestDir dir;
  const std::string unknown = crafted_checkpoint(dir, "unknown.h5", {{"speed", 3}});
  const Outcome refused = run_program({test::bin("dem-provenance"), "verify", unknown}, dir.path());
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("cannot replay argument speed = 3"), std::string::npos) << refused.err;
  // A different engine is worth a warning, not a failure by itself.
  EXPECT_NE(refused.err.find("warning: events recorded by engine crafted"), std::string::npos)
      << refused.err;

  // dem-specimen declares no --steps: refused before anything runs.
  const std::string undeclared = crafted_checkpoint(dir, "undeclared.h5", {{"steps", 5}});
  const Outcome not_run =
      run_program({test::bin("dem-provenance"), "verify", undeclared}, dir.path());
  EXPECT_EQ(not_run.exit_code, 1);
  EXPECT_NE(not_run.err.find("cannot replay argument steps = 5: dem-specimen declares no such "
                             "argument"),
            std::string::npos)
      << not_run.err;
  // A declared argument of the wrong type is refused the same way.
  const std::string mistyped = crafted_checkpoint(dir, "mistyped.h5", {{"from_csv", 5}});
  const Outcome mistyped_run =
      run_program({test::bin("dem-provenance"), "verify", mistyped}, dir.path());
  EXPECT_EQ(mistyped_run.exit_code, 1);
  EXPECT_NE(mistyped_run.err.find("cannot replay argument from_csv = 5: not a file path"),
            std::string::npos)
      << mistyped_run.err;

  // A configuration the stage refuses (the crafted one has no material): the replay fails, and
  // says why in one line.
  const std::string failing = crafted_checkpoint(dir, "failing.h5", json::object());
  const Outcome failed = run_program({test::bin("dem-provenance"), "verify", failing}, dir.path());
  EXPECT_EQ(failed.exit_code, 1);
  EXPECT_NE(failed.out.find("✗ 1/1 specimen dem-specimen {}: replay failed: "
                            "dem-specimen exit status 1: "),
            std::string::npos)
      << failed.out;
  EXPECT_NE(failed.out.find("missing required section 'material'"), std::string::npos)
      << failed.out;
}

// ---- dem-provenance archive ---------------------------------------------------------------

TEST(ProvenanceTools, ArchiveBundlesEventsConfigsSeriesHashesAndFigures) {
  TestDir dir;
  Lineage lineage(dir);
  const std::string specimen = lineage.stage("dem-specimen", "specimen.h5");
  fs::create_directories(dir.path() / "figures");
  std::ofstream(dir.file("figures/fig3.svg")) << "<svg/>";

  const std::string tarball = dir.file("bundle.tar.gz");
  const Outcome outcome =
      run_program({test::bin("dem-provenance"), "archive", specimen, "--out", tarball}, dir.path());
  ASSERT_EQ(outcome.exit_code, 0) << outcome.err;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir.path()))
    EXPECT_EQ(entry.path().filename().string().find(".tmp."), std::string::npos)
        << "temporary left behind: " << entry.path();

  const Outcome listing = run_program({"tar", "tzf", tarball}, dir.path());
  ASSERT_EQ(listing.exit_code, 0) << listing.err;
  const std::string folder = "bundle/runs/tiny/specimen/";
  for (const std::string& member :
       {folder + "events.jsonl", folder + "config_0.json", folder + "hashes.txt",
        folder + "series/0_specimen.csv", std::string("bundle/runs/tiny/figures/fig3.svg")})
    EXPECT_NE(listing.out.find(member + "\n"), std::string::npos) << member << "\n" << listing.out;

  const LoadedCheckpoint checkpoint = read_checkpoint(specimen);
  const Outcome csv =
      run_program({"tar", "xzOf", tarball, folder + "series/0_specimen.csv"}, dir.path());
  const auto& series = checkpoint.extras.series.at(0);
  std::string header;
  for (const std::string& column : series.columns) header += (header.empty() ? "" : ",") + column;
  EXPECT_EQ(csv.out.substr(0, csv.out.find('\n')), header);
  EXPECT_EQ(count_of(csv.out, "\n"), series.rows.size() + 1);

  const Outcome hashes = run_program({"tar", "xzOf", tarball, folder + "hashes.txt"}, dir.path());
  EXPECT_NE(hashes.out.find("specimen.h5 " + checkpoint.state_hash), std::string::npos)
      << hashes.out;
  const Outcome events = run_program({"tar", "xzOf", tarball, folder + "events.jsonl"}, dir.path());
  EXPECT_EQ(json::parse(events.out.substr(0, events.out.find('\n'))),
            checkpoint.extras.events.at(0));

  // Nothing is written when an input is missing.
  const std::string refused_tarball = dir.file("refused.tar.gz");
  const Outcome refused = run_program({test::bin("dem-provenance"), "archive", specimen,
                                       dir.file("missing.h5"), "--out", refused_tarball},
                                      dir.path());
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_EQ(count_of(refused.err, "\n"), 1u) << refused.err;
  EXPECT_FALSE(fs::exists(refused_tarball));
}

// ---- XDMF sidecar -------------------------------------------------------------------------

TEST(ProvenanceTools, StagesWriteAnXdmfSidecarThatNamesTheCheckpointDatasets) {
  TestDir dir;
  Lineage lineage(dir);
  const std::string specimen = lineage.stage("dem-specimen", "specimen.h5");
  const std::string sidecar = dir.file("specimen.xmf");
  ASSERT_EQ(xdmf_sidecar_path(specimen), sidecar);
  ASSERT_TRUE(fs::exists(sidecar));
  const std::string xml = read_text(sidecar);

  // The stage drew the contacts from its state in memory; the state read back gives the same.
  const LoadedCheckpoint checkpoint = read_checkpoint(specimen);
  const size_t n = checkpoint.system.particles.size();
  const std::vector<ContactLine> contacts = grain_contact_lines(checkpoint.system);
  EXPECT_EQ(xml, xdmf_sidecar_text("specimen.h5", n, contacts));
  System measured = checkpoint.system;
  measured.compute_forces();
  EXPECT_EQ(contacts.size(), measure(measured).grain_contacts);
  EXPECT_GT(contacts.size(), 0u);

  EXPECT_NE(xml.find("Version=\"3.0\""), std::string::npos);
  EXPECT_NE(xml.find("GridType=\"Collection\" CollectionType=\"Spatial\""), std::string::npos);
  EXPECT_NE(xml.find("TopologyType=\"Polyvertex\" NumberOfElements=\"" + std::to_string(n)),
            std::string::npos);
  EXPECT_NE(xml.find("TopologyType=\"Polyline\" NumberOfElements=\"" +
                     std::to_string(contacts.size()) + "\" NodesPerElement=\"2\""),
            std::string::npos);
  EXPECT_EQ(count_of(xml, "GeometryType=\"XYZ\""), 2u);
  // By base name only, so that the pair can be moved together.
  EXPECT_EQ(xml.find(dir.path().string()), std::string::npos);

  // Every referenced dataset exists with the shape the sidecar declares.
  const hdf5::File file = hdf5::File::open_read_only(specimen);
  for (const char* vectors : {"position", "velocity", "angular_velocity"}) {
    EXPECT_NE(xml.find("Dimensions=\"" + std::to_string(n) +
                       " 3\" NumberType=\"Float\" "
                       "Precision=\"8\">specimen.h5:/particles/" +
                       vectors + "<"),
              std::string::npos)
        << vectors;
    EXPECT_EQ(file.read_vec3s(std::string("/particles/") + vectors, n).size(), n);
  }
  EXPECT_NE(xml.find("NumberType=\"Float\" Precision=\"8\">specimen.h5:/particles/radius<"),
            std::string::npos);
  EXPECT_EQ(file.read_vector<double>("/particles/radius", n).size(), n);
  EXPECT_NE(xml.find("NumberType=\"UChar\" Precision=\"1\">specimen.h5:/particles/kind<"),
            std::string::npos);
  EXPECT_EQ(file.read_vector<uint8_t>("/particles/kind", n).size(), n);
  EXPECT_NE(xml.find("NumberType=\"Int\" Precision=\"8\">specimen.h5:/particles/id<"),
            std::string::npos);
  EXPECT_EQ(file.read_vector<uint64_t>("/particles/id", n).size(), n);
  EXPECT_EQ(count_of(xml, "Format=\"HDF\""), 6u);
}

TEST(ProvenanceTools, XdmfSidecarEscapesTheFileNameAndNeverReplacesTheCheckpoint) {
  TestDir dir;
  const std::string odd = dir.file("a&b<c>.h5");
  write_xdmf_sidecar(odd, 7, {});
  const std::string xml = read_text(dir.file("a&b<c>.xmf"));
  EXPECT_NE(xml.find(">a&amp;b&lt;c&gt;.h5:/particles/position<"), std::string::npos) << xml;
  EXPECT_NE(xml.find("NumberOfElements=\"7\""), std::string::npos);

  const System scene = test::make_scene(test::Boundary::periodic);
  const std::string named_like_sidecar = dir.file("state.xmf");
  std::ofstream(named_like_sidecar) << "checkpoint bytes";
  EXPECT_THROW(write_xdmf_sidecar(named_like_sidecar, 7, {}), std::runtime_error);
  EXPECT_EQ(read_text(named_like_sidecar), "checkpoint bytes");
  EXPECT_FALSE(write_xdmf_sidecar_or_warn(named_like_sidecar, scene, "test"));

  // A folder that cannot be written: a warning, no exception.
  EXPECT_FALSE(write_xdmf_sidecar_or_warn(dir.file("no/such/folder/x.h5"), scene, "test"));
  EXPECT_TRUE(write_xdmf_sidecar_or_warn(dir.file("scene.h5"), scene, "test"));
  EXPECT_TRUE(fs::exists(dir.file("scene.xmf")));
}

TEST(ProvenanceTools, AStageLaunchedBySlurmRecordsItsJobAndNode) {
  TestDir dir;
  Lineage lineage(dir);
  const std::string config = lineage.config_path();
  const Outcome local = run_program(
      {test::bin("dem-specimen"), "--config", config, "--out", dir.file("local.h5")}, dir.path());
  ASSERT_EQ(local.exit_code, 0) << local.err;
  const Outcome slurm =
      run_program({test::bin("dem-specimen"), "--config", config, "--out", dir.file("slurm.h5")},
                  dir.path(), {"SLURM_JOB_ID=4242", "SLURM_STEP_ID=0", "SLURMD_NODENAME=node7"});
  ASSERT_EQ(slurm.exit_code, 0) << slurm.err;

  std::ifstream log(dir.file("events.jsonl"));
  std::vector<json> events;
  for (std::string line; std::getline(log, line);) events.push_back(json::parse(line));
  ASSERT_EQ(events.size(), 2u);
  EXPECT_FALSE(events[0].contains("slurm_job_id"));
  EXPECT_FALSE(events[0].contains("slurm_node"));
  EXPECT_EQ(events[1].value("slurm_job_id", ""), "4242");
  EXPECT_EQ(events[1].value("slurm_step_id", ""), "0");
  EXPECT_EQ(events[1].value("slurm_node", ""), "node7");
  // Where a stage ran never changes what it computed.
  EXPECT_EQ(events[0]["output_state_hash"], events[1]["output_state_hash"]);
}

// A batch system cancels or pre-empts a job with SIGTERM: the stage stops at its next step,
// records why and exits 143 (128 + SIGTERM), and leaves neither its output nor a temporary.
TEST(ProvenanceTools, AStageStoppedBySigtermRecordsAFailedEventAndWritesNothing) {
  TestDir dir;
  Lineage lineage(dir);
  const std::string specimen = lineage.stage("dem-specimen", "specimen.h5");
  const std::string out = dir.file("long.h5");
  const std::vector<std::string> arguments = {test::bin("dem-run"),
                                              "--config",
                                              lineage.config_path(),
                                              "--in",
                                              specimen,
                                              "--out",
                                              out,
                                              "--steps",
                                              "2000000000"};
  std::vector<char*> argv;
  for (const std::string& a : arguments) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const std::string err_path = dir.file("long.err");
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&actions);
  // Long enough for the stage to read its input and start stepping.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  ASSERT_EQ(kill(pid, SIGTERM), 0);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
  EXPECT_EQ(WEXITSTATUS(status), 128 + SIGTERM);
  const std::string err = read_text(err_path);
  EXPECT_NE(err.find("dem-run: error: terminated by SIGTERM at step "), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out));
  for (const auto& entry : fs::directory_iterator(dir.path()))
    EXPECT_EQ(entry.path().filename().string().find("long.h5"), std::string::npos) << entry.path();

  std::ifstream log(dir.file("events.jsonl"));
  json last;
  for (std::string line; std::getline(log, line);) last = json::parse(line);
  EXPECT_EQ(last.value("status", ""), "failed");
  EXPECT_EQ(last.value("signal", 0), SIGTERM);
  EXPECT_NE(last.value("error", "").find("terminated by SIGTERM"), std::string::npos);
  EXPECT_GT(last.value("steps", 0), 0);
}

}  // namespace
}  // namespace dem::pipeline
