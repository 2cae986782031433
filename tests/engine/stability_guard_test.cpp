// The run-time stability guards: a sound state passes untouched, each kind of blow-up is
// caught and named, and an integration at three times the critical time step is stopped
// before anything non-finite exists.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>

#include "dem/measure.hpp"
#include "dem/stability_guard.hpp"
#include "scene_helpers.hpp"

namespace dem {
namespace {

// The shared 4,000-grain packing in its fixed periodic box, at rest: the boundaries do no work,
// so the energy balance is judged whatever the ledger holds.
System dense_packing(double dt_factor) {
  System s = test::load_bench_packing(test::bench_path("packing_N4000.csv"), Material{});
  s.numerics.skin = 1e-5;
  s.numerics.dt = 1.0;  // placeholder: initialize() wants a positive step
  s.initialize();
  s.numerics.dt = dt_factor * critical_time_step(s);
  return s;
}

// Two layers of 3 x 3 grains (radius 1 mm) resting on each other between a bottom and a top
// wall of 3 x 3 pebbles, x and y periodic.
System wall_scene() {
  constexpr double r = 1e-3, spacing = 2e-3;
  System s;
  s.cell.lengths = Vec3(3 * spacing, 3 * spacing, 3 * spacing);
  s.cell.periodic = {true, true, false};
  uint64_t id = 0;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i)
        s.particles.add(id++, Kind::grain, r, s.material.density,
                        Vec3((i + 0.5) * spacing, (j + 0.5) * spacing, (k + 1) * spacing - 1e-7));
  Wall bottom, top;
  bottom.z = 0.0;
  top.z = 3 * spacing;
  for (Wall* w : {&bottom, &top}) {
    w->pebble_radius = r;
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i)
        w->pebbles.push_back(static_cast<uint32_t>(
            s.particles.add(id++, Kind::wall, r, s.material.density,
                            Vec3((i + 0.5) * spacing, (j + 0.5) * spacing, w->z))));
  }
  s.walls.list = {bottom, top};
  s.numerics.skin = 1e-4;
  s.numerics.dt = 1.0;
  s.initialize();
  s.numerics.dt = 0.5 * critical_time_step(s);
  return s;
}

bool bitwise_equal(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (std::memcmp(&a[i][k], &b[i][k], sizeof(double)) != 0) return false;
  return true;
}

TEST(StabilityGuard, SoundPackingPassesAndIsLeftUntouched) {
  System s = dense_packing(0.8);
  s.compute_forces();
  const EnergyBaseline baseline = energy_baseline(s);
  const GuardLimits limits;
  for (int step = 0; step < 300; ++step) {
    if (step > 0) s.compute_forces();
    if (step % 10 == 0) {
      const System before = s;
      const auto trip = check_stability(s, limits, baseline);
      ASSERT_FALSE(trip) << trip->message();
      EXPECT_TRUE(bitwise_equal(before.particles.x, s.particles.x));
      EXPECT_TRUE(bitwise_equal(before.particles.v, s.particles.v));
      EXPECT_TRUE(bitwise_equal(before.particles.force, s.particles.force));
    }
    s.advance();
  }
}

TEST(StabilityGuard, ShearedPackingPasses) {
  // Lees-Edwards shear: the boundary works on the grains; whether or not the ledger books that
  // work, a sound shear must not trip.
  // At the shared benchmark's dt (1.04 x our critical estimate for this damped packing) the
  // rotational mode is unstable and the guard rightly trips: shear at 0.8 x the estimate.
  System s = test::sheared_bench_packing(10.0, 0.8 * 7.27683e-08);
  ASSERT_LT(s.numerics.dt, 0.81 * critical_time_step(s));
  s.compute_forces();
  const EnergyBaseline baseline = energy_baseline(s);
  for (int step = 0; step < 300; ++step) {
    if (step > 0) s.compute_forces();
    if (step % 50 == 0) {
      const auto trip = check_stability(s, GuardLimits{}, baseline);
      ASSERT_FALSE(trip) << trip->message();
    }
    s.advance();
  }
}

