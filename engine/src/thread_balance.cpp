#include "dem/thread_balance.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace dem {

namespace {

// Cumulative shares of the threads: bound[t] .. bound[t + 1] for thread t, bound[T] = 1.
std::vector<double> cumulative_shares(const std::vector<double>& speed) {
  const double total = std::accumulate(speed.begin(), speed.end(), 0.0);
  std::vector<double> bound(speed.size() + 1, 0.0);
  for (size_t t = 0; t < speed.size(); ++t)
    bound[t + 1] = total > 0.0 ? bound[t] + speed[t] / total
                               : static_cast<double>(t + 1) / static_cast<double>(speed.size());
  bound.back() = 1.0;
  return bound;
}

double sum_of(const std::vector<double>& v, size_t begin, size_t end) {
  return std::accumulate(v.begin() + static_cast<long>(begin), v.begin() + static_cast<long>(end),
                         0.0);
}

}  // namespace

std::vector<uint32_t> split_blocks(const StepWork& work, const std::vector<double>& speed) {
  const size_t threads = speed.size(), blocks = work.inner.size();
  const std::vector<double> bound = cumulative_shares(speed);
  double all = 0.0;
  for (size_t b = 0; b < blocks; ++b) all += work.inner[b] + work.group[b];
  std::vector<uint32_t> begin(threads + 1, static_cast<uint32_t>(blocks));
  begin[0] = 0;
  double before = 0.0;
  size_t owner = 0;  // of the block before: the owners never decrease along the blocks
  for (size_t b = 0; b < blocks; ++b) {
    const double own = work.inner[b] + work.group[b];
    const double middle =
        all > 0.0 ? (before + 0.5 * own) / all : (static_cast<double>(b) + 0.5) / blocks;
    before += own;
    while (owner + 1 < threads && middle >= bound[owner + 1]) {
      ++owner;
      begin[owner] = static_cast<uint32_t>(b);
    }
  }
  // Threads after the last owner get no block.
  for (size_t t = owner + 1; t < threads; ++t) begin[t] = static_cast<uint32_t>(blocks);
  begin[threads] = static_cast<uint32_t>(blocks);
  return begin;
}

std::vector<ThreadShare> share_out(const StepWork& work, const std::vector<uint32_t>& block_begin,
                                   const std::vector<uint32_t>& particle_begin,
                                   const std::vector<double>& speed, bool tune) {
  const size_t threads = speed.size();
  const size_t chunks = work.chunk.size();
  std::vector<ThreadShare> shares(threads);
  for (size_t t = 0; t < threads; ++t) {
    ThreadShare& s = shares[t];
    s.block_begin = block_begin[t];
    s.block_end = block_begin[t + 1];
    s.particle_begin = particle_begin[s.block_begin];
    s.particle_end = particle_begin[s.block_end];
    s.chunk_begin = t == 0 ? 0 : work.first_chunk_from[s.block_begin];
    s.chunk_end =
        t + 1 == threads ? static_cast<uint32_t>(chunks) : work.first_chunk_from[s.block_end];
  }
  if (!tune || threads < 2) return shares;
  const std::vector<double> bound = cumulative_shares(speed);
  const double all = sum_of(work.inner, 0, work.inner.size()) + sum_of(work.chunk, 0, chunks);
  uint32_t from = 0;
  for (size_t t = 0; t + 1 < threads; ++t) {
    ThreadShare& s = shares[t];
    const double want =
        (bound[t + 1] - bound[t]) * all - sum_of(work.inner, s.block_begin, s.block_end);
    // The end chunk that brings the thread's pairs closest to its share; on a tie the chunks
    // stay with the blocks they follow.
    uint32_t best = std::max(from, s.chunk_end);
    double best_error = std::fabs(sum_of(work.chunk, from, best) - want);
    double have = 0.0;
    for (uint32_t end = from; end <= chunks; ++end) {
      const double error = std::fabs(have - want);
      if (error < best_error) best = end, best_error = error;
      if (end < chunks) have += work.chunk[end];
    }
    s.chunk_begin = from;
    s.chunk_end = best;
    from = best;
  }
  shares[threads - 1].chunk_begin = from;
  shares[threads - 1].chunk_end = static_cast<uint32_t>(chunks);
  return shares;
}

double pairs_of(const StepWork& work, const ThreadShare& share) {
  return sum_of(work.inner, share.block_begin, share.block_end) +
         sum_of(work.chunk, share.chunk_begin, share.chunk_end);
}

double expected_makespan(const StepWork& work, const std::vector<ThreadShare>& shares,
                         const std::vector<double>& speed) {
  double longest = 0.0;
  for (size_t t = 0; t < shares.size(); ++t)
    longest = std::max(longest, pairs_of(work, shares[t]) / std::max(speed[t], 1e-9));
  return longest;
}

void ThreadSpeeds::reset(int threads) {
  records_.assign(static_cast<size_t>(threads), Record{});
  speed_.assign(static_cast<size_t>(threads), 1.0);
  rate_.assign(static_cast<size_t>(threads), 0.0);
  steps_ = 0;
  measured_ = false;
}

void ThreadSpeeds::record(int thread, double pairs, double seconds) {
  if (thread < 0 || thread >= threads() || !(pairs > 0.0) || !(seconds > 0.0)) return;
  Record& r = records_[static_cast<size_t>(thread)];
  if (r.steps < window) r.rate[r.steps++] = pairs / seconds;
}

bool ThreadSpeeds::end_step() {
  if (++steps_ < window) return false;
  steps_ = 0;
  bool changed = false;
  for (size_t t = 0; t < speed_.size(); ++t) {
    Record& r = records_[t];
    // A thread without pairs in the window keeps its last speed.
    if (r.steps > 0) {
      double* const end = r.rate + r.steps;
      double* const middle = r.rate + r.steps / 2;
      std::nth_element(r.rate, middle, end);
      const double now = *middle;
      // A quarter the last window, three quarters the history: a slow spell is followed
      // within about four windows, while the noise of single windows (a tenth either way on a
      // busy host, where half and half swung the chunk boundary across 12 of 15 chunks) is
      // damped.
      rate_[t] = measured_ && rate_[t] > 0.0 ? 0.75 * rate_[t] + 0.25 * now : now;
      changed = true;
    }
    r = Record{};
  }
  if (!changed) return false;
  const double fastest = *std::max_element(rate_.begin(), rate_.end());
  for (size_t t = 0; t < speed_.size(); ++t)
    speed_[t] =
        fastest > 0.0 && std::isfinite(fastest) && rate_[t] > 0.0 ? rate_[t] / fastest : 1.0;
  measured_ = true;
  return true;
}

}  // namespace dem
