#pragma once
// Grains and wall pebbles in structure-of-arrays form. Velocities are stored at
// the mid-step t - dt/2 (leap-frog); forces and torques are those at step t.
#include <vector>

#include "dem/types.hpp"

namespace dem {

struct Particles {
  std::vector<uint64_t> id;  // stable identity; survives re-ordering and restarts
  std::vector<Kind> kind;
  std::vector<double> radius;   // m
  std::vector<double> mass;     // kg, physical (density scaling is applied in inv_mass)
  std::vector<double> inertia;  // kg m^2, solid sphere 2/5 m R^2
  std::vector<Vec3> x;          // m, position
  std::vector<Vec3> v;          // m/s, velocity at t - dt/2
  std::vector<Vec3> w;          // rad/s, angular velocity at t - dt/2
  std::vector<Image> wraps;     // how often each particle was wrapped back into the cell

  // Derived, rebuilt by System from mass/inertia and density scaling; 0 for wall pebbles,
  // whose motion is prescribed.
  std::vector<double> inv_mass, inv_inertia;
  std::vector<Vec3> force, torque;  // N, N m: accumulated at step t

  size_t size() const { return id.size(); }
  size_t add(uint64_t stable_id, Kind k, double r, double density, const Vec3& position,
             const Vec3& velocity = Vec3::Zero(), const Vec3& spin = Vec3::Zero());
  bool is_grain(size_t i) const { return kind[i] == Kind::grain; }
  size_t grain_count() const;
  // Current index of a stable id (particles are re-ordered at neighbour rebuilds); linear
  // search, for tests and tools. Throws std::out_of_range for an unknown id.
  size_t index_of(uint64_t stable_id) const;
};

double sphere_mass(double radius, double density);
double sphere_inertia(double radius, double mass);

}  // namespace dem