TEST(StabilityGuard, MechanicalEnergyIsMeasuresEnergyBitForBit) {
  System s = test::sheared_bench_packing(10.0);
  s.run(50);
  s.compute_forces();
  const Measurements m = measure(s);
  const MechanicalEnergy e = mechanical_energy(s);
  EXPECT_GT(e.kinetic, 0.0);
  EXPECT_GT(e.strain, 0.0);
  EXPECT_EQ(e.kinetic, m.kinetic_energy);
  EXPECT_EQ(e.strain, m.strain_energy);
}

TEST(StabilityGuard, NanVelocityNamesTheGrain) {
  System s = dense_packing(0.8);
  s.compute_forces();
  const EnergyBaseline baseline = energy_baseline(s);
  const size_t i = s.particles.index_of(1234);
  s.particles.v[i].y() = std::numeric_limits<double>::quiet_NaN();
  // One more force evaluation spreads the NaN into the forces of every neighbour; the velocity
  // is still what is reported, as the source.
  s.compute_forces();
  const auto trip = check_stability(s, GuardLimits{}, baseline);
  ASSERT_TRUE(trip);
  EXPECT_EQ(trip->quantity, "non-finite velocity");
  EXPECT_EQ(trip->where, "grain 1234");
  EXPECT_EQ(trip->step, s.step);
  EXPECT_TRUE(std::isnan(trip->value));
  EXPECT_EQ(trip->message(), "step " + std::to_string(s.step) +
                                 ": grain 1234: non-finite velocity = nan (limit: finite)");
}

TEST(StabilityGuard, InfiniteForceNamesTheGrain) {
  System s = dense_packing(0.8);
  s.compute_forces();
  const EnergyBaseline baseline = energy_baseline(s);
  const size_t i = s.particles.index_of(77);
  s.particles.torque[i].z() = -std::numeric_limits<double>::infinity();
  const auto trip = check_stability(s, GuardLimits{}, baseline);
  ASSERT_TRUE(trip);
  EXPECT_EQ(trip->quantity, "non-finite torque");
  EXPECT_EQ(trip->where, "grain 77");
  EXPECT_EQ(trip->value, -std::numeric_limits<double>::infinity());
}

TEST(StabilityGuard, OverlapAboveTheLimitNamesBothIds) {
  // Two grains of radii 0.1 and 0.2 mm, pressed together by 60 % of the smaller radius.
  System s = test::open_scene(Material{});
  const double r1 = 1e-4, r2 = 2e-4, overlap = 0.6 * r1;
  s.particles.add(42, Kind::grain, r2, s.material.density, Vec3(5e-3, 5e-3, 5e-3));
  s.particles.add(7, Kind::grain, r1, s.material.density,
                  Vec3(5e-3 + r1 + r2 - overlap, 5e-3, 5e-3));
  s.numerics.skin = 1e-5;
  s.numerics.dt = 1e-7;
  s.initialize();
  s.compute_forces();
  const EnergyBaseline baseline = energy_baseline(s);
  GuardLimits limits;
  limits.max_overlap_fraction = 0.5;
  const auto trip = check_stability(s, limits, baseline);
  ASSERT_TRUE(trip);
  EXPECT_EQ(trip->quantity, "overlap / smaller radius");
  EXPECT_EQ(trip->where, "contact 7-42");  // the smaller id first, as the pair is stored
  EXPECT_NEAR(trip->value, 0.6, 1e-9);
  EXPECT_EQ(trip->limit, 0.5);
  EXPECT_NE(trip->message().find("grain 7 and grain 42"), std::string::npos) << trip->message();
  // Below the limit the same contact passes.
  limits.max_overlap_fraction = 0.7;
  EXPECT_FALSE(check_stability(s, limits, baseline));
}

