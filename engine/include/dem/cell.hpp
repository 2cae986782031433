#pragma once
// The periodic cell: per-axis periodicity, lengths driven by per-axis strain rates,
// and an optional Lees-Edwards shear (flow in x, gradient in z).
#include <array>

#include "dem/types.hpp"

namespace dem {

struct Cell {
  Vec3 lengths = Vec3::Ones();  // m; box [0,Lx) x [0,Ly) x [0,Lz) on periodic axes
  std::array<bool, 3> periodic = {true, true, true};
  Vec3 strain_rate = Vec3::Zero();  // 1/s, extension-positive: dL_i/dt = rate_i * L_i
  bool lees_edwards = false;
  double shear_offset = 0.0;  // m, x-offset of the image at z + Lz (not wrapped)
  double shear_rate = 0.0;    // 1/s, engineering rate d(offset)/dt / Lz

  // Displacement of image k: H k.
  Vec3 image_shift(const Image& k) const {
    return {k.x() * lengths.x() + (lees_edwards ? k.z() * shear_offset : 0.0), k.y() * lengths.y(),
            k.z() * lengths.z()};
  }
  // Velocity of image k relative to the original: dH/dt k.
  Vec3 image_velocity(const Image& k) const {
    return {k.x() * strain_rate.x() * lengths.x() +
                (lees_edwards ? k.z() * shear_rate * lengths.z() : 0.0),
            k.y() * strain_rate.y() * lengths.y(), k.z() * strain_rate.z() * lengths.z()};
  }
  double volume() const { return lengths.x() * lengths.y() * lengths.z(); }

  // Moves the cell over one step with the current rates.
  void advance(double dt) {
    if (lees_edwards) shear_offset += shear_rate * lengths.z() * dt;
    for (int a = 0; a < 3; ++a) lengths[a] += strain_rate[a] * lengths[a] * dt;
  }
};

}  // namespace dem
