#pragma once
// How a step's pairs are shared out among threads, and how the shares follow the threads'
// measured speeds: on a host where one core runs slower for seconds (another guest on it), the
// other thread takes on more of the pairs. Every result and the order of every sum are fixed
// by the pair list alone, so the shares move time between threads, never a bit.
#include <cstdint>
#include <vector>

namespace dem {

// What one thread owns in a step: a run of blocks (their inner pairs and their particles, which
// it also sums and integrates) and a run of the chunks of crossing pairs.
struct ThreadShare {
  uint32_t block_begin = 0, block_end = 0;
  uint32_t particle_begin = 0, particle_end = 0;
  uint32_t chunk_begin = 0, chunk_end = 0;
};

// A step's work in pairs, item by item.
struct StepWork {
  std::vector<double> inner;  // per block: its inner pairs
  std::vector<double> group;  // per block: the crossing pairs whose particle 1 it holds
  std::vector<double> chunk;  // per chunk: its crossing pairs
  // Per block boundary b (blocks + 1 entries): the first chunk whose middle pair has its
  // particle 1 in block b or later, so that a thread's chunks hold its own particles' pairs.
  std::vector<uint32_t> first_chunk_from;
};

// The first block of each of the threads (and the block count last): block b goes to the
// thread whose share of all pairs holds the block's middle pair, each thread's share in
// proportion to its speed.
std::vector<uint32_t> split_blocks(const StepWork& work, const std::vector<double>& speed);

// Each thread's blocks from `block_begin`, their particles from `particle_begin` (per block
// boundary). Without `tune` the chunks follow the blocks; with it the chunk boundaries move
// from there so that each thread's pairs come closest to its speed's share of all pairs.
std::vector<ThreadShare> share_out(const StepWork& work, const std::vector<uint32_t>& block_begin,
                                   const std::vector<uint32_t>& particle_begin,
                                   const std::vector<double>& speed, bool tune);

// The pairs a thread evaluates under its share.
double pairs_of(const StepWork& work, const ThreadShare& share);

// The time the slowest thread is expected to take, in pairs per unit speed.
double expected_makespan(const StepWork& work, const std::vector<ThreadShare>& shares,
                         const std::vector<double>& speed);

// Each thread's speed in pairs per second, from what it did before the step's barrier: the
// median over a window of steps, smoothed from window to window. The median, because a vCPU
// that the host takes away for a few milliseconds stalls only some steps, and the other thread
// waits for those whatever its share (measured with a competing process on one CPU: shares by
// the mean ran 8-18 % slower than even ones, by the median 2 %; docs/performance.md); a core
// slower at every step gets fewer pairs.
class ThreadSpeeds {
 public:
  // Threads start even and unmeasured.
  void reset(int threads);
  int threads() const { return static_cast<int>(speed_.size()); }
  // Thread `thread` evaluated `pairs` pairs in `seconds` this step; each thread writes its own
  // slot, once per step.
  void record(int thread, double pairs, double seconds);
  // Once per step, by one thread: every window of steps the records are folded into the
  // speeds. True where they changed.
  bool end_step();
  // Relative speeds, the fastest thread at 1.
  const std::vector<double>& speeds() const { return speed_; }
  bool measured() const { return measured_; }

 private:
  // Steps per window: about 20 ms on N20000, against slow spells of seconds.
  static constexpr int window = 32;
  struct alignas(64) Record {
    double rate[window] = {};  // pairs per second, step by step
    int steps = 0;
  };
  std::vector<Record> records_;
  std::vector<double> speed_;
  std::vector<double> rate_;  // pairs per second, smoothed; 0 until measured
  int steps_ = 0;
  bool measured_ = false;
};

}  // namespace dem