TEST(StabilityGuard, GrainThroughAWallIsCaught) {
  System s = wall_scene();
  s.compute_forces();
  const EnergyBaseline baseline = energy_baseline(s);
  ASSERT_FALSE(check_stability(s, GuardLimits{}, baseline));

  System below = s;
  const size_t i = below.particles.index_of(4);
  below.particles.x[i].z() = below.walls.bottom().z - 1e-6;
  auto trip = check_stability(below, GuardLimits{}, baseline);
  ASSERT_TRUE(trip);
  EXPECT_EQ(trip->where, "grain 4");
  EXPECT_NE(trip->quantity.find("below the bottom wall"), std::string::npos) << trip->quantity;
  EXPECT_EQ(trip->limit, below.walls.bottom().z);

  System above = s;
  const size_t j = above.particles.index_of(13);
  above.particles.x[j].z() = above.walls.top().z + 1e-6;
  trip = check_stability(above, GuardLimits{}, baseline);
  ASSERT_TRUE(trip);
  EXPECT_EQ(trip->where, "grain 13");
  EXPECT_NE(trip->quantity.find("above the top wall"), std::string::npos) << trip->quantity;
}

TEST(StabilityGuard, GrainFarOutsideThePeriodicCellIsCaught) {
  System s = dense_packing(0.8);
  s.compute_forces();
  const EnergyBaseline baseline = energy_baseline(s);
  const size_t i = s.particles.index_of(99);
  s.particles.x[i].x() = 5.0 * s.cell.lengths.x();
  const auto trip = check_stability(s, GuardLimits{}, baseline);
  ASSERT_TRUE(trip);
  EXPECT_EQ(trip->where, "grain 99");
  EXPECT_NE(trip->quantity.find("position x far outside the cell"), std::string::npos);
}

TEST(StabilityGuard, EnergyBalanceCountsWorkAndDissipation) {
  System s = dense_packing(0.8);
  s.compute_forces();
  const EnergyBaseline baseline = energy_baseline(s);
  const double e0 = baseline.kinetic_plus_strain;
  ASSERT_GT(e0, 0.0);
  // Energy booked as dissipated but still present means it was created.
  s.energy.damping += 2.0 * e0;
  auto trip = check_stability(s, GuardLimits{}, baseline);
  ASSERT_TRUE(trip);
  EXPECT_EQ(trip->where, "energy balance");
  EXPECT_EQ(trip->quantity, "energy created / energy scale");
  EXPECT_GT(trip->value, 0.5);
  // Boundary work that pays for it makes the balance close again.
  s.energy.boundary_work += 2.0 * e0;
  EXPECT_FALSE(check_stability(s, GuardLimits{}, baseline));
}

TEST(StabilityGuard, ThreeTimesTheCriticalStepTripsBeforeAnythingIsNonFinite) {
  System s = dense_packing(3.0);
  s.compute_forces();
  const EnergyBaseline baseline = energy_baseline(s);
  std::optional<GuardTrip> trip;
  uint64_t steps = 0;
  for (; steps < 20000 && !trip; ++steps) {
    if (steps > 0) s.compute_forces();
    trip = check_stability(s, GuardLimits{}, baseline);
    if (!trip) s.advance();
  }
  ASSERT_TRUE(trip) << "no trip in " << steps << " steps at 3x the critical time step";
  EXPECT_TRUE(trip->where == "energy balance" || trip->quantity == "overlap / smaller radius")
      << trip->message();
  for (size_t i = 0; i < s.particles.size(); ++i) {
    ASSERT_TRUE(s.particles.x[i].allFinite()) << i;
    ASSERT_TRUE(s.particles.v[i].allFinite()) << i;
    ASSERT_TRUE(s.particles.force[i].allFinite()) << i;
  }
  std::printf("[ info ] dt = 3 x critical: %s\n", trip->message().c_str());
}

}  // namespace
}  // namespace dem
