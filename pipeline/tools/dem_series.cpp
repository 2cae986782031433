// dem-series X.h5 --csv OUT: the sampled series of every stage in a checkpoint's lineage as one
// CSV table (design.md, CLI contracts). Columns: stage (series name), segment (its index in the
// lineage), then the recorded columns (series_recorder.cpp), among them step, time, strain_zx,
// p, tau, sigma_zz, void_ratio, coordination, mechanical_coordination, P_s, P_r, ...
// --json META also writes what a report needs besides the rows: the checkpoint's identity,
// controller state and the lineage's provenance events (stage, arguments, summary, hashes).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include <nlohmann/json.hpp>

#include "dem/pipeline/formats/atomic_file.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/formats/series_csv.hpp"

namespace {

std::string one_line(std::string text) {
  for (char& c : text)
    if (c == '\n' || c == '\r') c = ' ';
  return text;
}

nlohmann::ordered_json lineage_summary(const std::string& path,
                                       const dem::pipeline::LoadedCheckpoint& checkpoint) {
  nlohmann::ordered_json out;
  out["checkpoint"] = path;
  out["experiment"] = checkpoint.extras.experiment;
  out["kind"] = checkpoint.extras.kind;
  out["state_hash"] = checkpoint.state_hash;
  out["step"] = checkpoint.system.step;
  out["time"] = checkpoint.system.time;
  out["controller"] = checkpoint.extras.controller;
  nlohmann::ordered_json segments = nlohmann::ordered_json::array();
  for (size_t k = 0; k < checkpoint.extras.series.size(); ++k) {
    const auto& s = checkpoint.extras.series[k];
    segments.push_back({{"segment", k}, {"stage", s.name}, {"rows", s.rows.size()}});
  }
  out["segments"] = segments;
  // The events without the bulky resolved configuration, but with its numerics: a report
  // needs what was done, what came out and the limits it was held to; dem-provenance shows the
  // rest.
  nlohmann::ordered_json events = nlohmann::ordered_json::array();
  for (const nlohmann::json& event : checkpoint.extras.events) {
    nlohmann::ordered_json brief;
    for (const char* key :
         {"stage", "arguments", "summary", "status", "input_state_hash", "output_state_hash",
          "steps", "wall_s", "threads", "engine_version", "start_utc", "end_utc"})
      if (event.contains(key)) brief[key] = event[key];
    // The numerics are small, and hold the limits a report judges the stage by.
    if (event.contains("config") && event["config"].is_object() &&
        event["config"].contains("numerics"))
      brief["numerics"] = event["config"]["numerics"];
    events.push_back(brief);
  }
  out["events"] = events;
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "dem-series: the sampled series of every stage in a checkpoint's lineage, oldest first, "
      "as one CSV (stage, segment, step, time (s), strain_zx (-, engineering, relative to each "
      "stage's strain reference), stresses (Pa, compression-positive; tau = tau_zx), "
      "void_ratio, coordination, P_s, P_r, energies (J), ...)"};
  std::string path, csv_path, json_path;
  app.add_option("checkpoint", path, "checkpoint (HDF5)")->required();
  app.add_option("--csv", csv_path, "CSV file to write (atomically)")->required();
  app.add_option("--json", json_path,
                 "also write a JSON file: experiment, kind, state_hash, controller state, the "
                 "series segments and the lineage's events (stage, arguments, summary, hashes)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    const dem::pipeline::LoadedCheckpoint checkpoint = dem::pipeline::read_checkpoint(path);
    if (checkpoint.extras.series.empty())
      throw std::runtime_error(path + ": the checkpoint holds no sampled series");
    dem::pipeline::write_text_atomically(
        csv_path, dem::pipeline::lineage_series_csv(checkpoint.extras.series));
    if (!json_path.empty())
      dem::pipeline::write_text_atomically(json_path,
                                           lineage_summary(path, checkpoint).dump(2) + "\n");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dem-series: error: %s\n", one_line(e.what()).c_str());
    return 1;
  }
}
