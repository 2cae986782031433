// Conservation oracles (physics.md 6.6, 6.7): energy without damping, momentum always.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/measure.hpp"
#include "scene_helpers.hpp"

namespace dem {
namespace {

struct EnergyTrace {
  double worst_gain = 0.0;    // max (E - E0)/E0
  double worst_change = 0.0;  // max |E - E0|/E0
  size_t contacts_seen = 0;
};

EnergyTrace trace_energy(const Material& m, int steps) {
  System s = test::random_periodic_gas(50, 1.6e-3, 7, 0.4, m);
  s.numerics.skin = 2e-5;
  s.numerics.dt = 0.2 * critical_time_step(s);
  s.initialize();
  s.compute_forces();
  const Measurements start = measure(s);
  const double e0 = start.kinetic_energy + start.strain_energy;
  EnergyTrace t;
  for (int step = 1; step <= steps; ++step) {
    s.advance();
    s.compute_forces();
    if (step % 10 == 0) {
      const Measurements now = measure(s);
      t.contacts_seen += now.grain_contacts;
      const double rel = (now.kinetic_energy + now.strain_energy - e0) / e0;
      t.worst_gain = std::max(t.worst_gain, rel);
      t.worst_change = std::max(t.worst_change, std::abs(rel));
    }
  }
  return t;
}

TEST(Energy, ConservedWithoutDampingOrFrictionOverManyCollisions) {
  Material m = test::undamped();
  m.mu = 0.0;
  m.mu_r = 0.0;
  const EnergyTrace t = trace_energy(m, 200000);
  EXPECT_GT(t.contacts_seen, 200u);  // the gas really collides
  // Leap-frog energy oscillates at O((omega dt)^2) during contacts; no drift.
  EXPECT_LT(t.worst_change, 2e-4);
}

TEST(Energy, FrictionAndRollingSpringsNeverCreateEnergy) {
  // Every Coulomb slider saturates as F_n -> 0 at separation, so frictional collisions
  // dissipate; but a transport or slip error that creates energy would show up as a gain.
  Material m = test::undamped();
  m.mu = 10.0;
  m.mu_r = 10.0;
  const EnergyTrace t = trace_energy(m, 200000);
  EXPECT_GT(t.contacts_seen, 100u);
  EXPECT_LT(t.worst_gain, 2e-4);
  EXPECT_GT(t.worst_change, 1e-3);  // and dissipation really happened
}

Vec3 linear_momentum(const System& s) {
  Vec3 p = Vec3::Zero();
  for (size_t i = 0; i < s.particles.size(); ++i) p += s.particles.mass[i] * s.particles.v[i];
  return p;
}

// Leap-frog angular momentum sum(x_{n+1} x m v_{n+1/2} + I w_{n+1/2}) about the origin,
// exact for forces acting at a common contact point with opposite moments.
Vec3 angular_momentum(const System& s) {
  Vec3 l = Vec3::Zero();
  const Particles& p = s.particles;
  for (size_t i = 0; i < p.size(); ++i)
    l += p.x[i].cross(p.mass[i] * p.v[i]) + p.inertia[i] * p.w[i];
  return l;
}

TEST(Momentum, FreeClusterConservesLinearAndAngularMomentumToRoundOff) {
  Material m;  // damped, frictional, rolling: dissipation must not create momentum
  System gas = test::random_periodic_gas(60, 1.3e-3, 11, 0.5, m);
  // Same grains in an open box: a free cluster.
  System s = test::open_scene(m);
  s.particles = gas.particles;
  // Converging velocities so that the cluster collides before it disperses.
  const Vec3 centre = Vec3::Constant(0.65e-3);
  for (size_t i = 0; i < s.particles.size(); ++i) {
    s.particles.v[i] += -3000.0 * (s.particles.x[i] - centre);
    s.particles.w[i] = Vec3(100.0 * i, -50.0, 20.0);
  }
  s.numerics.skin = 2e-5;
  s.numerics.dt = 0.3 * critical_time_step(s);
  s.initialize();
  s.run(1);
  const Vec3 p0 = linear_momentum(s), l0 = angular_momentum(s);
  double pscale = 0, lscale = 0;
  for (size_t i = 0; i < s.particles.size(); ++i) {
    pscale += s.particles.mass[i] * s.particles.v[i].norm();
    lscale += s.particles.x[i].norm() * s.particles.mass[i] * s.particles.v[i].norm() +
              s.particles.inertia[i] * s.particles.w[i].norm();
  }
  size_t contacts = 0;
  for (int step = 0; step < 20000; ++step) {
    s.run(1);
    if (step % 100 == 0)
      for (size_t c = 0; c < s.pairs.size(); ++c) contacts += s.pairs.active(c);
  }
  EXPECT_GT(contacts, 10u);
  EXPECT_LT((linear_momentum(s) - p0).norm(), 1e-12 * pscale);
  EXPECT_LT((angular_momentum(s) - l0).norm(), 1e-11 * lscale);
}

TEST(Momentum, PeriodicBoxConservesLinearMomentum) {
  Material m;
  System s = test::random_periodic_gas(60, 1.3e-3, 5, 0.5, m);
  s.numerics.skin = 2e-5;
  s.numerics.dt = 0.3 * critical_time_step(s);
  s.initialize();
  const Vec3 p0 = linear_momentum(s);
  double scale = 0;
  for (size_t i = 0; i < s.particles.size(); ++i)
    scale += s.particles.mass[i] * s.particles.v[i].norm();
  s.run(20000);
  EXPECT_GT(s.rebuild_count, 1u);
  EXPECT_LT((linear_momentum(s) - p0).norm(), 1e-12 * scale);
}

}  // namespace
}  // namespace dem
