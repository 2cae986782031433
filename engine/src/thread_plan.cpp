// How a step's blocks and chunks of crossing pairs are shared among the threads.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "dem/system.hpp"
#include "system_internal.hpp"

namespace dem {

using namespace system_internal;

StepWork System::step_work() const {
  const PairList& pl = pairs;
  const uint32_t blocks = static_cast<uint32_t>(pl.blocks());
  const uint32_t m = static_cast<uint32_t>(pl.size());
  const uint32_t first = static_cast<uint32_t>(pl.crossing_begin());
  const uint32_t chunks = (m - first + crossing_chunk - 1) / crossing_chunk;
  StepWork work;
  work.inner.resize(blocks);
  work.group.resize(blocks);
  for (uint32_t b = 0; b < blocks; ++b) {
    work.inner[b] = pl.pair_begin[b + 1] - pl.pair_begin[b];
    work.group[b] = pl.crossing_group_begin[b + 1] - pl.crossing_group_begin[b];
  }
  work.chunk.resize(chunks);
  for (uint32_t c = 0; c < chunks; ++c)
    work.chunk[c] = std::min(m, first + (c + 1) * crossing_chunk) - (first + c * crossing_chunk);
  // A chunk across two blocks' groups goes with the block of its middle pair, so with the
  // thread that has more of its pairs (by its first pair, one thread got 23 % more crossing
  // pairs than the other on N20000).
  work.first_chunk_from.resize(blocks + 1);
  for (uint32_t b = 0; b <= blocks; ++b) {
    if (b == blocks) {
      work.first_chunk_from[b] = chunks;
      continue;
    }
    const uint32_t pair = pl.crossing_group_begin[b] - first;  // from the first crossing
    // The smallest c with c * chunk + chunk / 2 >= pair.
    work.first_chunk_from[b] =
        pair <= crossing_chunk / 2
            ? 0
            : std::min(chunks, (pair - crossing_chunk / 2 + crossing_chunk - 1) / crossing_chunk);
  }
  return work;
}

void System::plan_thread_shares(int threads) {
  if (thread_speeds.threads() != threads) {
    thread_speeds.reset(threads);
    thread_plan.clear();
  }
  const bool fixed = fixed_thread_speeds.size() == static_cast<size_t>(threads);
  const bool same_team = thread_plan.size() == static_cast<size_t>(threads);
  if (same_team && planned_list_version == list_version && !speeds_changed && !fixed) return;
  speeds_changed = false;
  const bool same_list = same_team && planned_list_version == list_version;
  planned_list_version = list_version;
  const PairList& pl = pairs;
  if (pl.blocks() == 0) {  // no list yet
    thread_plan.clear();
    for (int t = 0; t < threads; ++t) thread_plan.push_back(share_of(t, threads));
    thread_plan_pairs.assign(static_cast<size_t>(threads), 0.0);
    return;
  }
  const StepWork work = step_work();
  const std::vector<double> even(static_cast<size_t>(threads), 1.0);
  const std::vector<double>& measured = thread_speeds.speeds();
  // Until the threads are measured, and while their speeds are within 10 % of each other, the
  // chunks follow the blocks: a chunk moved to the other thread costs that thread more than it
  // cost its own, since its pairs' history and far ends move to the other core's cache (on even
  // cores, chunks moved by the threads' arrival at the barrier ran N20000 on two threads at
  // 14.9 ns per contact-step against 14.2; docs/performance.md).
  const bool uneven =
      thread_speeds.measured() && *std::min_element(measured.begin(), measured.end()) < 0.9;
  const std::vector<double>& speed = fixed ? fixed_thread_speeds : uneven ? measured : even;
  const bool tune = fixed || uneven;
  std::vector<ThreadShare> plan =
      share_out(work, split_blocks(work, speed), pl.particle_begin, speed, tune);
  if (same_team && !fixed) {
    // A block that moves takes its pairs' and particles' data into the other core's cache:
    // the blocks stay where they are unless the move is worth it.
    std::vector<uint32_t> kept_blocks(static_cast<size_t>(threads) + 1);
    for (int t = 0; t < threads; ++t)
      kept_blocks[static_cast<size_t>(t)] = thread_plan[static_cast<size_t>(t)].block_begin;
    kept_blocks.back() = static_cast<uint32_t>(pl.blocks());
    std::vector<ThreadShare> kept = share_out(work, kept_blocks, pl.particle_begin, speed, tune);
    // Nor do chunks move for less than 1 %.
    if (same_list &&
        expected_makespan(work, kept, speed) > 0.99 * expected_makespan(work, thread_plan, speed))
      kept = thread_plan;
    if (expected_makespan(work, plan, speed) > 0.97 * expected_makespan(work, kept, speed))
      plan.swap(kept);
  }
  thread_plan.swap(plan);
  thread_plan_pairs.resize(static_cast<size_t>(threads));
  for (int t = 0; t < threads; ++t)
    thread_plan_pairs[static_cast<size_t>(t)] = pairs_of(work, thread_plan[static_cast<size_t>(t)]);
}

ThreadShare System::share_of(int thread, int threads) const {
  if (thread_plan.size() == static_cast<size_t>(threads) && planned_list_version == list_version)
    return thread_plan[static_cast<size_t>(thread)];
  const PairList& pl = pairs;
  if (pl.blocks() == 0) {  // no list yet: an even split of the particles
    const uint64_t n = particles.size();
    ThreadShare share;
    share.particle_begin = static_cast<uint32_t>(n * thread / threads);
    share.particle_end = static_cast<uint32_t>(n * (thread + 1) / threads);
    return share;
  }
  const StepWork work = step_work();
  const std::vector<double> even(static_cast<size_t>(threads), 1.0);
  return share_out(work, split_blocks(work, even), pl.particle_begin, even,
                   false)[static_cast<size_t>(thread)];
}

bool System::run_parallel() const {
  return particles.size() > parallel_threshold && pairs.blocks() > 1;
}

}  // namespace dem
