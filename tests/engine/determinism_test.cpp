// Same inputs give the same bits whatever the thread count (no atomics, fixed reduction order).
#include <gtest/gtest.h>

#include <cstring>

#include "scene_helpers.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace dem {
namespace {

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

// hold_fraction: System::numerics.sliding_dashpot_fraction (0: the step is never cut).
System sheared_run(int threads, int steps, const std::vector<double>& speeds = {},
                   System::PairSweep sweep = System::PairSweep::by_live_share,
                   double hold_fraction = 0.0) {
#ifdef _OPENMP
  omp_set_num_threads(threads);
#else
  (void)threads;
#endif
  // Fast shear and a thin skin (0.015 of a diameter), so that the run includes neighbour
  // rebuilds.
  System s = test::sheared_bench_packing(200.0, 7.5e-8, 3e-6);
  s.fixed_thread_speeds = speeds;
  s.pair_sweep = sweep;
  s.numerics.sliding_dashpot_fraction = hold_fraction;
  s.run(steps);
  return s;
}

void expect_same_state(const System& one, const System& two) {
  EXPECT_TRUE(same_bits(one.particles.x, two.particles.x));
  EXPECT_TRUE(same_bits(one.particles.v, two.particles.v));
  EXPECT_TRUE(same_bits(one.particles.w, two.particles.w));
  EXPECT_TRUE(same_bits(one.particles.force, two.particles.force));
  EXPECT_TRUE(same_bits(one.pairs.p1, two.pairs.p1));
  EXPECT_TRUE(same_bits(one.pairs.p2, two.pairs.p2));
  EXPECT_EQ(std::memcmp(&one.energy, &two.energy, sizeof(EnergyLedger)), 0);
  const auto a = one.stored_contacts(), b = two.stored_contacts();
  ASSERT_EQ(a.size(), b.size());
  for (size_t c = 0; c < a.size(); ++c) {
    ASSERT_TRUE(a[c].key == b[c].key);
    ASSERT_EQ(std::memcmp(a[c].history.shear_force.data(), b[c].history.shear_force.data(),
                          3 * sizeof(double)),
              0);
    ASSERT_EQ(std::memcmp(a[c].history.rolling_moment.data(), b[c].history.rolling_moment.data(),
                          3 * sizeof(double)),
              0);
  }
}

TEST(Determinism, OneAndTwoThreadsGiveIdenticalBits) {
  const System one = sheared_run(1, 400);
  const System two = sheared_run(2, 400);
#ifdef _OPENMP
  omp_set_num_threads(omp_get_num_procs());
#endif
  EXPECT_GT(one.rebuild_count, 1u);
  expect_same_state(one, two);
}

// The rebuilds that cut the step to the sliding dashpots' bound (here held to 0.3 of it, so
// that they cut on this packing) cut it the same way on any team.
TEST(Determinism, StepCutsAtRebuildsGiveIdenticalBits) {
  const System one = sheared_run(1, 400, {}, System::PairSweep::by_live_share, 0.3);
  const System two = sheared_run(2, 400, {}, System::PairSweep::by_live_share, 0.3);
#ifdef _OPENMP
  omp_set_num_threads(omp_get_num_procs());
#endif
  EXPECT_GT(one.numerics.step_cuts, 0u);
  EXPECT_LT(one.numerics.dt, 7.5e-8);
  EXPECT_EQ(one.numerics.step_cuts, two.numerics.step_cuts);
  EXPECT_EQ(std::memcmp(&one.numerics.dt, &two.numerics.dt, sizeof(double)), 0);
  expect_same_state(one, two);
}

// The threads' shares follow their measured speeds: uneven shares, down to a thread with
// crossing pairs only, give the same bits as one thread.
TEST(Determinism, UnevenThreadSharesGiveIdenticalBits) {
  const System one = sheared_run(1, 200);
  for (const std::vector<double>& speeds :
       {std::vector<double>{1.0, 0.6}, {0.6, 1.0}, {1.0, 0.05}, {0.05, 1.0}}) {
    SCOPED_TRACE(::testing::Message() << "speeds " << speeds[0] << ", " << speeds[1]);
    expect_same_state(one, sheared_run(2, 200, speeds));
  }
#ifdef _OPENMP
  omp_set_num_threads(omp_get_num_procs());
#endif
}

// The pairs gone through in batches of the live ones (as a liquefied specimen's are) give the
// same bits as batches of consecutive pairs: contacts made and released, rebuilds, 1 and 2
// threads.
TEST(Determinism, SparseAndDenseSweepsOfThePairsGiveIdenticalBits) {
  const System dense = sheared_run(1, 400, {}, System::PairSweep::dense);
  EXPECT_GT(dense.rebuild_count, 1u);
  for (int threads : {1, 2}) {
    SCOPED_TRACE(::testing::Message() << threads << " threads");
    expect_same_state(dense, sheared_run(threads, 400, {}, System::PairSweep::sparse));
    expect_same_state(dense, sheared_run(threads, 400, {}, System::PairSweep::by_live_share));
  }
#ifdef _OPENMP
  omp_set_num_threads(omp_get_num_procs());
#endif
}

// A stage that shares the cores changes its team between two steps (numerics.share_cores).
TEST(Determinism, ATeamThatChangesBetweenStepsGivesIdenticalBits) {
  const System one = sheared_run(1, 400);
  System changing = test::sheared_bench_packing(200.0, 7.5e-8, 3e-6);
  for (int step = 0; step < 400; ++step) {
#ifdef _OPENMP
    omp_set_num_threads(step / 7 % 2 ? 1 : 2);
#endif
    changing.run(1);
  }
#ifdef _OPENMP
  omp_set_num_threads(omp_get_num_procs());
#endif
  EXPECT_GT(one.rebuild_count, 1u);
  expect_same_state(one, changing);
}

}  // namespace
}  // namespace dem
