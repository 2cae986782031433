#include "dem/measure.hpp"

#include <algorithm>
#include <cmath>

namespace dem {

namespace {

// Energy stored in the springs of active pair c, added term by term: measure() and
// mechanical_energy() must give the same bits.
inline void add_contact_strain_energy(const System& s, size_t c, double& sum) {
  const Particles& p = s.particles;
  const PairList& pl = s.pairs;
  const Material& mat = s.material;
  const ContactHistory h = pl.history(c);
  const uint32_t i = pl.p1[c], j = pl.p2[c];
  const double fn = pl.normal_spring[c];
  sum += 0.5 * fn * fn / mat.kn;
  if (mat.ks > 0) sum += 0.5 * h.shear_force.squaredNorm() / mat.ks;
  const double rbar = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
  const double kr = mat.ks * rbar * rbar;
  if (mat.has_rolling()) sum += 0.5 * h.rolling_moment.squaredNorm() / kr;
}

// Kinetic energy of grain i at the full step: the stored velocities are half a step behind.
inline void add_grain_kinetic_energy(const System& s, size_t i, double& sum) {
  const Particles& p = s.particles;
  const double dt = s.numerics.dt;
  const Vec3 v = p.v[i] + 0.5 * dt * p.force[i] * p.inv_mass[i];
  const Vec3 w = p.w[i] + 0.5 * dt * p.torque[i] * p.inv_inertia[i];
  const double ms = s.numerics.mass_scale;
  sum += 0.5 * ms * (p.mass[i] * v.squaredNorm() + p.inertia[i] * w.squaredNorm());
}

}  // namespace

MechanicalEnergy mechanical_energy(const System& s) {
  MechanicalEnergy out;
  const PairList& pl = s.pairs;
  for (size_t c = 0; c < pl.size(); ++c)
    if (pl.active(c)) add_contact_strain_energy(s, c, out.strain);
  const Particles& p = s.particles;
  for (size_t i = 0; i < p.size(); ++i)
    if (p.kind[i] == Kind::grain) add_grain_kinetic_energy(s, i, out.kinetic);
  return out;
}

double inertial_number(double strain_rate, double mean_diameter, double density, double p,
                       double p_floor) {
  return std::abs(strain_rate) * mean_diameter * std::sqrt(density / std::max(p, p_floor));
}

double mean_grain_diameter(const Particles& p) {
  double sum = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < p.size(); ++i)
    if (p.kind[i] == Kind::grain) sum += 2.0 * p.radius[i], ++n;
  return n ? sum / n : 0.0;
}

