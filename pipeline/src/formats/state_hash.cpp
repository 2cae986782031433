#include "dem/pipeline/formats/state_hash.hpp"

#include <bit>
#include <cstdint>
#include <string_view>

#include "dem/pipeline/formats/sha256.hpp"

namespace dem::pipeline {

namespace {

// Feeds values to the digest in a byte order and width fixed by this file, not by the host:
// integers as little-endian of their stated width, doubles as the little-endian bytes of their
// IEEE-754 bit pattern (so -0.0 and +0.0 differ, as they do in the state). Every section
// starts with a tag and every list with its length, so that no two layouts give one stream.
class CanonicalStream {
 public:
  void tag(std::string_view name) {
    u64(name.size());
    hash_.update(name);
  }
  void u64(uint64_t value) { little_endian(value, 8); }
  void u32(uint32_t value) { little_endian(value, 4); }
  void i32(int32_t value) { little_endian(static_cast<uint32_t>(value), 4); }
  void u8(uint8_t value) { little_endian(value, 1); }
  void flag(bool value) { u8(value ? 1 : 0); }
  void f64(double value) { little_endian(std::bit_cast<uint64_t>(value), 8); }
  void vec3(const Vec3& v) {
    for (int a = 0; a < 3; ++a) f64(v[a]);
  }
  void image(const Image& k) {
    for (int a = 0; a < 3; ++a) i32(k[a]);
  }
  std::string hex_digest() const { return hash_.hex_digest(); }

 private:
  void little_endian(uint64_t value, int width) {
    unsigned char bytes[8];
    for (int b = 0; b < width; ++b) bytes[b] = static_cast<unsigned char>(value >> (8 * b));
    hash_.update(bytes, static_cast<size_t>(width));
  }
  Sha256 hash_;
};

void put_cell(CanonicalStream& s, const Cell& cell) {
  s.vec3(cell.lengths);
  for (bool periodic : cell.periodic) s.flag(periodic);
  s.vec3(cell.strain_rate);
  s.flag(cell.lees_edwards);
  s.f64(cell.shear_offset);
  s.f64(cell.shear_rate);
}

}  // namespace

std::string state_hash(const System& system) {
  return state_hash(system, system.stored_contacts());
}

std::string state_hash(const System& system, const std::vector<StoredContact>& contacts) {
  CanonicalStream s;
  // Bump the version tag whenever the stream layout changes: old hashes then cannot match.
  s.tag("dem.state_hash.v2");

  const Particles& p = system.particles;
  s.tag("particles");
  s.u64(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    s.u64(p.id[i]);
    s.u8(static_cast<uint8_t>(p.kind[i]));
    s.f64(p.radius[i]);
    s.f64(p.mass[i]);
    s.f64(p.inertia[i]);
    s.vec3(p.x[i]);
    s.vec3(p.v[i]);
    s.vec3(p.w[i]);
    s.image(p.wraps[i]);
  }

  s.tag("reference_positions");
  s.u64(system.reference_positions.size());
  for (const Vec3& x : system.reference_positions) s.vec3(x);

  s.tag("cell");
  put_cell(s, system.cell);
  s.tag("reference_cell");
  put_cell(s, system.reference_cell);

  s.tag("walls");
  s.u64(system.walls.list.size());
  for (const Wall& wall : system.walls.list) {
    s.tag("wall");
    s.u64(wall.pebbles.size());
    for (uint32_t pebble : wall.pebbles) s.u32(pebble);
    s.f64(wall.z);
    s.f64(wall.pebble_radius);
    s.vec3(wall.velocity);
    s.vec3(wall.displacement);
  }

  s.tag("contacts");
  s.u64(contacts.size());
  for (const StoredContact& c : contacts) {
    s.u64(c.key.id1);
    s.u64(c.key.id2);
    s.image(c.key.image);
    s.vec3(c.history.shear_force);
    s.vec3(c.history.rolling_moment);
    s.vec3(c.history.normal);
    s.f64(c.history.own_momentum);
    s.flag(c.history.active);
    s.flag(c.history.slip);
    s.flag(c.history.rolling_slip);
  }

  s.tag("clock");
  s.u64(system.step);
  s.f64(system.time);

  s.tag("numerics");
  s.f64(system.numerics.dt);
  s.f64(system.numerics.skin);
  s.f64(system.numerics.mass_scale);

  // Bookkeeping, not dynamics, but a series continued from a checkpoint must continue it.
  s.tag("energy");
  s.f64(system.energy.boundary_work);
  s.f64(system.energy.slip);
  s.f64(system.energy.rolling_slip);
  s.f64(system.energy.damping);

  const Material& m = system.material;
  s.tag("material");
  s.f64(m.density);
  s.f64(m.kn);
  s.f64(m.ks);
  s.f64(m.mu);
  s.f64(m.mu_r);
  s.f64(m.beta_n);
  s.f64(m.beta_s);
  s.i32(static_cast<int32_t>(m.dashpot_mode));

  return s.hex_digest();
}

}  // namespace dem::pipeline
