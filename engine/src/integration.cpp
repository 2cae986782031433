// The leap-frog step, the walls' kinematics, the rebuild criterion it checks and the step's
// bound by the sliding dashpots.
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

namespace {

// Upper-triangular cell matrix H (image k sits at H k); an axis closed by walls has no images
// and takes a unit column.
Mat3 cell_matrix(const Cell& c) {
  Mat3 h = Mat3::Identity();
  for (int a = 0; a < 3; ++a)
    if (c.periodic[a]) h(a, a) = c.lengths[a];
  if (c.lees_edwards && c.periodic[2]) h(0, 2) = c.shear_offset;
  return h;
}

// The homogeneous motion since the last rebuild, x0 -> x0 + t + G (x0 - c). On a periodic
// axis G deforms as the cell did (G H0 = H - H0 column by column), so that a pair's image
// shift moves with it; along walls it follows them. Any G, t and c give a valid rebuild bound;
// these make the leftover (non-affine) displacements small.
struct AffineMotion {
  Mat3 gradient;
  Vec3 origin, translation;
};

// position(i): particle i's position at the end of the step being taken.
template <class Position>
AffineMotion affine_motion_since_rebuild(const System& s, Position position) {
  const Mat3 h0 = cell_matrix(s.reference_cell);
  AffineMotion m;
  m.gradient = (cell_matrix(s.cell) - h0) * h0.inverse();
  m.origin = 0.5 * s.reference_cell.lengths;
  m.translation.setZero();
  if (s.walls.present() && !s.cell.periodic[2] && !s.walls.bottom().pebbles.empty() &&
      !s.walls.top().pebbles.empty()) {
    const uint32_t b = s.walls.bottom().pebbles[0], t = s.walls.top().pebbles[0];
    const Vec3& xb0 = s.reference_positions[b];
    const Vec3& xt0 = s.reference_positions[t];
    const Vec3 db = position(b) - xb0, dt = position(t) - xt0;
    const double height = xt0.z() - xb0.z();
    if (height > 0.0) m.gradient.col(2) = (dt - db) / height;
    m.origin = xb0;
    m.translation = db;
  }
  return m;
}

// The two largest values of a set, with multiplicity: the same whatever order they come in.
struct TopTwo {
  double first = 0.0, second = 0.0;
  void add(double v) {
    if (v > first) {
      second = first;
      first = v;
    } else if (v > second) {
      second = v;
    }
  }
  void merge(const TopTwo& o) {
    add(o.first);
    add(o.second);
  }
};
#pragma omp declare reduction(top_two:TopTwo \
                              : omp_out.merge(omp_in)) initializer(omp_priv = TopTwo{})

// With u the displacement since the rebuild less the affine motion, a pair left out of the
// list (reference gap >= skin) can touch only once |u_i| + |u_j| + |G| (2 r_max + skin)
// reaches the skin: a bound on the two largest |u|, not twice the largest, so that one
// rattler in free flight does not set the rebuild rate alone.
struct RebuildBound {
  Mat3 gradient;
  Vec3 shift;
  double deformation;  // m, |G| (2 r_max + skin)
  template <class Position>
  RebuildBound(const System& s, double largest_radius, Position position) {
    const AffineMotion affine = affine_motion_since_rebuild(s, position);
    gradient = affine.gradient;
    shift = affine.translation - gradient * affine.origin;
    deformation = gradient.norm() * (2.0 * largest_radius + s.numerics.skin);
  }
  // |u|^2 of a particle now at x, at x0 at the rebuild.
  double squared_leftover(const Vec3& x, const Vec3& x0) const {
    return (x - x0 - gradient * x0 - shift).squaredNorm();
  }
  bool exceeded(const TopTwo& largest, double skin) const {
    return std::sqrt(largest.first) + std::sqrt(largest.second) + deformation > skin;
  }
};

}  // namespace

