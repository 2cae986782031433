#pragma once
// The active grain-grain contacts of a loaded checkpoint with their normals and normal forces:
// what the fabric tools take out of a state.
#include <vector>

#include <Eigen/Core>

#include "dem/system.hpp"

namespace dem::analysis {

struct GrainContacts {
  std::vector<Eigen::Vector3d> normals;  // unit, from particle 1 to particle 2
  std::vector<double> normal_forces;     // N, linear normal force F_n^l (> 0)
  size_t grains = 0;
};

// The active grain-grain contacts that carry load (F_n^l > 0, as dem::measure counts them),
// after computing the forces of the current step on a copy: compute_forces() advances the
// contact springs, and the loaded state must stay exactly as read.
GrainContacts grain_contacts(const dem::System& loaded);

}  // namespace dem::analysis
