// The analysis chain on a real, tiny lineage made with the stage binaries: specimen (150
// grains) -> consolidation -> one cycle of cyclic shear, and monotonic shear both ways after
// the consolidation. Then `make -f analysis/figures.mk figures-only` on it, as `make figures`
// runs it: tables from dem-series/dem-fabric/dem-inspect, figures, and a report that names the
// checkpoints it lacks. One test: ctest runs each test in its own process, so a run could not
// be shared between tests.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../pipeline/scenes.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "tool_runner.hpp"

namespace dem::analysis {
namespace {

namespace fs = std::filesystem;
using dem::pipeline::test::ScratchDir;
using test::fields_of;
using test::lines_of;
using test::read_text;
using test::run_command;
using test::tool;

constexpr char tiny_config[] = R"({
  "name": "tiny_analysis",
  "material": { "density": 2656, "kn": 3.3e4, "ks": 1.65e4, "mu": 0.36, "mu_r": 0.25,
                "beta_n": 0.45, "beta_s": 0.45, "dashpot_mode": 0 },
  "numerics": { "dt_factor": 0.8, "max_inertial_number": 1e-3, "skin_fraction": 0.1,
                "sample_interval": 200, "threads": 1, "seed": 5 },
  "specimen": { "n_grains": 150, "void_ratio": 0.743, "relax_steps": 500 },
  "consolidation": { "p_target": 1e5, "tolerance": 1e-2, "hold_steps": 500,
                     "record_pressures": [5e4, 1e5] },
  "reconsolidation": { "p_target": 1e5, "tolerance": 1e-2, "hold_steps": 500 },
  "cyclic": { "csr": 0.25, "cycles": 1, "strain_rate": 20.0, "max_strain": 0.2 },
  "branches": { "residual_strains": [-0.004, 0.004], "names": ["b", "c"] },
  "monotonic": { "strain_rate": 20.0, "max_strain": 0.05 }
})";

struct SeriesTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  size_t column(const std::string& name) const {
    const auto it = std::find(header.begin(), header.end(), name);
    EXPECT_NE(it, header.end()) << name;
    return static_cast<size_t>(it - header.begin());
  }
};

SeriesTable read_series(const std::string& path) {
  SeriesTable table;
  const std::vector<std::string> lines = lines_of(read_text(path));
  if (lines.empty()) return table;
  table.header = fields_of(lines[0]);
  for (size_t k = 1; k < lines.size(); ++k) table.rows.push_back(fields_of(lines[k]));
  return table;
}

