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

// One 3-vector per pair, its components in three arrays: the force loop loads and stores the
// x components of a batch of consecutive pairs with one instruction.
template <class Scalar, class Vector>
struct Columns3 {
  std::vector<Scalar> x, y, z;
  Vector operator[](size_t c) const { return {x[c], y[c], z[c]}; }
  void set(size_t c, const Vector& v) {
    x[c] = v.x();
    y[c] = v.y();
    z[c] = v.z();
  }
  void resize(size_t n) {
    x.resize(n);
    y.resize(n);
    z.resize(n);
  }
  size_t size() const { return x.size(); }
};
using Vec3Columns = Columns3<double, Vec3>;
using ImageColumns = Columns3<int32_t, Image>;  // one periodic image per pair

// What the law needs of a pair besides the particles' motion, fixed between rebuilds.
struct PairConstantColumns {
  std::vector<double> radius1, radius2;                       // m
  std::vector<double> sqrt_effective_mass, effective_radius;  // as PairConstants
  void set(size_t c, double r1, double r2, const PairConstants& k) {
    radius1[c] = r1;
    radius2[c] = r2;
    sqrt_effective_mass[c] = k.sqrt_effective_mass;
    effective_radius[c] = k.effective_radius;
  }
  void resize(size_t n) {
    radius1.resize(n);
    radius2.resize(n);
    sqrt_effective_mass.resize(n);
    effective_radius.resize(n);
  }
};

// ContactHistory's flags, one byte per pair; pair_released marks a pair whose last step gave
// it a release impulse (ContactLaw::release) and no history: its stored results are cleared on
// the next step.
enum PairFlag : uint8_t {
  pair_active = 1,
  pair_slip = 2,
  pair_rolling_slip = 4,
  pair_released = 8
};

// Pairs are grouped for a force evaluation whose summation order does not depend on the
// thread count. The particles (sorted along a space-filling curve) are cut into a fixed number
// of blocks of consecutive indices; the pairs with both particles in block b come first, block
// by block, and their forces are added straight onto the particles in pair order. The pairs
// across blocks come last, grouped by the block of particle 1: their results are stored per
// pair and then added per particle in pair order through the slots.
struct PairList {
  std::vector<uint32_t> p1, p2;  // particle indices (id[p1] < id[p2], or p1 == p2)
  ImageColumns image;            // particle 2 is seen at x + H image
  PairConstantColumns constants;
  // The contact history of each pair (ContactHistory, in columns; zero when not active).
  Vec3Columns shear_force, rolling_moment, normal;
  std::vector<double> own_momentum;  // N s, ContactHistory::own_momentum
  std::vector<uint8_t> flags;        // PairFlag bits
  // Results of the last force evaluation, per pair (zero when not touching).
  Vec3Columns force;                  // N, total contact force on particle 2 (1 gets -force)
  std::vector<double> normal_spring;  // N, F_n^l
  // Blocks: particles [particle_begin[b], particle_begin[b+1]) and their inner pairs
  // [pair_begin[b], pair_begin[b+1]); pairs from pair_begin.back() on cross blocks.
  std::vector<uint32_t> particle_begin, pair_begin;
  // The crossing pairs whose particle 1 is in block b: [crossing_group_begin[b],
  // crossing_group_begin[b+1]); the last entry is size().
  std::vector<uint32_t> crossing_group_begin;
  // Crossing pairs only: what the last step gave each end, share[2k] to particle 1 and
  // share[2k + 1] to particle 2 of pair c = crossing_begin() + k.
  struct Share {
    Vec3 force;   // N
    Vec3 torque;  // N m
  };
  std::vector<Share> share;
  // Per-particle slots into the shares, in pair order: particle p receives the shares
  // slot[offset[p] .. offset[p+1]).
  std::vector<uint32_t> offset, slot;

  size_t size() const { return p1.size(); }
  size_t blocks() const { return particle_begin.empty() ? 0 : particle_begin.size() - 1; }
  size_t crossing_begin() const { return pair_begin.empty() ? 0 : pair_begin.back(); }

  bool active(size_t c) const { return flags[c] & pair_active; }
  ContactHistory history(size_t c) const {
    ContactHistory h;
    h.shear_force = shear_force[c];
    h.rolling_moment = rolling_moment[c];
    h.normal = normal[c];
    h.own_momentum = own_momentum[c];
    h.active = flags[c] & pair_active;
    h.slip = flags[c] & pair_slip;
    h.rolling_slip = flags[c] & pair_rolling_slip;
    return h;
  }
  void set_history(size_t c, const ContactHistory& h) {
    shear_force.set(c, h.shear_force);
    rolling_moment.set(c, h.rolling_moment);
    normal.set(c, h.normal);
    own_momentum[c] = h.own_momentum;
    flags[c] = static_cast<uint8_t>((h.active ? pair_active : 0) | (h.slip ? pair_slip : 0) |
                                    (h.rolling_slip ? pair_rolling_slip : 0));
  }
};

}  // namespace dem
