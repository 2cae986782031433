// Sharing a step's pairs among threads by their measured speeds.
#include "dem/thread_balance.hpp"

#include <gtest/gtest.h>

#include <numeric>

namespace dem {
namespace {

// Eight blocks of 1000 inner pairs and 100 crossing pairs each; 800 crossing pairs in chunks
// of 100, chunk c following block c.
StepWork even_blocks() {
  StepWork w;
  w.inner.assign(8, 1000.0);
  w.group.assign(8, 100.0);
  w.chunk.assign(8, 100.0);
  for (uint32_t b = 0; b <= 8; ++b) w.first_chunk_from.push_back(b);
  return w;
}

std::vector<uint32_t> particle_bounds() {
  std::vector<uint32_t> p;
  for (uint32_t b = 0; b <= 8; ++b) p.push_back(500 * b);
  return p;
}

TEST(ThreadBalance, EvenSpeedsSplitTheBlocksInHalves) {
  const StepWork w = even_blocks();
  EXPECT_EQ(split_blocks(w, {1.0, 1.0}), (std::vector<uint32_t>{0, 4, 8}));
  EXPECT_EQ(split_blocks(w, {1.0, 1.0, 1.0, 1.0}), (std::vector<uint32_t>{0, 2, 4, 6, 8}));
  const auto shares = share_out(w, {0, 4, 8}, particle_bounds(), {1.0, 1.0}, false);
  EXPECT_EQ(shares[0].particle_end, 2000u);
  EXPECT_EQ(shares[1].particle_begin, 2000u);
  EXPECT_EQ(shares[0].chunk_end, 4u);  // the chunks follow their blocks
  EXPECT_EQ(shares[1].chunk_begin, 4u);
  EXPECT_DOUBLE_EQ(pairs_of(w, shares[0]), 4400.0);
}

TEST(ThreadBalance, ASlowerThreadGetsFewerPairs) {
  const StepWork w = even_blocks();
  const std::vector<double> speed = {1.0, 0.7};
  // Block middles at (b + 1/2) / 8 against the bound 1 / 1.7 = 0.588: blocks 0-4 to thread 0.
  const std::vector<uint32_t> blocks = split_blocks(w, speed);
  EXPECT_EQ(blocks, (std::vector<uint32_t>{0, 5, 8}));
  // Following the blocks, thread 0 has 5500 of the 8800 pairs and takes 5500 against thread
  // 1's 3300 / 0.7 = 4714.
  const auto natural = share_out(w, blocks, particle_bounds(), speed, false);
  EXPECT_DOUBLE_EQ(expected_makespan(w, natural, speed), 5500.0);
  // Its share is 8800 / 1.7 = 5176.5: its 5000 inner pairs and 2 chunks come closest.
  const auto shares = share_out(w, blocks, particle_bounds(), speed, true);
  EXPECT_DOUBLE_EQ(pairs_of(w, shares[0]), 5200.0);
  EXPECT_EQ(shares[0].chunk_end, 2u);
  EXPECT_EQ(shares[1].chunk_begin, 2u);
  EXPECT_EQ(shares[1].chunk_end, 8u);
  EXPECT_EQ(shares[1].particle_begin, 2500u);  // the particles stay with their blocks
  // Within half a chunk of the even time.
  EXPECT_NEAR(expected_makespan(w, shares, speed), 8800.0 / 1.7, 0.5 * 100.0);
}

TEST(ThreadBalance, AVerySlowThreadMayKeepOnlyChunks) {
  const StepWork w = even_blocks();
  const std::vector<double> speed = {1.0, 0.05};
  const std::vector<uint32_t> blocks = split_blocks(w, speed);
  EXPECT_EQ(blocks, (std::vector<uint32_t>{0, 8, 8}));
  const auto shares = share_out(w, blocks, particle_bounds(), speed, true);
  EXPECT_EQ(shares[1].particle_begin, shares[1].particle_end);
  EXPECT_EQ(shares[1].chunk_begin + 4, shares[1].chunk_end);  // 400 pairs: 4.5 % of 8800
  EXPECT_EQ(shares[0].particle_end, 4000u);
}

TEST(ThreadBalance, SpeedsComeFromTheTimedWork) {
  ThreadSpeeds speeds;
  speeds.reset(2);
  EXPECT_FALSE(speeds.measured());
  bool changed = false;
  for (int step = 0; step < 32; ++step) {
    EXPECT_FALSE(changed);
    speeds.record(0, 1000.0, 1e-3);
    speeds.record(1, 1000.0, 4e-3);
    changed = speeds.end_step();
  }
  ASSERT_TRUE(changed);
  EXPECT_TRUE(speeds.measured());
  EXPECT_DOUBLE_EQ(speeds.speeds()[0], 1.0);
  EXPECT_DOUBLE_EQ(speeds.speeds()[1], 0.25);
  // The next window at even speeds: a quarter the last window, the rest the history.
  for (int step = 0; step < 32; ++step) {
    speeds.record(0, 1000.0, 1e-3);
    speeds.record(1, 1000.0, 1e-3);
    changed = speeds.end_step();
  }
  ASSERT_TRUE(changed);
  EXPECT_DOUBLE_EQ(speeds.speeds()[1], 0.75 * 0.25 + 0.25 * 1.0);
  // A thread stalled in a few steps of a window (its CPU lent to another process) keeps its
  // speed: the median step counts.
  for (int step = 0; step < 32; ++step) {
    speeds.record(0, 1000.0, 1e-3);
    speeds.record(1, 1000.0, step % 4 == 0 ? 5e-3 : 1e-3);
    speeds.end_step();
  }
  EXPECT_DOUBLE_EQ(speeds.speeds()[1], 0.75 * 0.4375 + 0.25 * 1.0);
  // A thread that did nothing keeps its speed.
  for (int step = 0; step < 32; ++step) speeds.record(0, 1000.0, 1e-3), speeds.end_step();
  EXPECT_DOUBLE_EQ(speeds.speeds()[1], 0.578125);
}

}  // namespace
}  // namespace dem
