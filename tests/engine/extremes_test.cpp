// Scenes at the edges of the parameter space (issue 6, "Stress tests", extremes): stiffness
// ratios 0.01 and 1, friction 0 and 10, rolling friction 0 and 1, damping 0 and 0.99, one
// grain, two grains, a gas without contacts, a periodic box three diameters wide, rattlers only,
// grains exactly on the periodic boundary and a grain exactly at a wall surface. Each runs a few
// hundred steps at 0.5 x the critical estimate with the stability guard every 50 steps and all
// state finite; a physics oracle is checked where one exists. The collision oracles
// (restitution, energy) hold at 0.5 x critical, where a contact lasts only 13-31 steps, and at
// a step that resolves the contact (see the comments in the tests for the measured numbers).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <numbers>
#include <random>

#include "dem/measure.hpp"
#include "dem/stability_guard.hpp"
#include "scene_helpers.hpp"

namespace dem {
namespace {

constexpr double kDtFactor = 0.5;

// initialize() wants a positive step; the critical estimate needs the initialized scene.
void prepare(System& s, double skin, double dt_factor = kDtFactor) {
  s.numerics.skin = skin;
  s.numerics.dt = 1.0;
  s.initialize();
  s.numerics.dt = dt_factor * critical_time_step(s);
  ASSERT_GT(s.numerics.dt, 0.0);
  ASSERT_TRUE(std::isfinite(s.numerics.dt));
}

void expect_all_finite(const System& s) {
  const Particles& p = s.particles;
  for (size_t i = 0; i < p.size(); ++i) {
    ASSERT_TRUE(p.x[i].allFinite()) << "x of grain " << p.id[i];
    ASSERT_TRUE(p.v[i].allFinite()) << "v of grain " << p.id[i];
    ASSERT_TRUE(p.w[i].allFinite()) << "w of grain " << p.id[i];
    ASSERT_TRUE(p.force[i].allFinite()) << "force of grain " << p.id[i];
    ASSERT_TRUE(p.torque[i].allFinite()) << "torque of grain " << p.id[i];
  }
}

// `steps` steps: forces, then `each` (sees current forces and histories), the guard every 50
// steps and at the last, then the leap-frog update.
void run_guarded(System& s, int steps, const std::function<void(const System&)>& each = {}) {
  s.compute_forces();
  const EnergyBaseline baseline = energy_baseline(s);
  for (int k = 0; k < steps; ++k) {
    if (k > 0) s.compute_forces();
    if (each) each(s);
    if (k % 50 == 0 || k == steps - 1) {
      const auto trip = check_stability(s, GuardLimits{}, baseline);
      ASSERT_FALSE(trip) << trip->message();
      expect_all_finite(s);
    }
    s.advance();
  }
  s.compute_forces();
  expect_all_finite(s);
}

// n^3 equal grains (radius r) on a simple cubic lattice compressed by `squeeze` of a diameter,
// positions jittered, random velocities and spins: dense, every grain with about six contacts.
System lattice(int n, const Material& m, uint64_t seed, double squeeze = 1e-3, double r = 1e-4,
               double vmax = 0.01) {
  System s;
  s.material = m;
  const double a = 2 * r * (1 - squeeze);
  s.cell.lengths = Vec3::Constant(n * a);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  uint64_t id = 0;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Vec3 x =
            a * Vec3(i + 0.5, j + 0.5, k + 0.5) + 1e-4 * r * Vec3(u(rng), u(rng), u(rng));
        const Vec3 v = vmax * Vec3(u(rng), u(rng), u(rng));
        const Vec3 w = (vmax / r) * Vec3(u(rng), u(rng), u(rng));
        s.particles.add(id++, Kind::grain, r, m.density, x, v, w);
      }
  return s;
}

System sheared_lattice(int n, const Material& m, uint64_t seed, double rate = 10.0) {
  System s = lattice(n, m, seed);
  s.cell.lees_edwards = true;
  s.cell.shear_rate = rate;
  return s;
}

// The sheared lattice of a material at the edge of its range: 300 steps under the guards.
void shear_lattice_under_guards(const Material& m, uint64_t seed) {
  System s = sheared_lattice(4, m, seed);
  prepare(s, 1e-5);
  run_guarded(s, 300);
}

struct Collision {
  double normal_restitution;
  double kinetic_before, kinetic_after;  // J, translational + rotational
  int contact_steps;
};

// Two equal grains (radius 1e-4) meeting at relative normal speed v_n and tangential speed v_t,
// at 0.5 x the critical estimate; run guarded until well after they separate.
Collision binary_collision(const Material& m, double v_n, double v_t,
                           double dt_factor = kDtFactor) {
  System s = test::open_scene(m);
  const double r = 1e-4;
  const Vec3 c(5e-3, 5e-3, 5e-3);
  s.particles.add(0, Kind::grain, r, m.density, c, Vec3(0.5 * v_n, 0.5 * v_t, 0));
  s.particles.add(1, Kind::grain, r, m.density, c + Vec3(2 * r + 2e-7, 0, 0),
                  Vec3(-0.5 * v_n, -0.5 * v_t, 0));
  Collision out{};
  prepare(s, 2e-6, dt_factor);
  if (::testing::Test::HasFatalFailure()) return out;
  out.kinetic_before = mechanical_energy(s).kinetic;
  bool touched = false, separated = false;
  int after = 0;
  Vec3 n = Vec3::UnitX();  // the contact normal at the last step in contact
  const auto each = [&](const System& st) {
    const bool active = st.pairs.size() > 0 && st.pairs.active(0);
    if (active) {
      n = st.pairs.normal[0];
      if (st.particles.id[st.pairs.p1[0]] != 0) n = -n;  // from grain 0 to grain 1
      touched = true;
      ++out.contact_steps;
    } else if (touched) {
      separated = true;
    }
  };
  // Enough for the approach (2e-7 m), the contact (~11 steps here) and a margin; with heavy
  // damping the grains separate slowly, so run on until they have or the budget is spent.
  for (int round = 0; round < 40 && !(separated && after > 0); ++round) {
    run_guarded(s, 100, each);
    if (::testing::Test::HasFatalFailure()) return out;
    if (separated) ++after;
  }
  EXPECT_TRUE(touched);
  const size_t i0 = s.particles.index_of(0), i1 = s.particles.index_of(1);
  const double vn_after = (s.particles.v[i1] - s.particles.v[i0]).dot(n);
  out.normal_restitution = vn_after / v_n;
  out.kinetic_after = mechanical_energy(s).kinetic;
  return out;
}

// --- Stiffness ratio ----------------------------------------------------------------------

TEST(Extremes, ShearToNormalStiffnessRatioHundredthAndOne) {
  for (double ratio : {0.01, 1.0}) {
    SCOPED_TRACE("ks/kn = " + std::to_string(ratio));
    Material m;
    m.ks = ratio * m.kn;
    // Oblique binary collision: the normal restitution does not depend on k_s. At 0.5 x the
    // critical estimate the contact lasts 18 (k_s/k_n = 0.01) or 31 (1) steps; e comes out
    // 0.2057 and 0.2054 against 0.2053 (0.19 % and 0.01 %), and at 0.05 x (190 and 310 steps)
    // 0.2053 for both.
    const double e = test::theory_restitution(m.beta_n);
    const Collision coarse = binary_collision(m, 0.1, 0.05);
    if (HasFatalFailure()) return;
    EXPECT_NEAR(coarse.normal_restitution, e, 0.02 * e) << coarse.contact_steps << " steps";
    const Collision c = binary_collision(m, 0.1, 0.05, 0.05);
    if (HasFatalFailure()) return;
    EXPECT_NEAR(c.normal_restitution, e, 0.02 * e) << c.contact_steps << " steps in contact";
    // A dense sheared lattice runs.
    shear_lattice_under_guards(m, 11);
    if (HasFatalFailure()) return;
  }
}

// --- Sliding friction -----------------------------------------------------------------------

TEST(Extremes, ZeroFrictionNeverCarriesShearForce) {
  Material m;
  m.mu = 0.0;
  m.beta_s = 0.0;  // the shear dashpot (dp_mode 0) is not limited by Coulomb: switch it off
  System s = sheared_lattice(4, m, 12);
  prepare(s, 1e-5);
  size_t contact_steps = 0;
  double max_tangential = 0.0, max_force = 0.0;
  run_guarded(s, 300, [&](const System& st) {
    for (size_t c = 0; c < st.pairs.size(); ++c) {
      const ContactHistory h = st.pairs.history(c);
      if (!h.active) continue;
      ++contact_steps;
      ASSERT_EQ(h.shear_force.norm(), 0.0) << "pair " << c;
      const Vec3 f = st.pairs.force[c];
      max_tangential = std::max(max_tangential, (f - f.dot(h.normal) * h.normal).norm());
      max_force = std::max(max_force, f.norm());
    }
  });
  EXPECT_GT(contact_steps, 1000u);
  // The total force on a contact is normal (to round-off of the projection).
  EXPECT_LE(max_tangential, 1e-12 * max_force);
}

TEST(Extremes, FrictionTenRuns) {
  Material m;
  m.mu = 10.0;
  shear_lattice_under_guards(m, 13);
}

// --- Rolling friction -------------------------------------------------------------------------

TEST(Extremes, RollingFrictionZeroHasNoRollingMoment) {
  Material m;
  m.mu_r = 0.0;
  System s = sheared_lattice(4, m, 14);
  prepare(s, 1e-5);
  size_t contact_steps = 0;
  run_guarded(s, 300, [&](const System& st) {
    for (size_t c = 0; c < st.pairs.size(); ++c) {
      const ContactHistory h = st.pairs.history(c);
      if (!h.active) continue;
      ++contact_steps;
      ASSERT_EQ(h.rolling_moment.norm(), 0.0);
    }
  });
  EXPECT_GT(contact_steps, 1000u);
}

TEST(Extremes, RollingFrictionOneRuns) {
  Material m;
  m.mu_r = 1.0;
  shear_lattice_under_guards(m, 15);
}

// --- Damping ------------------------------------------------------------------------------

TEST(Extremes, NoDampingConservesEnergyInAFrictionlessHeadOnCollision) {
  Material m = test::undamped();
  m.mu = 0.0;
  m.mu_r = 0.0;
  // At 0.5 x the critical estimate (13 steps in contact) the collision loses 1.5e-4 of the
  // kinetic energy: the impulses across the step boundary (ContactLaw::boundary_spring) are
  // exact for a steady rate only.
  const Collision coarse = binary_collision(m, 0.1, 0.0);
  if (HasFatalFailure()) return;
  EXPECT_NEAR(coarse.kinetic_after, coarse.kinetic_before, 1e-3 * coarse.kinetic_before);
  const Collision c = binary_collision(m, 0.1, 0.0, 0.1);
  if (HasFatalFailure()) return;
  EXPECT_NEAR(c.kinetic_after, c.kinetic_before, 1e-3 * c.kinetic_before);
  EXPECT_NEAR(c.normal_restitution, 1.0, 1e-3);
  // And a dense undamped sheared lattice runs.
  shear_lattice_under_guards(m, 16);
}

TEST(Extremes, DampingRatio099) {
  Material m;
  m.beta_n = m.beta_s = 0.99;
  const Collision c = binary_collision(m, 0.1, 0.0);
  if (HasFatalFailure()) return;
  // Theory: e = exp(-22), nothing measurable comes back.
  EXPECT_LT(std::abs(c.normal_restitution), 0.02) << c.normal_restitution;
  EXPECT_LT(c.kinetic_after, 1e-3 * c.kinetic_before);
  shear_lattice_under_guards(m, 17);
}

// --- Few grains -----------------------------------------------------------------------------

TEST(Extremes, OneGrainMovesOnlyByItsVelocity) {
  Material m;
  System s = test::open_scene(m);
  const Vec3 v0(0.013, -0.007, 0.021), w0(3.0, -1.0, 2.0);
  s.particles.add(0, Kind::grain, 1e-4, m.density, Vec3(5e-3, 5e-3, 5e-3), v0, w0);
  prepare(s, 1e-5);
  Vec3 x = s.particles.x[0];
  const double dt = s.numerics.dt;
  run_guarded(s, 400, [&](const System& st) {
    ASSERT_EQ(st.particles.force[0], Vec3::Zero());
    ASSERT_EQ(st.particles.torque[0], Vec3::Zero());
  });
  if (HasFatalFailure()) return;
  for (int k = 0; k < 400; ++k) x += v0 * dt;  // the integrator's own update, step by step
  EXPECT_EQ(s.particles.v[0], v0);
  EXPECT_EQ(s.particles.w[0], w0);
  EXPECT_EQ(s.particles.x[0], x) << (s.particles.x[0] - x).transpose();
  EXPECT_EQ(s.step, 400u);
}

TEST(Extremes, TwoGrainsThatNeverMeetKeepTheirKineticEnergyExactly) {
  Material m;
  System s;
  s.material = m;
  s.cell.lengths = Vec3::Constant(2e-3);  // periodic: they wrap, never meet (same x-speed)
  s.particles.add(0, Kind::grain, 1e-4, m.density, Vec3(5e-4, 5e-4, 5e-4), Vec3(0.02, 0, 0),
                  Vec3(0, 0, 5));
  s.particles.add(1, Kind::grain, 1.15e-4, m.density, Vec3(5e-4, 1.5e-3, 1.5e-3),
                  Vec3(0.02, 0, 0.0), Vec3(1, 2, 3));
  prepare(s, 1e-5);
  const double k0 = mechanical_energy(s).kinetic;
  run_guarded(s, 400, [&](const System& st) {
    for (size_t c = 0; c < st.pairs.size(); ++c) ASSERT_FALSE(st.pairs.active(c));
    ASSERT_EQ(mechanical_energy(st).kinetic, k0);
  });
}

TEST(Extremes, GasWithoutContactsKeepsItsKineticEnergyExactly) {
  Material m;
  // 60 grains in a box of 3 mm: about 0.3 % solid; slow enough that none meet in 300 steps.
  System s = test::random_periodic_gas(60, 3e-3, 21, 1e-3, m);
  prepare(s, 1e-5);
  // Reject-sampled placements may leave grains close: check the claim rather than assume it.
  const double k0 = mechanical_energy(s).kinetic;
  ASSERT_GT(k0, 0.0);
  run_guarded(s, 300, [&](const System& st) {
    for (size_t c = 0; c < st.pairs.size(); ++c) ASSERT_FALSE(st.pairs.active(c));
    ASSERT_EQ(mechanical_energy(st).kinetic, k0);
  });
}

// --- Dense and empty ---------------------------------------------------------------------

TEST(Extremes, PeriodicBoxThreeDiametersWideRuns) {
  Material m;
  System s = sheared_lattice(3, m, 31);
  ASSERT_NEAR(s.cell.lengths.x(), 3 * 2e-4, 1e-6);
  prepare(s, 1e-5);
  s.compute_forces();
  size_t active = 0;
  for (size_t c = 0; c < s.pairs.size(); ++c) active += s.pairs.active(c);
  EXPECT_EQ(active, 27u * 6u / 2u) << "every grain touches its six neighbours";
  run_guarded(s, 400);
}

TEST(Extremes, AllRattlersStayPut) {
  Material m;
  // A lattice opened up by 1 % of a diameter: no grain touches another.
  System s = lattice(5, m, 41, -0.01, 1e-4, 0.0);
  for (auto& w : s.particles.w) w = Vec3::Zero();
  prepare(s, 1e-6);
  std::vector<Vec3> x0(s.particles.size());
  for (size_t i = 0; i < x0.size(); ++i) x0[s.particles.id[i]] = s.particles.x[i];
  run_guarded(s, 300, [&](const System& st) {
    for (size_t c = 0; c < st.pairs.size(); ++c) ASSERT_FALSE(st.pairs.active(c));
  });
  if (HasFatalFailure()) return;
  for (size_t i = 0; i < x0.size(); ++i) {
    EXPECT_EQ(s.particles.v[i], Vec3::Zero());
    EXPECT_EQ(s.particles.x[s.particles.index_of(i)], x0[i]);
  }
}

// --- Boundaries -------------------------------------------------------------------------

// Two grains overlapping by `overlap` across the periodic boundary in x: one at x = 0, the other
// at the largest double below L, offset in y. Returns the force on grain 0 at the first step.
Vec3 boundary_pair_force(double x0, double x1, double overlap, System* out = nullptr) {
  Material m = test::undamped();
  System s;
  s.material = m;
  const double L = 1e-3, r = 1e-4;
  s.cell.lengths = Vec3::Constant(L);
  s.particles.add(0, Kind::grain, r, m.density, Vec3(x0, 5e-4, 5e-4));
  s.particles.add(1, Kind::grain, r, m.density, Vec3(x1, 5e-4 + 2 * r - overlap, 5e-4));
  prepare(s, 1e-5);
  s.compute_forces();
  const Vec3 f = s.particles.force[s.particles.index_of(0)];
  if (out) *out = s;
  return f;
}

TEST(Extremes, GrainsExactlyOnThePeriodicBoundary) {
  const double L = 1e-3, overlap = 1e-7;
  const double below_L = std::nextafter(L, 0.0);
  System s;
  const Vec3 f_edge = boundary_pair_force(0.0, below_L, overlap, &s);
  if (HasFatalFailure()) return;
  // The same pair in the middle of the cell: the boundary must not change the contact.
  const Vec3 f_mid = boundary_pair_force(0.5 * L, 0.5 * L, overlap);
  const double kn = Material{}.kn;
  EXPECT_NEAR(f_mid.norm(), kn * overlap, 1e-6 * kn * overlap);
  EXPECT_NEAR(f_edge.y(), f_mid.y(), 1e-6 * kn * overlap);
  EXPECT_NEAR(f_edge.x(), 0.0, 1e-6 * kn * overlap);
  // Both on the boundary, also wrapped over it by small velocities, at 0.5 x critical.
  for (int c = 0; c < 2; ++c) {
    EXPECT_GE(s.particles.x[c].x(), 0.0);
    EXPECT_LT(s.particles.x[c].x(), L);
  }
  s.particles.v[s.particles.index_of(0)] = Vec3(-0.01, 0, 0);
  s.particles.v[s.particles.index_of(1)] = Vec3(0.01, 0, 0.003);
  run_guarded(s, 300);
  // A corner: a grain at the origin with neighbours across all three faces.
  Material m;
  System corner;
  corner.material = m;
  corner.cell.lengths = Vec3::Constant(L);
  const double r = 1e-4, d = 2 * r - 1e-7;
  corner.particles.add(0, Kind::grain, r, m.density, Vec3(0, 0, 0));
  corner.particles.add(1, Kind::grain, r, m.density, Vec3(L - d, 0, 0));
  corner.particles.add(2, Kind::grain, r, m.density, Vec3(below_L, d, 0));
  corner.particles.add(3, Kind::grain, r, m.density, Vec3(0, below_L, d));
  corner.particles.add(4, Kind::grain, r, m.density, Vec3(0.5 * L, below_L, below_L));
  prepare(corner, 1e-5);
  run_guarded(corner, 300);
}

TEST(Extremes, GrainExactlyAtTheWallSurface) {
  // A grain between two single-pebble walls, touching both with zero overlap; the top wall then
  // presses down (as in EnergyBalance.UndampedFrictionlessWallSqueezeStoresTheWork).
  for (bool damped : {false, true}) {
    SCOPED_TRACE(damped ? "Table 1 material" : "undamped, frictionless");
    Material m = damped ? Material{} : test::undamped();
    if (!damped) m.mu = m.mu_r = 0.0;
    System s = test::grain_between_pebbles(m, 0.0);
    prepare(s, 1e-6);
    // The grain's surface is on both wall surfaces (to round-off): no force to speak of.
    s.compute_forces();
    const size_t g = s.particles.index_of(2);
    EXPECT_LT(s.particles.force[g].norm(), 1e-12 * m.kn * 1e-4);  // the grain radius
    // At rest nothing happens.
    const Vec3 x0 = s.particles.x[g];
    run_guarded(s, 200);
    if (HasFatalFailure()) return;
    EXPECT_LT((s.particles.x[s.particles.index_of(2)] - x0).norm(), 1e-15);
    // Squeeze at 1 mm/s: the grain stays between the walls, the guard's energy balance holds.
    s.walls.top().velocity = Vec3(0, 0, -1e-3);
    run_guarded(s, 400);
    if (HasFatalFailure()) return;
    const double zg = s.particles.x[s.particles.index_of(2)].z();
    EXPECT_GT(zg, s.walls.bottom().contact_plane(false));
    EXPECT_LT(zg, s.walls.top().contact_plane(true));
  }
}

}  // namespace
}  // namespace dem
