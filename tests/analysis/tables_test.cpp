// dem-series and dem-fabric on checkpoints written directly (no simulation): the lineage's
// series in one table, the fabric of a known scene, and clean failures on bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../pipeline/scenes.hpp"
#include "dem/measure.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/formats/series_csv.hpp"
#include "dem/pipeline/formats/state_hash.hpp"
#include "dem/pipeline/runtime/series_recorder.hpp"
#include "grain_contacts.hpp"
#include "tool_runner.hpp"

namespace dem::analysis {
namespace {

using dem::pipeline::CheckpointExtras;
using dem::pipeline::lineage_series_csv;
using dem::pipeline::test::Boundary;
using dem::pipeline::test::make_scene;
using dem::pipeline::test::ScratchDir;
using test::fields_of;
using test::lines_of;
using test::read_text;
using test::run_command;
using test::tool;

// Values that only %.17g brings back exactly.
double sample_value(size_t stage, size_t row, size_t column) {
  return (1.0 + column) / 3.0 + 0.1 * static_cast<double>(row) + 1e-7 * static_cast<double>(stage);
}

CheckpointExtras two_stage_extras() {
  CheckpointExtras extras;
  extras.experiment = "unit";
  extras.kind = "cyclic";
  extras.controller = {{"p0", 1e5}, {"residual_strain", -0.01}};
  extras.events = {{{"stage", "consolidate"}, {"summary", {{"void_ratio", 0.73}}}},
                   {{"stage", "cyclic"}, {"summary", {{"cycles", 1}}}}};
  const std::vector<std::string>& columns = dem::pipeline::series_columns();
  const char* names[] = {"consolidation", "cyclic"};
  const size_t rows[] = {3, 2};
  for (size_t k = 0; k < 2; ++k) {
    CheckpointExtras::Series series{names[k], columns, {}};
    for (size_t r = 0; r < rows[k]; ++r) {
      std::vector<double> row;
      for (size_t c = 0; c < columns.size(); ++c) row.push_back(sample_value(k, r, c));
      series.rows.push_back(row);
    }
    extras.series.push_back(series);
  }
  return extras;
}

TEST(LineageSeriesCsv, UnionOfColumnsWithGapsLeftEmpty) {
  const std::vector<CheckpointExtras::Series> series = {
      {"first", {"step", "p"}, {{1, 10}, {2, 20}}}, {"second", {"step", "tau"}, {{3, 0.5}}}};
  EXPECT_EQ(lineage_series_csv(series),
            "stage,segment,step,p,tau\n"
            "first,0,1,10,\n"
            "first,0,2,20,\n"
            "second,1,3,,0.5\n");
}

TEST(LineageSeriesCsv, QuotesNamesThatCsvWouldSplitAndRejectsRaggedRows) {
  EXPECT_EQ(lineage_series_csv({{"a,b", {"step"}, {{1}}}}), "stage,segment,step\n\"a,b\",0,1\n");
  EXPECT_THROW(lineage_series_csv({{"s", {"step", "p"}, {{1}}}}), std::invalid_argument);
}

TEST(DemSeries, TwoStageLineageInOneTableThatReadsBackExactly) {
  ScratchDir dir;
  const std::string checkpoint = dir.file("lineage.h5");
  const CheckpointExtras extras = two_stage_extras();
  dem::pipeline::write_checkpoint(checkpoint, make_scene(Boundary::walls), extras);
  const std::string csv = dir.file("series.csv"), meta = dir.file("lineage.json");
  const auto result = run_command(
      tool("dem-series") + " " + checkpoint + " --csv " + csv + " --json " + meta, dir.path());
  ASSERT_EQ(result.status, 0) << result.err;

  const std::vector<std::string> lines = lines_of(read_text(csv));
  ASSERT_EQ(lines.size(), 1u + 3u + 2u);
  const std::vector<std::string> header = fields_of(lines[0]);
  const std::vector<std::string>& columns = dem::pipeline::series_columns();
  ASSERT_EQ(header.size(), 2 + columns.size());
  EXPECT_EQ(header[0], "stage");
  EXPECT_EQ(header[1], "segment");
  for (const char* required :
       {"step", "time", "strain_zx", "p", "tau", "sigma_zz", "void_ratio", "coordination", "P_s",
        "P_r", "mechanical_coordination", "inertial_number", "kinetic_energy"})
    EXPECT_NE(std::find(header.begin(), header.end(), required), header.end()) << required;

  for (size_t line = 1; line < lines.size(); ++line) {
    const size_t stage = line <= 3 ? 0 : 1, row = line <= 3 ? line - 1 : line - 4;
    const std::vector<std::string> fields = fields_of(lines[line]);
    ASSERT_EQ(fields.size(), header.size()) << lines[line];
    EXPECT_EQ(fields[0], stage == 0 ? "consolidation" : "cyclic");
    EXPECT_EQ(fields[1], std::to_string(stage));
    for (size_t c = 0; c < columns.size(); ++c)
      EXPECT_EQ(std::strtod(fields[2 + c].c_str(), nullptr), sample_value(stage, row, c))
          << header[2 + c] << " of line " << line;
  }

  const nlohmann::json lineage = nlohmann::json::parse(read_text(meta));
  EXPECT_EQ(lineage["state_hash"], dem::pipeline::read_checkpoint(checkpoint).state_hash);
  EXPECT_EQ(lineage["experiment"], "unit");
  EXPECT_EQ(lineage["kind"], "cyclic");
  EXPECT_EQ(lineage["controller"]["residual_strain"], -0.01);
  ASSERT_EQ(lineage["segments"].size(), 2u);
  EXPECT_EQ(lineage["segments"][1]["stage"], "cyclic");
  EXPECT_EQ(lineage["segments"][0]["rows"], 3);
  ASSERT_EQ(lineage["events"].size(), 2u);
  EXPECT_EQ(lineage["events"][0]["summary"]["void_ratio"], 0.73);
}

TEST(DemSeries, BadInputFailsWithOneLineAndWritesNothing) {
  ScratchDir dir;
  const std::string csv = dir.file("out.csv");
  auto result =
      run_command(tool("dem-series") + " " + dir.file("absent.h5") + " --csv " + csv, dir.path());
  EXPECT_NE(result.status, 0);
  EXPECT_EQ(result.err.rfind("dem-series: error: ", 0), 0u) << result.err;
  EXPECT_EQ(lines_of(result.err).size(), 1u) << result.err;
  EXPECT_FALSE(std::filesystem::exists(csv));

  const std::string checkpoint = dir.file("lineage.h5");
  dem::pipeline::write_checkpoint(checkpoint, make_scene(Boundary::walls), two_stage_extras());
  result = run_command(tool("dem-series") + " " + checkpoint, dir.path());  // --csv missing
  EXPECT_NE(result.status, 0);
  result =
      run_command(tool("dem-series") + " " + checkpoint + " --csv " + csv + " --bogus", dir.path());
  EXPECT_NE(result.status, 0);
  EXPECT_FALSE(std::filesystem::exists(csv));
}

TEST(GrainContacts, MatchesTheMeasurementsAndLeavesTheStateAsRead) {
  const System scene = make_scene(Boundary::walls);
  const std::string before = dem::pipeline::state_hash(scene);
  const GrainContacts contacts = grain_contacts(scene);
  EXPECT_EQ(dem::pipeline::state_hash(scene), before);
  System measured = scene;
  measured.compute_forces();
  const Measurements m = measure(measured);
  ASSERT_GT(m.grain_contacts, 0u);
  EXPECT_EQ(contacts.normals.size(), m.grain_contacts);
  EXPECT_EQ(contacts.grains, m.grains);
  for (size_t c = 0; c < contacts.normals.size(); ++c) {
    EXPECT_NEAR(contacts.normals[c].norm(), 1.0, 1e-12);
    EXPECT_GT(contacts.normal_forces[c], 0.0);
  }
}

TEST(DemFabric, HistogramAndTensorOfACheckpoint) {
  ScratchDir dir;
  const std::string checkpoint = dir.file("scene.h5");
  const System scene = make_scene(Boundary::walls);
  dem::pipeline::write_checkpoint(checkpoint, scene, two_stage_extras());
  const size_t expected_contacts = grain_contacts(scene).normals.size();

  for (const char* weight : {"count", "force"}) {
    SCOPED_TRACE(weight);
    const std::string csv = dir.file(std::string("fabric_") + weight + ".csv");
    const auto result =
        run_command(tool("dem-fabric") + " " + checkpoint + " --plane xz --bins 36 --csv " + csv +
                        " --json --weight " + weight,
                    dir.path());
    ASSERT_EQ(result.status, 0) << result.err;
    const std::vector<std::string> lines = lines_of(read_text(csv));
    ASSERT_EQ(lines.size(), 37u);
    EXPECT_EQ(lines[0], "bin_deg_lo,bin_deg_hi,count,weight,fraction,fraction_paper_angle");
    double sum = 0.0, paper_sum = 0.0, count = 0.0;
    std::vector<double> fraction;
    for (size_t b = 1; b < lines.size(); ++b) {
      const std::vector<std::string> f = fields_of(lines[b]);
      ASSERT_EQ(f.size(), 6u);
      EXPECT_EQ(std::stod(f[0]), 10.0 * (b - 1));
      EXPECT_EQ(std::stod(f[1]), 10.0 * b);
      count += std::stod(f[2]);
      fraction.push_back(std::stod(f[4]));
      sum += fraction.back();
      paper_sum += std::stod(f[5]);
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    EXPECT_NEAR(paper_sum, 1.0, 1e-12);
    EXPECT_EQ(count, 2.0 * expected_contacts);
    for (size_t b = 0; b < 18; ++b) EXPECT_NEAR(fraction[b], fraction[b + 18], 1e-15);

    const nlohmann::json out = nlohmann::json::parse(result.out);
    EXPECT_EQ(out["N_c"], expected_contacts);
    EXPECT_EQ(out["weight"], weight);
    EXPECT_EQ(out["plane"], "xz");
    EXPECT_EQ(out["state_hash"], dem::pipeline::read_checkpoint(checkpoint).state_hash);
    EXPECT_EQ(out["residual_strain"], -0.01);
    double trace = 0.0;
    for (int i = 0; i < 3; ++i) trace += out["F"][i][i].get<double>();
    EXPECT_NEAR(trace, 1.0, 1e-12);
    EXPECT_NEAR(out["a_xz"].get<double>(), 7.5 * out["F"][0][2].get<double>(), 1e-12);
    EXPECT_GE(out["principal"][0]["value"].get<double>(),
              out["principal"][1]["value"].get<double>());
    EXPECT_TRUE(out["angle_convention"]["paper"].is_string());
    EXPECT_EQ(out["histogram"].size(), 36u);
  }
}

TEST(DemFabric, BadOptionsFailWithOneLine) {
  ScratchDir dir;
  const std::string checkpoint = dir.file("scene.h5");
  dem::pipeline::write_checkpoint(checkpoint, make_scene(Boundary::walls), two_stage_extras());
  const std::string csv = dir.file("fabric.csv");
  for (const std::string& options :
       {std::string("--plane xq --csv ") + csv, std::string("--weight mass --csv ") + csv,
        std::string("--bins 0 --csv ") + csv, std::string("--bins many --csv ") + csv,
        std::string("")}) {
    SCOPED_TRACE(options);
    const auto result =
        run_command(tool("dem-fabric") + " " + checkpoint + " " + options, dir.path());
    EXPECT_NE(result.status, 0);
    EXPECT_FALSE(result.err.empty());
    EXPECT_FALSE(std::filesystem::exists(csv));
  }
  const auto missing =
      run_command(tool("dem-fabric") + " " + dir.file("absent.h5") + " --json", dir.path());
  EXPECT_EQ(missing.status, 1);
  EXPECT_EQ(missing.err.rfind("dem-fabric: error: ", 0), 0u) << missing.err;
  EXPECT_EQ(lines_of(missing.err).size(), 1u);
}

}  // namespace
}  // namespace dem::analysis
