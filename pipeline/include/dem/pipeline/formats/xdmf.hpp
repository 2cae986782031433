#pragma once
// XDMF sidecars: a small XML file beside a checkpoint that lets ParaView or VisIt open a state
// directly (XDMF 3). Its Domain holds one spatial collection ("checkpoint") of two grids:
// - "particles": a Polyvertex grid whose positions (m), radius (m), kind (0 grain, 1 wall
//   pebble), id, velocity (m/s) and angular_velocity (rad/s) are references into the HDF5
//   checkpoint by its base name, so that the pair can be moved together;
// - "contacts": the force chains, one Polyline of 2 nodes per load-carrying grain-grain contact
//   (contact_lines.hpp), with cell data normal_force (N, compression-positive), shear_force
//   (N), sliding and rolling_slip (0/1), id1 and id2 (particle ids). The checkpoint holds no
//   such table (and its datasets must not change), so these values are inline XML.
// Readers that take one grid per file (meshio) read each grid of the collection on its own:
// every grid is complete, its topology included.
#include <cstddef>
#include <string>
#include <vector>

#include "dem/pipeline/formats/contact_lines.hpp"
#include "dem/system.hpp"

namespace dem::pipeline {

// "<dir>/<stem>.xmf" for "<dir>/<stem>.h5".
std::string xdmf_sidecar_path(const std::string& h5_path);

// The sidecar's XML for a checkpoint file named `h5_file_name` holding `n_particles` particles,
// with `contacts` as the contact grid. Numbers are printed with 9 significant digits.
std::string xdmf_sidecar_text(const std::string& h5_file_name, size_t n_particles,
                              const std::vector<ContactLine>& contacts);

// Writes xdmf_sidecar_path(h5_path) atomically. Throws std::runtime_error naming the path.
void write_xdmf_sidecar(const std::string& h5_path, size_t n_particles,
                        const std::vector<ContactLine>& contacts);

// write_xdmf_sidecar() for `state`, the state just written to `h5_path`, with its contacts
// from grain_contact_lines(). A failure is reported as a one-line warning on stderr prefixed
// with `program`: the sidecar is a convenience, and a checkpoint without one is still
// complete. Returns whether the sidecar was written.
bool write_xdmf_sidecar_or_warn(const std::string& h5_path, const dem::System& state,
                                const std::string& program);

}  // namespace dem::pipeline
