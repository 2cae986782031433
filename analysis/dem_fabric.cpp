// dem-fabric X.h5 --plane xz --bins 36 --csv OUT [--weight count|force] [--json]: orientation
// fabric of the active grain-grain contacts of one checkpoint (design.md, CLI contracts;
// physics.md 4.4). The CSV is the circular histogram of contact normals in the plane, each
// contact counted at theta and theta + 180; --json prints the fabric tensor, its deviator and
// principal directions, and the 2D Fourier fit.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <string>

#include <nlohmann/json.hpp>

#include "dem/pipeline/formats/atomic_file.hpp"
#include "dem/pipeline/formats/checkpoint.hpp"
#include "dem/pipeline/runtime/carried_state.hpp"
#include "fabric.hpp"
#include "grain_contacts.hpp"

namespace {

using nlohmann::ordered_json;
namespace analysis = dem::analysis;

std::string one_line(std::string text) {
  for (char& c : text)
    if (c == '\n' || c == '\r') c = ' ';
  return text;
}

std::string number(double value) {
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

ordered_json matrix_json(const Eigen::MatrixXd& m) {
  ordered_json rows = ordered_json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    ordered_json row = ordered_json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(row);
  }
  return rows;
}

// Bins of both conventions side by side: the same bin edges, contacts binned by theta
// (fraction) and by theta_paper (fraction_paper_angle); the latter only for the xz-plane, the
// one the paper's convention is defined for.
std::string histogram_csv(const analysis::CircularHistogram& ours,
                          const analysis::CircularHistogram* paper) {
  std::string out = "bin_deg_lo,bin_deg_hi,count,weight,fraction";
  if (paper) out += ",fraction_paper_angle";
  out += '\n';
  for (size_t b = 0; b < ours.count.size(); ++b) {
    out += number(ours.bin_lo_deg(b)) + "," + number(ours.bin_hi_deg(b)) + "," +
           number(ours.count[b]) + "," + number(ours.weight[b]) + "," + number(ours.fraction[b]);
    if (paper) out += "," + number(paper->fraction[b]);
    out += '\n';
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "dem-fabric: orientation fabric of the active grain-grain contacts (F_n^l > 0) of a "
      "checkpoint. Angle convention: theta = atan2(n_z, n_x) in degrees in [0, 360) for the "
      "xz-plane (generally atan2(n_v, n_u) for plane uv); the paper's angle is 180 - theta"};
  std::string path, csv_path, plane_name = "xz", weighting = "count";
  int bins = 36;
  bool as_json = false;
  app.add_option("checkpoint", path, "checkpoint (HDF5)")->required();
  app.add_option("--plane", plane_name, "plane of the histogram: xz, xy, yz (first axis = 0 deg)")
      ->capture_default_str();
  app.add_option("--bins", bins, "number of equal bins over 360 degrees")
      ->capture_default_str()
      ->check(CLI::Range(1, 3600));
  app.add_option(
      "--csv", csv_path,
      "histogram CSV to write: bin_deg_lo,bin_deg_hi,count (entries, 2 per contact),weight,"
      "fraction"
      "[,fraction_paper_angle]");
  app.add_option("--weight", weighting,
                 "count: every contact counts once; force: weighted by F_n^l (histogram and "
                 "tensor)")
      ->capture_default_str()
      ->check(CLI::IsMember({"count", "force"}));
  app.add_flag("--json", as_json, "print the fabric tensor and the Fourier fit as JSON");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  const std::optional<analysis::Plane> plane = analysis::parse_plane(plane_name);
  if (!plane) {
    std::fprintf(stderr, "dem-fabric: error: --plane must be two distinct axes of xyz, got '%s'\n",
                 plane_name.c_str());
    return 2;
  }
  if (csv_path.empty() && !as_json) {
    std::fprintf(stderr, "dem-fabric: error: nothing to do: give --csv OUT and/or --json\n");
    return 2;
  }
  try {
    const dem::pipeline::LoadedCheckpoint checkpoint = dem::pipeline::read_checkpoint(path);
    const analysis::GrainContacts contacts = analysis::grain_contacts(checkpoint.system);
    if (contacts.normals.empty())
      throw std::runtime_error(path + ": no active grain-grain contacts to take a fabric of");
    const std::vector<double> no_weights;
    const std::vector<double>& weights = weighting == "force" ? contacts.normal_forces : no_weights;
    const bool paper_plane = plane->u == 0 && plane->v == 2;

    const analysis::CircularHistogram histogram =
        analysis::circular_histogram(contacts.normals, weights, *plane, bins);
    const analysis::CircularHistogram paper_histogram =
        analysis::circular_histogram(contacts.normals, weights, *plane, bins, true);
    if (!csv_path.empty())
      dem::pipeline::write_text_atomically(
          csv_path, histogram_csv(histogram, paper_plane ? &paper_histogram : nullptr));

    if (as_json) {
      const analysis::FabricTensor tensor =
          analysis::fabric_tensor(contacts.normals, weights, *plane);
      const analysis::PlaneFourierFit fit =
          analysis::plane_fourier_fit(contacts.normals, weights, *plane);
      const std::string u(1, "xyz"[plane->u]), v(1, "xyz"[plane->v]);
      ordered_json out;
      out["checkpoint"] = path;
      out["experiment"] = checkpoint.extras.experiment;
      out["kind"] = checkpoint.extras.kind;
      out["state_hash"] = checkpoint.state_hash;
      out["step"] = checkpoint.system.step;
      const dem::pipeline::CarriedState carried =
          dem::pipeline::carried_state_from(checkpoint.extras.controller, path);
      out["residual_strain"] =
          carried.residual_strain ? ordered_json(*carried.residual_strain) : ordered_json(nullptr);
      out["plane"] = plane->name();
      out["bins"] = bins;
      out["weight"] = weighting;
      out["angle_convention"] = {
          {"theta", "theta = atan2(n_" + v + ", n_" + u +
                        ") in degrees in [0, 360), counter-clockwise from +" + u + " towards +" +
                        v + "; each contact counted at theta and theta + 180"},
          {"paper",
           paper_plane ? ordered_json(analysis::paper_convention) : ordered_json(nullptr)}};
      out["n_grains"] = contacts.grains;
      out["N_c"] = contacts.normals.size();
      out["coordination"] = contacts.grains ? 2.0 * contacts.normals.size() / contacts.grains : 0.0;
      out["contacts_normal_to_plane"] = histogram.undefined;
      out["F"] = matrix_json(tensor.F);
      out["deviator"] = matrix_json(tensor.deviator);
      out["a_ij"] = matrix_json(tensor.anisotropy);
      out["a"] = tensor.scalar_anisotropy;
      out["a_" + u + v] = tensor.anisotropy(plane->u, plane->v);
      out["principal"] = ordered_json::array();
      for (const analysis::PrincipalDirection& p : tensor.principal) {
        ordered_json entry = {{"value", p.value},
                              {"direction", {p.direction.x(), p.direction.y(), p.direction.z()}},
                              {"theta_in_plane_deg", p.in_plane_deg}};
        if (paper_plane)
          entry["theta_paper_deg"] = analysis::wrap_deg(180.0 - p.in_plane_deg, 180.0);
        out["principal"].push_back(entry);
      }
      ordered_json fourier = {{"a2", fit.a2},
                              {"theta_a_deg", fit.theta_a_deg},
                              {"phi", matrix_json(fit.phi)},
                              {"contacts", fit.contacts}};
      if (paper_plane)
        fourier["theta_a_paper_deg"] = analysis::wrap_deg(180.0 - fit.theta_a_deg, 180.0);
      out["fourier"] = fourier;
      ordered_json rows = ordered_json::array();
      for (size_t b = 0; b < histogram.count.size(); ++b) {
        ordered_json row = {{"bin_deg_lo", histogram.bin_lo_deg(b)},
                            {"bin_deg_hi", histogram.bin_hi_deg(b)},
                            {"count", histogram.count[b]},
                            {"fraction", histogram.fraction[b]}};
        if (paper_plane) row["fraction_paper_angle"] = paper_histogram.fraction[b];
        rows.push_back(row);
      }
      out["histogram"] = rows;
      std::printf("%s\n", out.dump(2).c_str());
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dem-fabric: error: %s\n", one_line(e.what()).c_str());
    return 1;
  }
}
