#pragma once
// The Verlet pair list and the contact history it carries. Pairs are stored once, oriented so
// that particle 1 has the smaller stable id; history is keyed by (id1, id2, image) so that it
// survives neighbour rebuilds, re-wrapping of particles and restarts.
#include <vector>

#include "dem/contact_kinematics.hpp"
#include "dem/contact_law.hpp"
#include "dem/types.hpp"

namespace dem {

struct ContactKey {
  uint64_t id1, id2;
  Image image;  // image of particle 2 in the unwrapped frame: invariant under wrapping
  bool operator==(const ContactKey& o) const {
    return id1 == o.id1 && id2 == o.id2 && image == o.image;
  }
  bool operator<(const ContactKey& o) const {
    if (id1 != o.id1) return id1 < o.id1;
    if (id2 != o.id2) return id2 < o.id2;
    for (int a = 0; a < 3; ++a)
      if (image[a] != o.image[a]) return image[a] < o.image[a];
    return false;
  }
};

struct ContactKeyHash {
  size_t operator()(const ContactKey& k) const {
    uint64_t h = k.id1 * 0x9E3779B97F4A7C15ull ^ (k.id2 + 0x632BE59BD9B4E019ull);
    for (int a = 0; a < 3; ++a) h = (h ^ uint64_t(uint32_t(k.image[a]))) * 0x100000001B3ull;
    return static_cast<size_t>(h ^ (h >> 29));
  }
};

// A stored contact history with its key: what a checkpoint holds.
struct StoredContact {
  ContactKey key;
  ContactHistory history;
};

// Pairs are grouped for a force evaluation whose summation order does not depend on the
// thread count. The particles (sorted along a space-filling curve) are cut into a fixed number
// of blocks of consecutive indices; the pairs with both particles in block b come first, block
// by block, and their forces are added straight onto the particles in pair order. The pairs
// across blocks come last: their results are stored per pair and then added per particle in
// pair order through the slots.
struct PairList {
  std::vector<uint32_t> p1, p2;  // particle indices (id[p1] < id[p2], or p1 == p2)
  std::vector<Image> image;      // particle 2 is seen at x + H image
  std::vector<PairConstants> constants;
  std::vector<ContactHistory> history;
  // history[c].active, packed: the force loop scans it for every pair, and a byte per pair
  // streams through the cache where a whole history would not.
  std::vector<uint8_t> active;
  // Results of the last force evaluation, per pair.
  std::vector<Vec3> force;            // N, total contact force on particle 2 (1 gets -force)
  std::vector<double> normal_spring;  // N, F_n^l (0 when not touching)
  // Blocks: particles [particle_begin[b], particle_begin[b+1]) and their inner pairs
  // [pair_begin[b], pair_begin[b+1]); pairs from pair_begin.back() on cross blocks.
  std::vector<uint32_t> particle_begin, pair_begin;
  // Crossing pairs only (index c - crossing_begin()): moments of the last step.
  std::vector<Vec3> moment1, moment2;  // N m, on particle 1 and on particle 2
  // Per-particle slots into the crossing pairs, in pair order: the crossing pairs touching
  // particle p are slot[offset[p] .. offset[p+1]); a slot is 2*k + (0 if p is particle 1 else
  // 1), k = c - crossing_begin().
  std::vector<uint32_t> offset, slot;

  size_t size() const { return p1.size(); }
  size_t blocks() const { return particle_begin.empty() ? 0 : particle_begin.size() - 1; }
  size_t crossing_begin() const { return pair_begin.empty() ? 0 : pair_begin.back(); }
};

}  // namespace dem