Measurements measure(const System& s) {
  Measurements out;
  const Particles& p = s.particles;
  const PairList& pl = s.pairs;
  const Material& mat = s.material;
  const double volume = s.volume();
  std::vector<uint32_t> contacts_of(p.size(), 0);
  size_t sliding = 0, rolling = 0, sliding_tol = 0, rolling_tol = 0;
  double fsum = 0.0;
  size_t fcount = 0;
  constexpr double tol = 1e-6;
  for (size_t c = 0; c < pl.size(); ++c) {
    const ContactHistory h = pl.history(c);
    if (!h.active) continue;
    const uint32_t i = pl.p1[c], j = pl.p2[c];
    const Vec3 branch = p.x[j] + s.cell.image_shift(pl.image[c]) - p.x[i];
    const double overlap = p.radius[i] + p.radius[j] - branch.norm();
    out.max_overlap_ratio =
        std::max(out.max_overlap_ratio, overlap / std::min(p.radius[i], p.radius[j]));
    const double fn = pl.normal_spring[c];
    add_contact_strain_energy(s, c, out.strain_energy);
    const double rbar = p.radius[i] * p.radius[j] / (p.radius[i] + p.radius[j]);
    fsum += pl.force[c].norm();
    ++fcount;
    const bool gi = p.kind[i] == Kind::grain, gj = p.kind[j] == Kind::grain;
    if (gi && gj) {
      if (fn > 0.0) {
        ++out.grain_contacts;
        ++contacts_of[i];
        ++contacts_of[j];
        sliding += h.slip;
        rolling += h.rolling_slip;
        sliding_tol += h.shear_force.norm() >= (1 - tol) * mat.mu * fn;
        rolling_tol +=
            mat.has_rolling() && h.rolling_moment.norm() >= (1 - tol) * mat.mu_r * rbar * fn;
      }
    } else {
      const uint32_t g = gi ? i : j;
      if (fn > 0.0) {
        ++out.wall_contacts;
        ++contacts_of[g];
      }
    }
  }
  const Mat3 sym = love_stress(s);
  out.stress = sym;
  out.p = sym.trace() / 3.0;
  out.tau = -sym(0, 2);
  if (mat.has_dashpots()) {
    const Mat3 viscous = viscous_stress(s);
    out.p_viscous = viscous.trace() / 3.0;
    out.tau_viscous = -viscous(0, 2);
  }
  if (s.walls.present()) {
    const double area = s.cell.lengths.x() * s.cell.lengths.y();
    const Vec3& ft = s.walls.top().force_on_wall;
    const Vec3& fb = s.walls.bottom().force_on_wall;
    out.wall_sigma_zz = (ft.z() - fb.z()) / (2.0 * area);
    out.wall_tau = (fb.x() - ft.x()) / (2.0 * area);
  }
  size_t n0 = 0, n1 = 0;
  double unbalanced = 0.0;
  for (size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != Kind::grain) continue;
    ++out.grains;
    n0 += contacts_of[i] == 0;
    n1 += contacts_of[i] == 1;
    add_grain_kinetic_energy(s, i, out.kinetic_energy);
    unbalanced += p.force[i].norm();
  }
  out.rattlers = n0 + n1;
  if (out.grains > 0) {
    const double ng = static_cast<double>(out.grains);
    out.coordination = 2.0 * out.grain_contacts / ng;
    out.coordination_with_walls = (2.0 * out.grain_contacts + out.wall_contacts) / ng;
    const double active = ng - n0 - n1;
    out.mechanical_coordination =
        active > 0 ? (2.0 * out.grain_contacts + out.wall_contacts - n1) / active : 0.0;
    const double vs = s.grain_volume();
    out.void_ratio = (volume - vs) / vs;
    if (fcount > 0 && fsum > 0) out.mean_unbalanced_ratio = (unbalanced / ng) / (fsum / fcount);
  }
  if (out.grain_contacts > 0) {
    const double nc = static_cast<double>(out.grain_contacts);
    out.sliding_fraction = sliding / nc;
    out.rolling_fraction = rolling / nc;
    out.sliding_fraction_tol = sliding_tol / nc;
    out.rolling_fraction_tol = rolling_tol / nc;
  }
  return out;
}

}  // namespace dem

namespace dem {

// Particle form of Love-Weber, sigma = -(1/V) sum_p sum_c (x_c - x_p) (x) f_c->p over grains:
// branch (x) force-on-2 for a grain pair; only the grain's side of a grain-pebble contact,
// since the pebbles are the boundary. `force_on_2(c)` gives pair c's force.
template <class ForceOn2>
Mat3 love_stress_of(const System& s, ForceOn2 force_on_2) {
  const Particles& p = s.particles;
  const PairList& pl = s.pairs;
  Mat3 love = Mat3::Zero();
  for (size_t c = 0; c < pl.size(); ++c) {
    if (!pl.active(c)) continue;
    const uint32_t i = pl.p1[c], j = pl.p2[c];
    const Vec3 branch = p.x[j] + s.cell.image_shift(pl.image[c]) - p.x[i];
    const bool gi = p.kind[i] == Kind::grain, gj = p.kind[j] == Kind::grain;
    const Vec3 force = force_on_2(c);
    if (gi && gj) {
      love += branch * force.transpose();
    } else {
      const double dist = branch.norm();
      const uint32_t g = gi ? i : j;
      const double lever = p.radius[g] - 0.5 * (p.radius[i] + p.radius[j] - dist);
      const Vec3 n = branch / dist;
      const Vec3 arm = gi ? Vec3(lever * n) : Vec3(-lever * n);
      const Vec3 f_on_grain = gi ? Vec3(-force) : force;
      love -= arm * f_on_grain.transpose();
    }
  }
  return 0.5 * (love + love.transpose()) / s.volume();
}

Mat3 love_stress(const System& s) {
  return love_stress_of(s, [&](size_t c) { return Vec3(s.pairs.force[c]); });
}

Mat3 viscous_stress(const System& s) {
  const PairList& pl = s.pairs;
  // The total force less the springs' parts (F_n^l n and the stored F_s).
  return love_stress_of(s, [&](size_t c) {
    return Vec3(pl.force[c] - pl.normal_spring[c] * pl.normal[c] - pl.shear_force[c]);
  });
}

}  // namespace dem