TEST(TinyRun, TablesFiguresAndReportOfAPartialStudy) {
  ScratchDir dir;
  const std::string config = dir.file("tiny_analysis.json");
  std::ofstream(config) << tiny_config;
  const std::string runs = dir.file("runs"), run = runs + "/tiny_analysis";
  fs::create_directories(run);
  const std::string stage_options = " --config " + config + " ";
  const auto stage = [&](const std::string& command) {
    const auto result = run_command(command, dir.path());
    ASSERT_EQ(result.status, 0) << command << "\n" << result.err;
  };
  stage(tool("dem-specimen") + stage_options + "--out " + run + "/specimen.h5");
  stage(tool("dem-consolidate") + stage_options + "--in " + run + "/specimen.h5 --out " + run +
        "/consolidated.h5");
  stage(tool("dem-cyclic") + stage_options + "--in " + run + "/consolidated.h5 --out " + run +
        "/a.h5");
  stage(tool("dem-shear") + stage_options + "--in " + run + "/consolidated.h5 --out " + run +
        "/mono_cons_pos.h5 --monotonic +");
  stage(tool("dem-shear") + stage_options + "--in " + run + "/consolidated.h5 --out " + run +
        "/mono_cons_neg.h5 --monotonic -");
  if (HasFatalFailure()) return;

  const std::string make = "make --no-print-directory -C " + std::string(DEM_SOURCE_DIR) +
                           " -f analysis/figures.mk EXP=tiny_analysis RUNS=" + runs +
                           " BIN=" + DEM_BIN_DIR + " PYTHON=/usr/bin/python3 ";
  const auto figures = run_command(make + "figures-only", dir.path());
  ASSERT_EQ(figures.status, 0) << figures.out << figures.err;
  const std::string tables = run + "/tables", out = run + "/figures";

  // The series of a.h5 holds its whole lineage, oldest first, and begins with exactly the
  // rows of consolidated.h5 (series are copied forward).
  const SeriesTable a = read_series(tables + "/a.series.csv");
  const SeriesTable consolidated = read_series(tables + "/consolidated.series.csv");
  ASSERT_FALSE(a.rows.empty());
  std::vector<std::string> stages;
  for (const auto& row : a.rows)
    if (stages.empty() || stages.back() != row[0]) stages.push_back(row[0]);
  EXPECT_EQ(stages, (std::vector<std::string>{"specimen", "consolidation", "cyclic"}));
  ASSERT_EQ(consolidated.header, a.header);
  ASSERT_LT(consolidated.rows.size(), a.rows.size());
  for (size_t r = 0; r < consolidated.rows.size(); ++r)
    ASSERT_EQ(consolidated.rows[r], a.rows[r]) << "row " << r;
  const size_t step = a.column("step"), segment = a.column("segment");
  for (size_t r = 1; r < a.rows.size(); ++r) {
    EXPECT_LE(std::stod(a.rows[r - 1][step]), std::stod(a.rows[r][step])) << "row " << r;
    EXPECT_LE(std::stoi(a.rows[r - 1][segment]), std::stoi(a.rows[r][segment])) << "row " << r;
  }

  // Positive shear gathers normals along its major principal stress, at 135 degrees in our
  // angle (45 in the paper's), so a_xz < 0 (physics.md 0 and 4.4); negative shear mirrors it.
  const nlohmann::json pos =
      nlohmann::json::parse(read_text(tables + "/mono_cons_pos.fabric.json"));
  const nlohmann::json neg =
      nlohmann::json::parse(read_text(tables + "/mono_cons_neg.fabric.json"));
  EXPECT_LT(pos["a_xz"].get<double>(), 0.0);
  EXPECT_GT(pos["fourier"]["theta_a_deg"].get<double>(), 90.0);
  EXPECT_GT(neg["a_xz"].get<double>(), 0.0);
  EXPECT_LT(neg["fourier"]["theta_a_deg"].get<double>(), 90.0);

  // cyclic.samples_per_cycle adds samples by the changes of tau and gamma: at least that many
  // over the cycle, and, since sampling only measures, the very same final state.
  stage(tool("dem-cyclic") + stage_options + "--in " + run + "/consolidated.h5 --out " +
        dir.file("a_dense.h5") + " --set cyclic.samples_per_cycle=100");
  if (HasFatalFailure()) return;
  const dem::pipeline::LoadedCheckpoint sparse = dem::pipeline::read_checkpoint(run + "/a.h5");
  const dem::pipeline::LoadedCheckpoint dense =
      dem::pipeline::read_checkpoint(dir.file("a_dense.h5"));
  EXPECT_EQ(dense.state_hash, sparse.state_hash);
  const size_t sparse_rows = sparse.extras.series.back().rows.size();
  const size_t dense_rows = dense.extras.series.back().rows.size();
  EXPECT_GE(dense_rows, 100u);
  EXPECT_GT(dense_rows, 2 * sparse_rows);
  // tau of the dense series never jumps by more than a share of the cycle's path between rows
  // (8 per cent of the amplitude: the criterion is 3, the 10-step checks add a few more).
  const auto& cyclic_series = dense.extras.series.back();
  const size_t tau_column = static_cast<size_t>(
      std::find(cyclic_series.columns.begin(), cyclic_series.columns.end(), "tau") -
      cyclic_series.columns.begin());
  ASSERT_LT(tau_column, cyclic_series.columns.size());
  const double amplitude = 0.25 * 1e5;
  for (size_t k = 1; k < dense_rows; ++k)
    EXPECT_LT(std::abs(cyclic_series.rows[k][tau_column] - cyclic_series.rows[k - 1][tau_column]),
              0.08 * amplitude)
        << "row " << k;

  // Figures 3-7 can be drawn from this run; 8 and 9 need reconsolidated states.
  const std::string a_hash = sparse.state_hash;
  for (const char* name : {"fig3_stress_path", "fig4_stress_strain", "fig5_sliding_rolling",
                           "fig6_coordination", "fig7_monotonic_a"}) {
    SCOPED_TRACE(name);
    EXPECT_TRUE(fs::exists(out + "/" + name + ".pdf"));
    ASSERT_TRUE(fs::exists(out + "/" + name + ".png"));
    const std::string png = read_text(out + "/" + name + ".png");
    EXPECT_NE(png.find("tiny_analysis"), std::string::npos) << "experiment not in the metadata";
    if (std::string(name) != "fig7_monotonic_a") {
      EXPECT_NE(png.find(a_hash), std::string::npos) << "state hash of a.h5 not in the metadata";
    }
  }
  const nlohmann::json index = nlohmann::json::parse(read_text(out + "/index.json"));
  std::vector<std::string> skipped;
  for (const auto& entry : index["skipped"]) skipped.push_back(entry["figure"]);
  EXPECT_EQ(skipped, (std::vector<std::string>{"fig8", "fig9"}));

  const std::string report = read_text(run + "/report.md");
  EXPECT_NE(report.find("# Report: experiment `tiny_analysis`"), std::string::npos);
  EXPECT_NE(report.find("**Missing checkpoints**"), std::string::npos);
  EXPECT_NE(report.find("`recon_a.h5`"), std::string::npos);
  EXPECT_NE(report.find("| grains | 150 |"), std::string::npos);
  EXPECT_NE(report.find("C_c = (e₅₀ − e₁₀₀)/log₁₀2"), std::string::npos);
  EXPECT_NE(report.find("](figures/fig3_stress_path.png)"), std::string::npos);
  EXPECT_NE(report.find("fig9 not drawn"), std::string::npos);

  // Tables are up to date now: a second make has no tool to run.
  const auto again = run_command(make + "-n figure-tables", dir.path());
  EXPECT_EQ(again.status, 0) << again.err;
  EXPECT_EQ(again.out.find("bin/dem-"), std::string::npos) << "tables would be remade:\n"
                                                           << again.out;
}

}  // namespace
}  // namespace dem::analysis
