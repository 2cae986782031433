// Two-sphere head-on impacts through the full System (neighbour list, kernel, integrator):
// restitution, contact duration and maximum overlap against the linear spring-dashpot theory.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "dem/measure.hpp"
#include "scene_helpers.hpp"

namespace dem {
namespace {

struct ImpactResult {
  double restitution;
  double duration;     // s
  double max_overlap;  // m
};

ImpactResult impact(const Material& m, double r1, double r2, double v_rel,
                    double steps_per_contact) {
  System s = test::open_scene(m);
  const double gap = 1e-7;
  s.particles.add(0, Kind::grain, r1, m.density, Vec3(0, 0, 0), Vec3(0.5 * v_rel, 0, 0));
  s.particles.add(1, Kind::grain, r2, m.density, Vec3(r1 + r2 + gap, 0, 0),
                  Vec3(-0.5 * v_rel, 0, 0));
  const double m1 = s.particles.mass[0], m2 = s.particles.mass[1];
  const double mc = m1 * m2 / (m1 + m2);
  const double tc = std::numbers::pi / std::sqrt(m.kn / mc);
  s.numerics.dt = tc / steps_per_contact;
  s.numerics.skin = 2e-6;
  s.initialize();
  int touching = 0;
  double max_overlap = 0;
  bool started = false;
  for (int step = 0; step < 100000; ++step) {
    s.compute_forces();
    const bool active = s.pairs.size() > 0 && s.pairs.active(0);
    if (active) {
      started = true;
      ++touching;
      const double overlap = r1 + r2 - (s.particles.x[1] - s.particles.x[0]).norm();
      max_overlap = std::max(max_overlap, overlap);
    } else if (started) {
      break;
    }
    s.advance();
  }
  const double v_after = s.particles.v[1].x() - s.particles.v[0].x();
  return {v_after / v_rel, touching * s.numerics.dt, max_overlap};
}

TEST(NormalImpact, RestitutionFollowsBeta) {
  for (double beta : {0.0, 0.1, 0.45, 0.8}) {
    Material m;
    m.beta_n = m.beta_s = beta;
    // Heavy damping leaves a tiny rebound velocity: resolve the contact finer.
    const ImpactResult r = impact(m, 9e-5, 9e-5, 0.1, beta > 0.5 ? 2000 : 200);
    EXPECT_NEAR(r.restitution, test::theory_restitution(beta),
                0.01 * test::theory_restitution(beta) + 1e-4)
        << "beta " << beta;
  }
  EXPECT_NEAR(test::theory_restitution(0.45), 0.2053, 1e-4);
}

TEST(NormalImpact, ContactDurationMatchesDampedHalfPeriod) {
  Material m;  // beta = 0.45
  const ImpactResult r = impact(m, 9e-5, 9e-5, 0.1, 200);
  const double mass = sphere_mass(9e-5, m.density);
  const double omega0 = std::sqrt(m.kn / (0.5 * mass));
  const double tc = std::numbers::pi / (omega0 * std::sqrt(1 - m.beta_n * m.beta_n));
  // One step resolution at ~220 steps per contact.
  EXPECT_NEAR(r.duration, tc, 0.01 * tc);
  EXPECT_NEAR(tc, 1.23e-6, 0.01e-6);  // physics.md: equal 0.18 mm spheres
}

TEST(NormalImpact, UnequalSizesUseReducedMass) {
  Material m;
  m.beta_n = m.beta_s = 0.0;
  const double r1 = 7e-5, r2 = 1.15e-4, v = 0.2;
  const ImpactResult r = impact(m, r1, r2, v, 300);
  const double m1 = sphere_mass(r1, m.density), m2 = sphere_mass(r2, m.density);
  const double mc = m1 * m2 / (m1 + m2);
  EXPECT_NEAR(r.restitution, 1.0, 1e-3);
  EXPECT_NEAR(r.max_overlap, v * std::sqrt(mc / m.kn), 0.005 * v * std::sqrt(mc / m.kn));
  const double tc = std::numbers::pi * std::sqrt(mc / m.kn);
  EXPECT_NEAR(r.duration, tc, 0.01 * tc);
  Material damped;
  const ImpactResult rd = impact(damped, r1, r2, v, 300);
  EXPECT_NEAR(rd.restitution, test::theory_restitution(0.45),
              0.01 * test::theory_restitution(0.45));
}

TEST(NormalImpact, NoTensionModeRestitutesMore) {
  Material m;
  m.dashpot_mode = DashpotMode::no_tension;
  const ImpactResult r = impact(m, 9e-5, 9e-5, 0.1, 200);
  EXPECT_GT(r.restitution, test::theory_restitution(0.45) + 0.01);
}

}  // namespace
}  // namespace dem
