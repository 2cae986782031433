// When the neighbour list is rebuilt: the bound on the two largest non-affine displacements
// (checked in System::advance) against its theory, and its safety: no touching pair is ever
// missing.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <tuple>

#include "../pipeline/scenes.hpp"
#include "scene_helpers.hpp"

namespace dem {
namespace {

using Key = std::tuple<uint64_t, uint64_t, int, int, int>;

std::set<Key> contact_keys(const System& s) {
  std::set<Key> keys;
  for (const StoredContact& c : s.stored_contacts())
    keys.emplace(c.key.id1, c.key.id2, c.key.image.x(), c.key.image.y(), c.key.image.z());
  return keys;
}

// Steps the scene and, every `every` steps, compares its contacts with those of a copy whose
// list was rebuilt from scratch at that very step: a pair the list missed would show there.
void expect_no_missed_contact(System s, int steps, int every) {
  const uint64_t rebuilds_before = s.rebuild_count;
  size_t checked = 0;
  for (int k = 0; k < steps; ++k) {
    s.compute_forces();
    if (k % every == 0) {
      System fresh = s;
      fresh.rebuild();
      fresh.compute_forces();
      const std::set<Key> listed = contact_keys(s), found = contact_keys(fresh);
      ASSERT_EQ(listed, found) << "at step " << s.step;
      checked += found.size();
    }
    s.advance();
  }
  EXPECT_GT(s.rebuild_count, rebuilds_before + 1) << "too few rebuilds to test: raise steps";
  EXPECT_GT(checked, 0u);
}

TEST(RebuildCriterion, NoContactMissedInAShearedPacking) {
  // Lees-Edwards shear at 200 1/s with a skin of 0.01 diameters: rebuilds within 300 steps.
  expect_no_missed_contact(test::sheared_bench_packing(200.0, 7.5e-8, 2e-6), 300, 15);
}

TEST(RebuildCriterion, NoContactMissedInAnyBoundary) {
  using pipeline::test::Boundary;
  for (Boundary b : {Boundary::periodic, Boundary::lees_edwards, Boundary::walls}) {
    SCOPED_TRACE(static_cast<int>(b));
    System s = pipeline::test::make_scene(b);
    s.numerics.skin *= 0.2;  // rebuilds every few hundred steps
    s.rebuild();
    expect_no_missed_contact(s, 3000, 25);
  }
}

// Three grains far apart in a periodic box, at rest but for one moving at v.
System lone_mover(double v, double skin, double dt) {
  System s;
  s.cell.lengths = Vec3::Constant(4e-3);
  const double r = 1e-4;
  s.particles.add(0, Kind::grain, r, 2656, Vec3(1e-3, 1e-3, 1e-3), Vec3(v, 0.0, 0.0));
  s.particles.add(1, Kind::grain, r, 2656, Vec3(3e-3, 3e-3, 1e-3));
  s.particles.add(2, Kind::grain, r, 2656, Vec3(1e-3, 3e-3, 3e-3));
  s.numerics.skin = skin;
  s.numerics.dt = dt;
  s.initialize();
  return s;
}

uint64_t first_rebuild_step(System& s, uint64_t max_steps) {
  const uint64_t before = s.rebuild_count;
  for (uint64_t k = 0; k < max_steps; ++k) {
    s.compute_forces();
    s.advance();
    if (s.rebuild_count > before) return s.step;
  }
  return 0;
}

TEST(RebuildCriterion, OneMovingGrainUsesTheWholeSkin) {
  // Only the mover is displaced, so a pair can close by its displacement alone: the list lasts
  // until v t exceeds the skin, twice as long as a bound of twice the largest displacement.
  const double v = 0.1, skin = 1e-5, dt = 1e-7;  // m/s, m, s
  System s = lone_mover(v, skin, dt);
  const double expected = skin / (v * dt);  // 1000 steps
  const double step = static_cast<double>(first_rebuild_step(s, 3000));
  EXPECT_NEAR(step, expected, 1.0);
}

TEST(RebuildCriterion, AffineShearRebuildsOnlyByTheDeformationTerm) {
  // Grains that move exactly with the Lees-Edwards shear have no non-affine displacement: the
  // list lasts until the shear strain gamma grows to skin / (2 r_max + skin).
  System s;
  s.cell.lengths = Vec3::Constant(4e-3);
  s.cell.lees_edwards = true;
  const double r = 1e-4, skin = 2e-5, dt = 1e-7, rate = 1000.0;  // m, m, s, 1/s
  s.particles.add(0, Kind::grain, r, 2656, Vec3(1e-3, 1e-3, 0.4e-3));
  s.particles.add(1, Kind::grain, r, 2656, Vec3(3e-3, 3e-3, 3.6e-3));
  s.particles.add(2, Kind::grain, r, 2656, Vec3(1e-3, 3e-3, 2e-3));
  s.numerics.skin = skin;
  s.numerics.dt = dt;
  s.cell.shear_rate = rate;
  s.initialize();
  s.add_affine_velocity(Vec3::Zero(), rate);
  const double expected = skin / (2.0 * r + skin) / (rate * dt);  // about 909 steps
  const double step = static_cast<double>(first_rebuild_step(s, 3000));
  EXPECT_NEAR(step, expected, 1.0);
}

}  // namespace
}  // namespace dem
