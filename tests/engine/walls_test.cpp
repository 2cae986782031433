// Rigid pebble walls: wall stress against the Love-Weber stress, and the kinematics of walls
// that follow the lateral strain of the periodic cell.
#include <gtest/gtest.h>

#include "dem/measure.hpp"
#include "scene_helpers.hpp"

namespace dem {
namespace {

// A grain squeezed between one pebble of the bottom wall and one of the top wall, in a
// periodic x-y cell with z bounded by the walls.
System squeezed_grain(double overlap) {
  System s = test::grain_between_pebbles(Material{}, overlap);
  s.numerics.dt = 1e-8;
  s.numerics.skin = 1e-6;
  s.initialize();
  return s;
}

TEST(Walls, WallStressEqualsLoveStressForAGrainInEquilibrium) {
  const double overlap = 3e-7;
  System s = squeezed_grain(overlap);
  s.compute_forces();
  const Measurements meas = measure(s);
  const double area = s.cell.lengths.x() * s.cell.lengths.y();
  const double expected = s.material.kn * overlap / area;
  EXPECT_NEAR(meas.wall_sigma_zz, expected, 1e-12 * expected);
  // The Love volume ends at the pebbles' surfaces, the lever arms at the middle of the
  // overlaps: the two differ by about delta/(2R) = 1.5e-3 here, as in any packing at this stress.
  const double rg = 1e-4;
  EXPECT_NEAR(meas.stress(2, 2), expected * (rg - overlap / 2) / (rg - overlap), 1e-9 * expected);
  EXPECT_EQ(meas.wall_contacts, 2u);
  EXPECT_NEAR(s.particles.force[s.particles.index_of(2)].norm(), 0.0,
              1e-12 * s.material.kn * overlap);
}

TEST(Walls, ShearingWallsDragTheGrainAndReportTau) {
  System s = squeezed_grain(3e-7);
  s.walls.top().velocity = Vec3(1e-3, 0, 0);  // top moves +x: positive gamma
  for (int step = 0; step < 200; ++step) s.run(1);
  s.compute_forces();
  const Measurements meas = measure(s);
  EXPECT_GT(meas.wall_tau, 0.0);  // the material resists positive shear
  EXPECT_NEAR(s.walls.top().displacement.x(), 200 * 1e-8 * 1e-3, 1e-18);
  // Pebbles move with their wall.
  EXPECT_NEAR(s.particles.x[s.particles.index_of(1)].x() - 3e-4, s.walls.top().displacement.x(),
              1e-15);
}

TEST(Walls, PebblesFollowLateralStrainOfTheCell) {
  System s = squeezed_grain(0.0);
  s.cell.strain_rate = Vec3(-2.0, 1.0, 0.0);
  const Vec3 ratio0 = s.particles.x[s.particles.index_of(0)].cwiseQuotient(s.cell.lengths);
  s.run(1000);
  const size_t pebble = s.particles.index_of(0);
  const Vec3 ratio = s.particles.x[pebble].cwiseQuotient(s.cell.lengths);
  EXPECT_NEAR(ratio.x(), ratio0.x(), 1e-12);
  EXPECT_NEAR(ratio.y(), ratio0.y(), 1e-12);
  EXPECT_DOUBLE_EQ(s.particles.x[pebble].z(), s.walls.bottom().z);
}

}  // namespace
}  // namespace dem
