#pragma once
// What the files of System's implementation share: the scene checks' failure, the thread
// helpers, the size below which a loop runs serially, a pair's history key and the crossing
// pairs' chunk size.
#include <cmath>
#include <stdexcept>
#include <string>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "dem/system.hpp"

namespace dem::system_internal {

[[noreturn]] inline void fail(const std::string& what) {
  throw std::invalid_argument(what);
}

inline bool finite(const Vec3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

// Below this many items a parallel loop costs more in thread wake-ups than it saves.
constexpr long parallel_threshold = 2048;

inline int thread_number() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}

inline int team_size() {
#ifdef _OPENMP
  return omp_get_num_threads();
#else
  return 1;
#endif
}

inline int largest_team() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

inline ContactKey key_of(const Particles& p, uint32_t i, uint32_t j, const Image& k) {
  return {p.id[i], p.id[j], k - p.wraps[j] + p.wraps[i]};
}

// Crossing pairs are evaluated in chunks of a fixed size, so that their energy sums are added
// in an order that does not depend on the thread count.
constexpr uint32_t crossing_chunk = 512;

}  // namespace dem::system_internal
