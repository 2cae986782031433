// The linked-cell search against the all-pairs search, with periodic and Lees-Edwards images.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <tuple>

#include "dem/neighbor_search.hpp"
#include "scene_helpers.hpp"

namespace dem {
namespace {

using PairTuple = std::tuple<uint32_t, uint32_t, int, int, int>;

std::vector<PairTuple> sorted(const std::vector<PairCandidate>& in) {
  std::vector<PairTuple> out;
  for (const auto& p : in) out.emplace_back(p.a, p.b, p.image.x(), p.image.y(), p.image.z());
  std::sort(out.begin(), out.end());
  return out;
}

void expect_same_pairs(const System& s, double skin) {
  std::vector<PairCandidate> fast, brute;
  find_pairs(s.particles.x, s.particles.radius, s.particles.kind, s.cell, skin, fast);
  find_pairs_brute_force(s.particles.x, s.particles.radius, s.particles.kind, s.cell, skin, brute);
  const auto a = sorted(fast), b = sorted(brute);
  EXPECT_EQ(a.size(), fast.size()) << "duplicates in the fast list";
  EXPECT_GT(b.size(), 0u);
  EXPECT_EQ(a, b);
}

// Random positions (overlaps allowed: the search is purely geometric).
System random_positions(size_t n, Vec3 box, uint64_t seed) {
  System s;
  s.cell.lengths = box;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double radii[3] = {7e-5, 9e-5, 1.15e-4};
  for (size_t i = 0; i < n; ++i)
    s.particles.add(i, Kind::grain, radii[i % 3], 2656,
                    Vec3(u(rng) * box.x(), u(rng) * box.y(), u(rng) * box.z()));
  return s;
}

TEST(NeighborSearch, MatchesBruteForcePeriodic) {
  System s = random_positions(1500, Vec3(1.5e-3, 1.2e-3, 2.0e-3), 1);
  expect_same_pairs(s, 2e-5);
}

TEST(NeighborSearch, MatchesBruteForceLeesEdwardsAtSeveralOffsets) {
  for (double offset_fraction : {0.0, 0.37, -0.81, 3.2}) {
    System s = random_positions(700, Vec3(1.2e-3, 1.1e-3, 1.25e-3), 2);
    s.cell.lees_edwards = true;
    s.cell.shear_offset = offset_fraction * s.cell.lengths.x();
    SCOPED_TRACE(offset_fraction);
    expect_same_pairs(s, 3e-5);
  }
}

TEST(NeighborSearch, BoxOnlyThreeDiametersWideFindsMultipleImages) {
  // 0.7 mm box, largest grain 0.23 mm: two bins or fewer per axis, many images.
  System s = random_positions(40, Vec3::Constant(7e-4), 3);
  s.cell.lees_edwards = true;
  s.cell.shear_offset = 0.4 * 7e-4;
  expect_same_pairs(s, 2e-5);
}

TEST(NeighborSearch, SamePairThroughTwoImagesInANarrowBox) {
  // Box just wider than the cut-off: two small grains touch each other directly and through
  // the periodic boundary; both contacts must be listed, each once.
  System s;
  s.cell.lengths = Vec3(2.5e-4, 2.5e-4, 2.5e-4);
  s.particles.add(0, Kind::grain, 7e-5, 2656, Vec3(0.5e-4, 1e-4, 1e-4));
  s.particles.add(1, Kind::grain, 7e-5, 2656, Vec3(1.75e-4, 1e-4, 1e-4));
  s.particles.add(2, Kind::grain, 1.15e-4, 2656, Vec3(1.2e-4, 2.3e-4, 2.2e-4));
  std::vector<PairCandidate> fast;
  find_pairs(s.particles.x, s.particles.radius, s.particles.kind, s.cell, 1e-6, fast);
  int pair01 = 0;
  for (const auto& p : fast) pair01 += (p.a == 0 && p.b == 1);
  EXPECT_EQ(pair01, 2);
  expect_same_pairs(s, 1e-6);
}

TEST(NeighborSearch, WallsAxisNotPeriodicAndPebblePairsSkipped) {
  System s = random_positions(800, Vec3(1.2e-3, 1.2e-3, 1.6e-3), 4);
  s.cell.periodic = {true, true, false};
  for (size_t i = 0; i < 100; ++i) s.particles.kind[i] = Kind::wall;
  expect_same_pairs(s, 2e-5);
  std::vector<PairCandidate> fast;
  find_pairs(s.particles.x, s.particles.radius, s.particles.kind, s.cell, 2e-5, fast);
  for (const auto& p : fast) EXPECT_FALSE(p.a < 100 && p.b < 100);
}

TEST(NeighborSearch, RejectsABoxShorterThanTheCutoff) {
  System s = random_positions(5, Vec3::Constant(2e-4), 5);
  std::vector<PairCandidate> out;
  EXPECT_THROW(find_pairs(s.particles.x, s.particles.radius, s.particles.kind, s.cell, 1e-5, out),
               std::invalid_argument);
}

TEST(NeighborSearch, HistorySurvivesRebuildsAndWrapping) {
  // Shear a periodic packing under Lees-Edwards for many rebuilds: the contact set and its
  // history after rebuilding must be the set before (nothing lost, nothing re-keyed wrongly).
  System s = test::sheared_bench_packing(600.0, 7.5e-8);
  size_t checked = 0;
  for (int step = 0; step < 1200; ++step) {
    s.compute_forces();
    s.advance();  // may rebuild at its end
    if (s.step % 300 == 0) {
      const auto before = s.stored_contacts();
      s.rebuild();
      const auto after = s.stored_contacts();
      ASSERT_EQ(before.size(), after.size());
      for (size_t c = 0; c < before.size(); ++c) {
        ASSERT_TRUE(before[c].key == after[c].key);
        ASSERT_EQ(before[c].history.shear_force, after[c].history.shear_force);
      }
      checked += after.size();
    }
  }
  EXPECT_GT(s.rebuild_count, 5u);
  EXPECT_GT(checked, 10000u);
}

}  // namespace
}  // namespace dem
