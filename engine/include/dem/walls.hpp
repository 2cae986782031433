#pragma once
// Rigid rough walls: each a clump of bonded pebbles moved kinematically. The pebbles tile
// the periodic x-y width and follow its lateral strain.
#include <vector>

#include "dem/types.hpp"

namespace dem {

struct Wall {
  std::vector<uint32_t> pebbles;      // indices into Particles
  double z = 0.0;                     // m, position of the pebble-centre plane (clump reference)
  double pebble_radius = 0.0;         // m, radius of the pebbles (all equal)
  Vec3 velocity = Vec3::Zero();       // m/s, rigid-body velocity of the clump (no rotation)
  Vec3 displacement = Vec3::Zero();   // m, accumulated rigid displacement since creation
  Vec3 force_on_wall = Vec3::Zero();  // N, total force the grains exert on the wall at step t

  // Plane that grains touch: the pebble centre plane plus or minus one pebble radius.
  double contact_plane(bool is_top) const { return is_top ? z - pebble_radius : z + pebble_radius; }
};

// The paper's set-up has a bottom wall (index 0) and a top wall (index 1).
struct Walls {
  std::vector<Wall> list;
  bool present() const { return list.size() == 2; }
  const Wall& bottom() const { return list[0]; }
  const Wall& top() const { return list[1]; }
  Wall& bottom() { return list[0]; }
  Wall& top() { return list[1]; }
  // Height between the two contact planes (m).
  double gap() const { return top().contact_plane(true) - bottom().contact_plane(false); }
};

}  // namespace dem
