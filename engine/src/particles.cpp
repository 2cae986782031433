#include "dem/particles.hpp"

#include <numbers>
#include <stdexcept>
#include <string>

namespace dem {

double sphere_mass(double radius, double density) {
  return density * 4.0 / 3.0 * std::numbers::pi * radius * radius * radius;
}

double sphere_inertia(double radius, double mass) {
  return 0.4 * mass * radius * radius;
}

size_t Particles::add(uint64_t stable_id, Kind k, double r, double density, const Vec3& position,
                      const Vec3& velocity, const Vec3& spin) {
  id.push_back(stable_id);
  kind.push_back(k);
  radius.push_back(r);
  const double m = sphere_mass(r, density);
  mass.push_back(m);
  inertia.push_back(sphere_inertia(r, m));
  x.push_back(position);
  v.push_back(velocity);
  w.push_back(spin);
  wraps.push_back(Image::Zero());
  inv_mass.push_back(0.0);
  inv_inertia.push_back(0.0);
  force.push_back(Vec3::Zero());
  torque.push_back(Vec3::Zero());
  return id.size() - 1;
}

size_t Particles::index_of(uint64_t stable_id) const {
  for (size_t i = 0; i < id.size(); ++i)
    if (id[i] == stable_id) return i;
  throw std::out_of_range("no particle with id " + std::to_string(stable_id));
}

size_t Particles::grain_count() const {
  size_t n = 0;
  for (Kind k : kind) n += (k == Kind::grain);
  return n;
}

}  // namespace dem
