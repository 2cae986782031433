#pragma once
// A two-grain impact through the full System (neighbour list, kernel, integrator), measured
// against the linear spring-dashpot theory: what the collision oracles and the restitution
// table of docs/reliability.md run.
#include <algorithm>
#include <cmath>
#include <numbers>

#include "dem/system.hpp"
#include "dem/time_step.hpp"

namespace dem {

// Coefficient of normal restitution of the linear spring-dashpot with damping ratio beta.
inline double theory_restitution(double beta) {
  return std::exp(-std::numbers::pi * beta / std::sqrt(1 - beta * beta));
}

struct Impact {
  double r1 = 9e-5, r2 = 9e-5;  // m
  double v_normal = 0.1;        // m/s, approach speed along the line of centres
  double v_tangential = 0.0;    // m/s, sliding speed of 2 past 1 (an oblique impact)
  double spin = 0.0;            // rad/s, of grain 2 about z (with the tangential speed: rolling)
  // The time step: dt_factor times the scene's critical estimate (critical_time_step), or,
  // when steps_per_contact > 0, the undamped contact time pi sqrt(m_c / k_n) divided by it.
  double dt_factor = default_dt_factor;
  double steps_per_contact = 0.0;
  // Where within a step the grains touch: this fraction of one step's approach is added to
  // the gap.
  double phase = 0.0;
};

struct ImpactResult {
  double restitution;   // normal relative speed after / before
  double duration;      // s, steps in contact times dt
  double max_overlap;   // m
  double energy_ratio;  // kinetic energy (translation and rotation) after / before
  int steps;            // in contact
};

inline ImpactResult impact(const Material& m, const Impact& c) {
  System s;
  s.material = m;
  s.cell.periodic = {false, false, false};
  s.cell.lengths = Vec3(1e-2, 1e-2, 1e-2);
  const double gap = 1e-8;
  s.particles.add(0, Kind::grain, c.r1, m.density, Vec3(0, 0, 0),
                  Vec3(0.5 * c.v_normal, -0.5 * c.v_tangential, 0));
  s.particles.add(1, Kind::grain, c.r2, m.density, Vec3(c.r1 + c.r2 + gap, 0, 0),
                  Vec3(-0.5 * c.v_normal, 0.5 * c.v_tangential, 0), Vec3(0, 0, c.spin));
  const double m1 = s.particles.mass[0], m2 = s.particles.mass[1];
  const double mc = m1 * m2 / (m1 + m2);
  s.numerics.skin = 2e-6;
  if (c.steps_per_contact > 0)
    s.numerics.dt = std::numbers::pi / std::sqrt(m.kn / mc) / c.steps_per_contact;
  else
    s.numerics.dt = c.dt_factor * critical_time_step(s);
  s.particles.x[0].x() -= 0.5 * c.phase * c.v_normal * s.numerics.dt;
  s.particles.x[1].x() += 0.5 * c.phase * c.v_normal * s.numerics.dt;
  s.initialize();
  auto kinetic = [&] {
    double e = 0.0;
    for (size_t i = 0; i < 2; ++i)
      e += 0.5 * s.particles.mass[i] * s.particles.v[i].squaredNorm() +
           0.5 * s.particles.inertia[i] * s.particles.w[i].squaredNorm();
    return e;
  };
  const double e_before = kinetic();
  int touching = 0;
  double max_overlap = 0;
  bool started = false;
  Vec3 n_after = Vec3::UnitX();
  for (int step = 0; step < 1000000; ++step) {
    const Vec3 d = s.particles.x[1] - s.particles.x[0];
    const double overlap = c.r1 + c.r2 - d.norm();
    s.compute_forces();
    s.advance();
    if (overlap > 0) {
      started = true;
      ++touching;
      max_overlap = std::max(max_overlap, overlap);
      n_after = d.normalized();
    } else if (started) {
      break;  // after the step that found them apart, which gives the release impulse
    }
  }
  const Vec3 v_after = s.particles.v[1] - s.particles.v[0];
  return {v_after.dot(n_after) / c.v_normal, touching * s.numerics.dt, max_overlap,
          kinetic() / e_before, touching};
}

// The worst errors over contacts that start at eight places within a step.
struct ImpactSpread {
  double worst_error = 0.0;         // max |e / e_theory - 1|
  double worst_energy_error = 0.0;  // max |E_after / E_before - 1|
  int steps = 0;                    // in contact, at the first phase
};

inline ImpactSpread impact_over_phases(const Material& m, Impact c, double theory) {
  ImpactSpread out;
  for (int k = 0; k < 8; ++k) {
    c.phase = (k + 0.5) / 8.0;
    const ImpactResult r = impact(m, c);
    if (k == 0) out.steps = r.steps;
    out.worst_error = std::max(out.worst_error, std::abs(r.restitution / theory - 1.0));
    out.worst_energy_error = std::max(out.worst_energy_error, std::abs(r.energy_ratio - 1.0));
  }
  return out;
}

}  // namespace dem
