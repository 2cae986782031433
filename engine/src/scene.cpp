// The scene itself: its checks, masses, wrapping into the cell and the quantities of the
// whole (volume, centre, an affine velocity field).
#include <algorithm>
#include <cmath>
#include <stdexcept>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "dem/system.hpp"
#include "system_internal.hpp"

namespace dem {

using namespace system_internal;

void System::validate_scene() const {
  validate(material);
  const Particles& p = particles;
  if (p.size() == 0) fail("the scene has no particles");
  if (!(numerics.dt > 0.0) || !std::isfinite(numerics.dt))
    fail("numerics.dt = " + std::to_string(numerics.dt) + " s must be > 0");
  if (!(numerics.skin >= 0.0) || !std::isfinite(numerics.skin))
    fail("numerics.skin = " + std::to_string(numerics.skin) + " m must be >= 0");
  if (!(numerics.mass_scale > 0.0) || !std::isfinite(numerics.mass_scale))
    fail("numerics.density_scaling = " + std::to_string(numerics.mass_scale) + " must be > 0");
  for (int a = 0; a < 3; ++a)
    if (!(cell.lengths[a] > 0.0) || !std::isfinite(cell.lengths[a]))
      fail("cell length along axis " + std::to_string(a) + " = " + std::to_string(cell.lengths[a]) +
           " m must be > 0");
  if (cell.lees_edwards && !(cell.periodic[0] && cell.periodic[2]))
    fail("Lees-Edwards shear needs periodic x and z");
  if (walls.present() && cell.periodic[2]) fail("walls bound z, so z must not be periodic");
  const size_t n = p.size();
  for (const std::vector<double>* a : {&p.radius, &p.mass, &p.inertia})
    if (a->size() != n) fail("particle arrays differ in length");
  if (p.kind.size() != n || p.x.size() != n || p.v.size() != n || p.w.size() != n)
    fail("particle arrays differ in length");
  for (size_t w = 0; w < walls.list.size(); ++w)
    for (uint32_t i : walls.list[w].pebbles)
      if (i >= n || p.kind[i] != Kind::wall)
        fail("wall " + std::to_string(w) + " lists particle index " + std::to_string(i) +
             ", which is not a wall pebble");
  if (!walls.list.empty() && !walls.present()) fail("a scene has either no walls or two");
  std::unordered_map<uint64_t, size_t> seen;
  for (size_t i = 0; i < p.size(); ++i) {
    std::ostringstream who;
    who << "particle " << p.id[i];
    if (!(p.radius[i] > 0.0) || !std::isfinite(p.radius[i]))
      fail(who.str() + ": radius " + std::to_string(p.radius[i]) + " m must be > 0");
    if (!(p.mass[i] > 0.0) || !std::isfinite(p.mass[i]))
      fail(who.str() + ": mass " + std::to_string(p.mass[i]) + " kg must be > 0");
    if (!finite(p.x[i]) || !finite(p.v[i]) || !finite(p.w[i]))
      fail(who.str() + ": position, velocity or spin is not finite");
    if (!seen.emplace(p.id[i], i).second) fail(who.str() + ": id is used twice");
  }
}

void System::derive_masses() {
  Particles& p = particles;
  p.inv_mass.resize(p.size());
  p.inv_inertia.resize(p.size());
  p.force.resize(p.size(), Vec3::Zero());
  p.torque.resize(p.size(), Vec3::Zero());
  if (p.wraps.size() != p.size()) p.wraps.resize(p.size(), Image::Zero());
  for (size_t i = 0; i < p.size(); ++i) {
    const bool free = p.kind[i] == Kind::grain;
    p.inv_mass[i] = free ? 1.0 / (numerics.mass_scale * p.mass[i]) : 0.0;
    p.inv_inertia[i] = free ? 1.0 / (numerics.mass_scale * p.inertia[i]) : 0.0;
  }
}

void System::set_mass_scale(double lambda) {
  if (!(lambda > 0.0) || !std::isfinite(lambda))
    fail("numerics.density_scaling = " + std::to_string(lambda) + " must be > 0");
  numerics.mass_scale = lambda;
  derive_masses();
  const Particles& p = particles;
  for (size_t c = 0; c < pairs.size(); ++c) {
    const uint32_t i = pairs.p1[c], j = pairs.p2[c];
    pairs.constants.set(c, p.radius[i], p.radius[j],
                        pair_constants(p.radius[i], p.inv_mass[i], p.radius[j], p.inv_mass[j]));
  }
}

void System::initialize() {
  validate_scene();
  derive_masses();
  rebuild();
}

void System::wrap_positions() {
  Particles& p = particles;
  const Vec3& L = cell.lengths;
  for (size_t i = 0; i < p.size(); ++i) {
    Vec3& x = p.x[i];
    // z first: a Lees-Edwards crossing also shifts x.
    for (int a : {2, 0, 1}) {
      if (!cell.periodic[a]) continue;
      int n = static_cast<int>(std::floor(x[a] / L[a]));
      if (n == 0) continue;
      Image e = Image::Zero();
      e[a] = n;
      x -= cell.image_shift(e);
      // Seen from the other side the grain moves with the image frame: the kinetic energy
      // changes by what the boundary does, booked as its work.
      const Vec3 v_new = p.v[i] - cell.image_velocity(e);
      if (p.kind[i] == Kind::grain)
        energy.boundary_work += 0.5 / p.inv_mass[i] * (v_new.squaredNorm() - p.v[i].squaredNorm());
      p.v[i] = v_new;
      p.wraps[i] += e;
      // Round-off can leave x exactly at L after subtracting; keep [0, L).
      if (x[a] >= L[a]) x[a] -= L[a], p.wraps[i][a] += 1;
      if (x[a] < 0.0) x[a] = 0.0;
    }
  }
}

double System::centre_z() const {
  if (walls.present()) return 0.5 * (walls.bottom().z + walls.top().z);
  return 0.5 * cell.lengths.z();
}

void System::add_affine_velocity(const Vec3& rate_change, double shear_change) {
  Particles& p = particles;
  const Vec3 centre(0.5 * cell.lengths.x(), 0.5 * cell.lengths.y(), centre_z());
  for (size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != Kind::grain) continue;
    const Vec3 r = p.x[i] - centre;
    Vec3 kick = rate_change.cwiseProduct(r);
    kick.x() += shear_change * r.z();
    // The boundaries impose this motion, so its kinetic energy is their work, as for a grain
    // crossing a moving image. Unbooked, it reads as created energy in a gas, whose whole
    // energy it can be. The kinetic energy is that of the full-step velocity.
    const Vec3 full_step = p.v[i] + 0.5 * numerics.dt * p.force[i] * p.inv_mass[i];
    energy.boundary_work +=
        0.5 / p.inv_mass[i] * ((full_step + kick).squaredNorm() - full_step.squaredNorm());
    p.v[i] += kick;
  }
  // The kick is an imposed change of velocity, not the work of a force: each contact's own
  // momentum (ContactHistory::own_momentum) moves with it, or the normal dashpot would read the
  // jump as an acceleration by the other contacts and act on half of it again. Across a pair,
  // image or wall pebble included, the field changes the normal rate by n . G l.
  for (size_t c = 0; c < pairs.size(); ++c) {
    if (!pairs.active(c)) continue;
    const Vec3 l = p.x[pairs.p2[c]] + cell.image_shift(pairs.image[c]) - p.x[pairs.p1[c]];
    Vec3 change = rate_change.cwiseProduct(l);
    change.x() += shear_change * l.z();
    const double sqrt_mass = pairs.constants.sqrt_effective_mass[c];
    pairs.own_momentum[c] += sqrt_mass * sqrt_mass * pairs.normal[c].dot(change);
  }
}

double System::volume() const {
  if (walls.present()) return cell.lengths.x() * cell.lengths.y() * walls.gap();
  return cell.volume();
}

double System::grain_volume() const {
  double v = 0.0;
  for (size_t i = 0; i < particles.size(); ++i)
    if (particles.kind[i] == Kind::grain) v += std::pow(particles.radius[i], 3);
  return v * 4.0 / 3.0 * std::numbers::pi;
}

}  // namespace dem
