#pragma once
// Reader of the benchmark packing format (shared/bench/README.md):
//   # Lx Ly Lz = <Lx> <Ly> <Lz>
//   x,y,z,radius                      (m; one particle per line)
//   x,y,z,radius,vx,vy,vz,wx,wy,wz    (optionally with m/s and rad/s)
#include <string>

#include "dem/material.hpp"
#include "dem/system.hpp"

namespace dem::pipeline {

// Loads a packing into a fully periodic cell (no walls, no Lees-Edwards shear). Particle i is
// row i (0-based), a grain with the mass of material.density. Coordinates within 1e-12 L
// outside [0, L) are wrapped in; anything else wrong (header, column count, a non-number,
// NaN/Inf, radius <= 0, a coordinate outside the box, no particles, a box narrower than a
// grain, two grains overlapping by more than half the smaller radius) throws
// std::runtime_error "path:line: reason". The numerics (dt, skin, density scaling) are left
// unset: the caller sets them and calls System::initialize().
dem::System read_packing_csv(const std::string& path, const dem::Material& material);

}  // namespace dem::pipeline
