#pragma once
// Checkpoints: one HDF5 file holds the complete dynamic state of a System plus what the
// pipeline carries along (controller state, provenance, series, contact-law identity), so that
// a stage can continue a run bit for bit and a file is self-contained. Layout (format 2):
//   /meta        attributes format_version, engine_version, created_utc, state_hash,
//                experiment, kind, extras_hash (of what the state hash leaves out)
//   /particles   id, kind, radius, mass, inertia, position[N,3], velocity[N,3],
//                angular_velocity[N,3], wraps[N,3], reference_position[N,3]
//   /contacts    id_i, id_j, image[M,3], shear_force[M,3], rolling_moment[M,3], normal[M,3],
//                flags (bit 0 active, bit 1 slip, bit 2 rolling_slip)
//   /cell        lengths[3], periodic[3], strain_rate[3]; attributes lees_edwards,
//                shear_offset, shear_rate, step, time; /cell/reference (the same, for the
//                neighbour-list reference cell); /cell/controller (JSON text)
//   /walls       attribute count; /walls/<i>: pebbles, velocity[3], displacement[3];
//                attributes z, pebble_radius
//   /numerics    attributes dt, skin, mass_scale, rebuild_count
//   /energy      attributes boundary_work, slip_heat, rolling_heat, damping_heat (J, the
//                ledger since the scene was made; format 2 on)
//   /material    attributes density, kn, ks, mu, mu_r, beta_n, beta_s, dashpot_mode
//   /series      attribute count; /series/<k>_<name>: [rows, columns] doubles with
//                attributes name and columns (comma-separated)
//   /provenance  one JSON text per event, oldest first
//   /model       JSON text
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dem/system.hpp"

namespace dem::pipeline {

inline constexpr int64_t checkpoint_format_version = 3;

// What a checkpoint carries besides the System.
struct CheckpointExtras {
  std::string experiment;  // name of the experiment the state belongs to
  // What the state is: "specimen", "consolidated", "cyclic", "sheared", "reconsolidated",
  // "run". Stages check it before accepting an input.
  std::string kind;
  nlohmann::json controller;           // controller / stage state (free JSON)
  std::vector<nlohmann::json> events;  // provenance events, oldest first
  // A named table of samples; every row has one value per column. Names must not contain '/',
  // column names must be non-empty and must not contain ','.
  struct Series {
    std::string name;
    std::vector<std::string> columns;
    std::vector<std::vector<double>> rows;
  };
  std::vector<Series> series;  // in lineage order
  nlohmann::json model;        // contact-law identity: names of the parts and coefficients
};

// Writes `system` and `extras` to `path` atomically (a temporary next to it, then a rename), so
// that an error or a crash leaves any previous file intact. Throws std::invalid_argument for a
// state or extras that cannot be stored, std::runtime_error naming the file for I/O errors.
void write_checkpoint(const std::string& path, const dem::System& system,
                      const CheckpointExtras& extras);

struct LoadedCheckpoint {
  // Restored with System::restore(): neighbour list rebuilt from the stored reference, contact
  // histories attached. Forces are not computed yet; System::run() continues exactly.
  dem::System system;
  CheckpointExtras extras;
  std::string state_hash;  // verified: equals state_hash(system)
};

// Reads and verifies a checkpoint: format version, shapes and types of every dataset, the
// stored state hash against the content, and the restored System against the stored hash.
// Every failure is a std::runtime_error that starts with the file name.
LoadedCheckpoint read_checkpoint(const std::string& path);

}  // namespace dem::pipeline
