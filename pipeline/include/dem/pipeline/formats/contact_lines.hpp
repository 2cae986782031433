#pragma once
// The contact network of a state as straight lines between the centres of touching grains, one
// per load-carrying grain-grain contact: what the XDMF sidecar draws as force chains.
#include <cstdint>
#include <vector>

#include "dem/system.hpp"

namespace dem::pipeline {

struct ContactLine {
  Vec3 from = Vec3::Zero();  // m, centre of particle 1 (its position in the checkpoint)
  // m, centre of the image of particle 2 that touches particle 1. Across a periodic or
  // Lees-Edwards boundary it lies outside the cell, so |to - from| = r1 + r2 - overlap always.
  Vec3 to = Vec3::Zero();
  double normal_force = 0.0;  // N, linear normal spring force F_n^l, compression-positive (> 0)
  double shear_force = 0.0;   // N, magnitude of the linear shear spring force |F_s^l|
  bool sliding = false;       // the shear trial exceeded the Coulomb limit mu F_n^l
  bool rolling_slip = false;  // the rolling trial exceeded its limit mu_r R-bar F_n^l
  uint64_t id1 = 0, id2 = 0;  // stable ids of particles 1 and 2 (id1 <= id2)
};

// The active grain-grain contacts with F_n^l > 0, exactly those dem::measure() counts as
// grain_contacts and whose flags give P_s and P_r, with the forces of the current step computed
// on a copy, as dem-inspect does: compute_forces() advances the contact springs, and `state`
// must stay as it is. Wall-pebble contacts are left out. Sorted by (id1, id2, image), so the
// list does not depend on the order of the pair list (which a restart may change).
std::vector<ContactLine> grain_contact_lines(const dem::System& state);

}  // namespace dem::pipeline
