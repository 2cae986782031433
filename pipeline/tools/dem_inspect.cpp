// dem-inspect X.h5 [--json]: the state of one checkpoint at a glance (design.md, CLI contracts).
// Reads and verifies the checkpoint, measures it, and prints one JSON object or a table.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include <nlohmann/json.hpp>

#include "dem/boundary_control.hpp"
#include "dem/measure.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/runtime/carried_state.hpp"

namespace {

using nlohmann::ordered_json;

std::string one_line(std::string text) {
  for (char& c : text)
    if (c == '\n' || c == '\r') c = ' ';
  return text;
}

// The summary of design.md's contract first (in its order), then the extras.
ordered_json summarize(const dem::pipeline::LoadedCheckpoint& checkpoint) {
  // compute_forces() advances contact histories and neighbour lists; measuring a copy keeps
  // the loaded state (and anything written from it) exactly as read.
  dem::System measured = checkpoint.system;
  measured.compute_forces();
  const dem::Measurements m = dem::measure(measured);

  const dem::pipeline::CarriedState carried =
      dem::pipeline::carried_state_from(checkpoint.extras.controller, "the checkpoint");
  const double strain_zx =
      carried.strain_reference_m ? dem::shear_strain(measured, *carried.strain_reference_m) : 0.0;

  const std::vector<nlohmann::json>& events = checkpoint.extras.events;
  const auto last_event_string = [&](const char* key) -> ordered_json {
    if (events.empty() || !events.back().contains(key)) return nullptr;
    return events.back()[key];
  };

  ordered_json out;
  out["n_particles"] = checkpoint.system.particles.size();
  // Active contacts that carry load (grain-grain and grain-wall), as the coordination counts.
  out["n_contacts"] = m.grain_contacts + m.wall_contacts;
  out["step"] = checkpoint.system.step;
  out["time"] = checkpoint.system.time;
  out["strain_zx"] = strain_zx;
  out["stress"] = {{"xx", m.stress(0, 0)}, {"yy", m.stress(1, 1)}, {"zz", m.stress(2, 2)},
                   {"xy", m.stress(0, 1)}, {"xz", m.stress(0, 2)}, {"yz", m.stress(1, 2)}};
  out["p"] = m.p;
  out["tau"] = m.tau;
  out["void_ratio"] = m.void_ratio;
  out["coordination"] = m.coordination;
  out["state_hash"] = checkpoint.state_hash;
  out["n_events"] = events.size();

  out["kind"] = checkpoint.extras.kind;
  out["experiment"] = checkpoint.extras.experiment;
  out["n_grains"] = m.grains;
  out["grain_contacts"] = m.grain_contacts;
  out["wall_contacts"] = m.wall_contacts;
  out["mechanical_coordination"] = m.mechanical_coordination;
  out["rattlers"] = m.rattlers;
  out["walls"] = checkpoint.system.walls.list.size();
  out["wall_sigma_zz"] = m.wall_sigma_zz;
  out["wall_tau"] = m.wall_tau;
  out["P_s"] = m.sliding_fraction;
  out["P_r"] = m.rolling_fraction;
  out["kinetic_energy"] = m.kinetic_energy;
  out["max_overlap_ratio"] = m.max_overlap_ratio;
  out["mean_unbalanced_ratio"] = m.mean_unbalanced_ratio;
  out["dt"] = checkpoint.system.numerics.dt;
  // The two stability limits over the contacts touching now (without the estimate's floor of
  // six partners for the viscous one): where the step stands against each.
  out["dt_spring_estimate"] = dem::spring_dashpot_time_step(measured);
  out["dt_sliding_dashpot_limit"] = dem::sliding_dashpot_step_limit(measured);
  out["cell_lengths"] = {checkpoint.system.cell.lengths[0], checkpoint.system.cell.lengths[1],
                         checkpoint.system.cell.lengths[2]};
  out["last_stage"] = last_event_string("stage");
  out["engine_version"] = last_event_string("engine_version");
  return out;
}

std::string number_text(const ordered_json& value, const char* format) {
  if (!value.is_number()) return value.is_null() ? "-" : value.dump();
  char text[64];
  std::snprintf(text, sizeof text, format, value.get<double>());
  return text;
}

void print_table(const std::string& path, const ordered_json& s) {
  const auto row = [](const char* label, const std::string& value, const char* unit) {
    std::printf("  %-26s %s%s%s\n", label, value.c_str(), unit[0] ? " " : "", unit);
  };
  const auto text = [](const ordered_json& value) {
    return value.is_string() ? value.get<std::string>() : value.is_null() ? "-" : value.dump();
  };
  std::printf("%s\n", path.c_str());
  row("experiment", text(s["experiment"]), "");
  row("kind", text(s["kind"]), "");
  row("state hash", text(s["state_hash"]), "");
  row("lineage", text(s["n_events"]) + " events, last " + text(s["last_stage"]), "");
  row("engine version (last)", text(s["engine_version"]), "");
  row("particles", text(s["n_particles"]) + " (" + text(s["n_grains"]) + " grains)", "");
  row("contacts",
      text(s["n_contacts"]) + " (" + text(s["grain_contacts"]) + " grain-grain, " +
          text(s["wall_contacts"]) + " grain-wall)",
      "");
  row("step", text(s["step"]), "");
  row("time", number_text(s["time"], "%.6g"), "s");
  row("time step", number_text(s["dt"], "%.6g"), "s");
  row("spring estimate", number_text(s["dt_spring_estimate"], "%.6g"), "s");
  row("sliding dashpot limit", number_text(s["dt_sliding_dashpot_limit"], "%.6g"), "s");
  row("cell",
      number_text(s["cell_lengths"][0], "%.6g") + " x " +
          number_text(s["cell_lengths"][1], "%.6g") + " x " +
          number_text(s["cell_lengths"][2], "%.6g"),
      "m");
  row("shear strain gamma_zx", number_text(s["strain_zx"], "%.6g"), "(-)");
  const ordered_json& stress = s["stress"];
  for (const char* component : {"xx", "yy", "zz", "xy", "xz", "yz"}) {
    const std::string label = std::string("stress ") + component;
    row(label.c_str(), number_text(stress[component], "%.6g"), "Pa (compression > 0)");
  }
  row("mean stress p'", number_text(s["p"], "%.6g"), "Pa");
  row("shear stress tau_zx", number_text(s["tau"], "%.6g"), "Pa");
  row("wall sigma_zz", number_text(s["wall_sigma_zz"], "%.6g"), "Pa");
  row("wall tau", number_text(s["wall_tau"], "%.6g"), "Pa");
  row("void ratio e", number_text(s["void_ratio"], "%.6g"), "(-)");
  row("coordination Z", number_text(s["coordination"], "%.6g"), "(-)");
  row("mechanical coordination", number_text(s["mechanical_coordination"], "%.6g"), "(-)");
  row("rattlers", text(s["rattlers"]), "grains");
  row("sliding contacts P_s", number_text(s["P_s"], "%.6g"), "(fraction)");
  row("rolling contacts P_r", number_text(s["P_r"], "%.6g"), "(fraction)");
  row("kinetic energy", number_text(s["kinetic_energy"], "%.6g"), "J");
  row("max overlap / radius", number_text(s["max_overlap_ratio"], "%.6g"), "(-)");
  row("unbalanced force ratio", number_text(s["mean_unbalanced_ratio"], "%.6g"), "(-)");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dem-inspect: summary of one checkpoint (state, stresses, fabric, lineage)"};
  std::string path;
  bool as_json = false;
  app.add_option("checkpoint", path, "checkpoint (HDF5)")->required();
  app.add_flag("--json", as_json, "print one JSON object instead of a table");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    const dem::pipeline::LoadedCheckpoint checkpoint = dem::pipeline::read_checkpoint(path);
    const ordered_json summary = summarize(checkpoint);
    if (as_json)
      std::printf("%s\n", summary.dump(2).c_str());
    else
      print_table(path, summary);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dem-inspect: error: %s\n", one_line(e.what()).c_str());
    return 1;
  }
}