void System::set_wall_kinematics() {
  Particles& p = particles;
  for (const Wall& wall : walls.list) {
    for (uint32_t i : wall.pebbles) {
      // Pebbles follow the lateral strain of the periodic cell, as their images do.
      p.v[i] = wall.velocity +
               Vec3(cell.strain_rate.x() * p.x[i].x(), cell.strain_rate.y() * p.x[i].y(), 0.0);
      p.w[i].setZero();
    }
  }
}

void System::advance() {
  Particles& p = particles;
  const double dt = numerics.dt;
  set_wall_kinematics();
  for (Wall& wall : walls.list) {
    wall.z += wall.velocity.z() * dt;
    wall.displacement += wall.velocity * dt;
  }
  cell.advance(dt);
  // One expression for the loop and the prediction below, so that both give the same bits.
  auto kicked = [dt](const Vec3& v, const Vec3& f, double inv_mass) -> Vec3 {
    return v + f * (inv_mass * dt);
  };
  auto next_velocity = [&](uint32_t i) -> Vec3 {
    return p.kind[i] == Kind::grain ? kicked(p.v[i], p.force[i], p.inv_mass[i]) : p.v[i];
  };
  // The rebuild check rides on the integration loop (one pass over the particles, not two):
  // its affine motion needs the reference pebbles' positions at the end of this step, which
  // are computed here exactly as the loop will compute them.
  const RebuildBound bound(*this, largest_radius,
                           [&](uint32_t i) -> Vec3 { return p.x[i] + next_velocity(i) * dt; });
  TopTwo largest;
#pragma omp parallel reduction(top_two : largest) if (run_parallel())
  {
    const ThreadShare share = share_of(thread_number(), team_size());
    // Local pointers and a local bound: stores through Vec3 could alias the vectors' own
    // pointers, which the loop then reloaded from memory at every particle.
    const RebuildBound local_bound = bound;
    Vec3* const x = p.x.data();
    Vec3* const v = p.v.data();
    Vec3* const w = p.w.data();
    const Vec3* const force = p.force.data();
    const Vec3* const torque = p.torque.data();
    const Vec3* const x0 = reference_positions.data();
    const double* const inv_mass = p.inv_mass.data();
    const double* const inv_inertia = p.inv_inertia.data();
    const Kind* const kind = p.kind.data();
    for (uint32_t i = share.particle_begin; i < share.particle_end; ++i) {
      // A border particle's lines are also in the other core's cache: asking for them to be
      // written well ahead overlaps the wait for the other copy to be dropped. 64 particles
      // are about 0.3 us ahead, near this host's cache-line trip between its two cores (16
      // ahead left the integration on two threads at 1.3 times one thread's time, 64 at 1.1).
      constexpr uint32_t ahead = 64;
      if (i + ahead < share.particle_end) {
        __builtin_prefetch(x[i + ahead].data(), 1);
        __builtin_prefetch(v[i + ahead].data(), 1);
        __builtin_prefetch(w[i + ahead].data(), 1);
      }
      if (kind[i] == Kind::grain) {
        v[i] = kicked(v[i], force[i], inv_mass[i]);
        w[i] += torque[i] * (inv_inertia[i] * dt);
      }
      x[i] += v[i] * dt;
      largest.add(local_bound.squared_leftover(x[i], x0[i]));
    }
  }
  time += dt;
  ++step;
  if (bound.exceeded(largest, numerics.skin)) {
    rebuild();
    hold_step_to_sliding_dashpots();
  }
}

void System::hold_step_to_sliding_dashpots() {
  if (!(numerics.sliding_dashpot_fraction > 0.0) || !material.has_dashpots()) return;
  const double limit = numerics.sliding_dashpot_fraction * sliding_dashpot_step_limit(*this);
  if (numerics.dt > limit) {
    numerics.dt = limit;
    ++numerics.step_cuts;
  }
}

}  // namespace dem
