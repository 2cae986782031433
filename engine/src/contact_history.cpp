// Contact histories by key (id1, id2, unwrapped image): collected before a rebuild and
// restored from a checkpoint, independent of how particles are wrapped or ordered.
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

void System::restore(const std::vector<StoredContact>& histories) {
  validate_scene();
  derive_masses();
  if (reference_positions.size() != particles.size())
    fail("neighbour reference has " + std::to_string(reference_positions.size()) +
         " positions for " + std::to_string(particles.size()) + " particles");
  build_pairs(&histories, true);
}

void System::collect_live_contacts(std::vector<StoredContact>& out) const {
  // In pair order, each thread a run of the pairs: counted, then written at its offset.
  const size_t m = pairs.size();
  std::vector<size_t> live_before(largest_team() + 1, 0);
  const bool parallel = m > static_cast<size_t>(parallel_threshold);
#pragma omp parallel if (parallel)
  {
    const size_t t = thread_number(), threads = team_size();
    const size_t begin = m * t / threads, end = m * (t + 1) / threads;
    size_t live = 0;
    for (size_t c = begin; c < end; ++c) live += pairs.active(c);
    live_before[t + 1] = live;
#pragma omp barrier
#pragma omp single
    {
      for (size_t k = 0; k < threads; ++k) live_before[k + 1] += live_before[k];
      out.resize(live_before[threads]);
    }
    size_t at = live_before[t];
    for (size_t c = begin; c < end; ++c)
      if (pairs.active(c))
        out[at++] = {key_of(particles, pairs.p1[c], pairs.p2[c], pairs.image[c]), pairs.history(c)};
  }
}

std::vector<StoredContact> System::live_contacts() const {
  std::vector<StoredContact> out;
  collect_live_contacts(out);
  return out;
}

std::vector<StoredContact> System::stored_contacts() const {
  std::vector<StoredContact> out = live_contacts();
  std::sort(out.begin(), out.end(),
            [](const StoredContact& a, const StoredContact& b) { return a.key < b.key; });
  return out;
}

}  // namespace dem
