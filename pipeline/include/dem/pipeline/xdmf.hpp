#pragma once
// XDMF sidecars: a small XML file beside a checkpoint that lets ParaView or VisIt open the
// particles of the HDF5 file directly (XDMF 3, one Polyvertex grid). The sidecar holds no
// data, only references into the checkpoint by its base name, so the pair can be moved together.
#include <cstddef>
#include <string>

namespace dem::pipeline {

// "<dir>/<stem>.xmf" for "<dir>/<stem>.h5".
std::string xdmf_sidecar_path(const std::string& h5_path);

// The sidecar's XML for a checkpoint file named `h5_file_name` holding `n_particles` particles:
// geometry /particles/position, attributes radius, kind, velocity and angular_velocity.
std::string xdmf_sidecar_text(const std::string& h5_file_name, size_t n_particles);

// Writes xdmf_sidecar_path(h5_path) atomically. Throws std::runtime_error naming the path.
void write_xdmf_sidecar(const std::string& h5_path, size_t n_particles);

// write_xdmf_sidecar(), reporting a failure as a one-line warning on stderr prefixed with
// `program`: the sidecar is a convenience, and a checkpoint without one is still complete.
// Returns whether the sidecar was written.
bool write_xdmf_sidecar_or_warn(const std::string& h5_path, size_t n_particles,
                                const std::string& program);

}  // namespace dem::pipeline
