// The rebuild: the Verlet pair list, in blocks of particles and the pairs across them, with
// each pair's history reattached.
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

void System::rebuild() {
  // Collect the live histories under keys that do not depend on how particles are wrapped.
  collect_live_contacts(live_histories);
  wrap_positions();
  sort_particles_spatially();
  reference_positions = particles.x;
  reference_cell = cell;
  ++rebuild_count;
  // A live history without a pair now belongs to spheres that separated; it would be
  // cleared at the next evaluation anyway.
  build_pairs(&live_histories, false);
}

namespace {

// Fixed by the particle count alone, so that the summation order never depends on the threads.
// Blocks of about 2,500 particles leave about 15 % of the pairs crossing (N20000: 9.2k of 60k),
// which ran faster than 1,000 (21 %); at least two, so that two threads have one each.
size_t block_count(size_t particles) {
  const size_t even = (particles / 2500) & ~size_t{1};
  return std::clamp<size_t>(even, 2, 64);
}

// Stored histories grouped by the current index of their particle 1, so that a pair finds its
// own among the few of that particle: history[entry[offset[i] .. offset[i+1])].
struct HistoriesByParticle {
  std::vector<uint32_t> offset, entry;

  HistoriesByParticle(const Particles& p, const std::vector<StoredContact>& histories) {
    offset.assign(p.size() + 1, 0);
    if (histories.empty()) return;
    std::vector<uint32_t> owner(histories.size(), UINT32_MAX);
    uint64_t largest_id = 0;
    for (uint64_t id : p.id) largest_id = std::max(largest_id, id);
    if (largest_id < 4 * uint64_t(p.size()) + 1024) {
      // Ids nearly dense, as in every packing this project writes: a table, whose look-up is
      // one load where the hash map's was a chain of dependent ones.
      std::vector<uint32_t> index_of(largest_id + 1, UINT32_MAX);
      for (size_t i = 0; i < p.size(); ++i) index_of[p.id[i]] = static_cast<uint32_t>(i);
      for (size_t h = 0; h < histories.size(); ++h) {
        const uint64_t id = histories[h].key.id1;
        owner[h] = id <= largest_id ? index_of[id] : UINT32_MAX;
      }
    } else {
      std::unordered_map<uint64_t, uint32_t> index_of;
      index_of.reserve(p.size());
      for (size_t i = 0; i < p.size(); ++i) index_of.emplace(p.id[i], static_cast<uint32_t>(i));
      for (size_t h = 0; h < histories.size(); ++h) {
        auto it = index_of.find(histories[h].key.id1);
        if (it != index_of.end()) owner[h] = it->second;
      }
    }
    for (size_t h = 0; h < histories.size(); ++h)  // an unknown particle: left unattached
      if (owner[h] != UINT32_MAX) ++offset[owner[h] + 1];
    for (size_t i = 0; i < p.size(); ++i) offset[i + 1] += offset[i];
    entry.resize(offset[p.size()]);
    std::vector<uint32_t> fill(offset.begin(), offset.end() - 1);
    for (size_t h = 0; h < histories.size(); ++h)
      if (owner[h] != UINT32_MAX) entry[fill[owner[h]]++] = static_cast<uint32_t>(h);
  }
};

}  // namespace

void System::build_pairs(const std::vector<StoredContact>* histories, bool strict) {
  ++list_version;
  const bool attach = histories && !histories->empty();
  static const std::vector<StoredContact> none;
  const HistoriesByParticle by_particle(particles, attach ? *histories : none);

  std::vector<PairCandidate>& found = candidates;
  find_pairs(reference_positions, particles.radius, particles.kind, reference_cell, numerics.skin,
             found);
  const Particles& p = particles;
  const size_t n = p.size();
  const size_t m = found.size();
  const size_t blocks = block_count(n);
  largest_radius = 0.0;
  for (double r : p.radius) largest_radius = std::max(largest_radius, r);
  PairList& pl = pairs;
  pl.particle_begin.resize(blocks + 1);
  std::vector<uint32_t> block_of(n);
  for (size_t b = 0; b <= blocks; ++b) pl.particle_begin[b] = static_cast<uint32_t>(b * n / blocks);
  for (size_t b = 0; b < blocks; ++b)
    for (uint32_t i = pl.particle_begin[b]; i < pl.particle_begin[b + 1]; ++i)
      block_of[i] = static_cast<uint32_t>(b);

  // Orient each pair by id, then order them block by block: first each block's inner pairs,
  // then the crossing pairs, grouped by the block of their particle 1 (the thread owning that
  // block evaluates them, with one end and often both in its own cache; particle 1 has the
  // smaller id, so a thread gets about as many pairs across the threads' border as the other
  // thread does, where grouping by the lower block gave them all to one). Inside each group the
  // pairs touching now come before those only within the skin, in search order: a counting sort.
  // Separated pairs then sit together at a group's end, where whole batches are skipped.
  std::vector<uint32_t> group(m);
  std::vector<uint32_t> start(4 * blocks + 1, 0);
  const long candidate_count = static_cast<long>(m);
  const bool parallel = n > static_cast<size_t>(parallel_threshold);
#pragma omp parallel for schedule(static) if (parallel)
  for (long candidate = 0; candidate < candidate_count; ++candidate) {
    const size_t c = static_cast<size_t>(candidate);
    if (p.id[found[c].a] > p.id[found[c].b]) {
      std::swap(found[c].a, found[c].b);
      found[c].image = -found[c].image;
    }
    const uint32_t a = found[c].a, b = found[c].b;
    const uint32_t ba = block_of[a], bb = block_of[b];
    const Vec3 d = reference_positions[b] + reference_cell.image_shift(found[c].image) -
                   reference_positions[a];
    const double reach = p.radius[a] + p.radius[b];
    const uint32_t separated = d.squaredNorm() < reach * reach ? 0 : 1;
    group[c] = 2 * (ba == bb ? ba : static_cast<uint32_t>(blocks) + ba) + separated;
  }
  for (size_t c = 0; c < m; ++c) ++start[group[c] + 1];
  for (size_t g = 0; g < 4 * blocks; ++g) start[g + 1] += start[g];
  pl.pair_begin.resize(blocks + 1);
  pl.crossing_group_begin.resize(blocks + 1);
  for (size_t b = 0; b <= blocks; ++b) {
    pl.pair_begin[b] = start[2 * b];
    pl.crossing_group_begin[b] = start[2 * (blocks + b)];
  }
  // Every column is written whole by the parallel fill below, so none is cleared here (a
  // serial pass over them also left their lines in one core's cache).
  pl.p1.resize(m);
  pl.p2.resize(m);
  pl.image.resize(m);
  pl.constants.resize(m);
  pl.shear_force.resize(m);
  pl.rolling_moment.resize(m);
  pl.normal.resize(m);
  pl.own_momentum.resize(m);
  pl.flags.resize(m);
  pl.force.resize(m);
  pl.normal_spring.resize(m);
  // Where each candidate goes is fixed first, in search order; then the pairs are filled in
  // parallel, each thread writing a run of the list (finding a pair's history among its
  // particle's is most of a rebuild's serial time).
  std::vector<uint32_t>& source = group;  // reused: source[c] = candidate at pair c
  {
    std::vector<uint32_t> destination(m);
    for (size_t f = 0; f < m; ++f) destination[f] = start[group[f]]++;
    for (size_t f = 0; f < m; ++f) source[destination[f]] = static_cast<uint32_t>(f);
  }
  size_t attached = 0;
  const long pair_count = static_cast<long>(m);
#pragma omp parallel for schedule(static) reduction(+ : attached) if (parallel)
  for (long pair = 0; pair < pair_count; ++pair) {
    const size_t c = static_cast<size_t>(pair), f = source[c];
    const uint32_t i = found[f].a, j = found[f].b;
    pl.p1[c] = i;
    pl.p2[c] = j;
    pl.image.set(c, found[f].image);
    pl.constants.set(c, p.radius[i], p.radius[j],
                     pair_constants(p.radius[i], p.inv_mass[i], p.radius[j], p.inv_mass[j]));
    pl.force.set(c, Vec3::Zero());
    pl.normal_spring[c] = 0.0;
    const ContactHistory* found_history = nullptr;
    if (attach) {
      const ContactKey key = key_of(p, i, j, found[f].image);
      for (uint32_t e = by_particle.offset[i]; e < by_particle.offset[i + 1]; ++e) {
        const StoredContact& stored = (*histories)[by_particle.entry[e]];
        if (stored.key == key) {
          found_history = &stored.history;
          ++attached;
          break;
        }
      }
    }
    pl.set_history(c, found_history ? *found_history : ContactHistory{});
  }
  if (strict && histories && attached != histories->size())
    fail(std::to_string(histories->size() - attached) +
         " stored contact histories have no pair in the neighbour list (state inconsistent)");

  // Slots of the crossing pairs, filled in pair order so every reduction has a fixed order.
  const size_t first = pl.crossing_begin();
  const size_t crossing = m - first;
  pl.share.assign(2 * crossing, PairList::Share{Vec3::Zero(), Vec3::Zero()});
  inner_force.assign(n, PaddedSum{});
  inner_torque.assign(n, PaddedSum{});
  pl.offset.assign(n + 1, 0);
  for (size_t c = first; c < m; ++c) {
    ++pl.offset[pl.p1[c] + 1];
    ++pl.offset[pl.p2[c] + 1];
  }
  for (size_t i = 0; i < n; ++i) pl.offset[i + 1] += pl.offset[i];
  pl.slot.resize(pl.offset[n]);
  std::vector<uint32_t> fill(pl.offset.begin(), pl.offset.end() - 1);
  for (size_t c = first; c < m; ++c) {
    const auto k = static_cast<uint32_t>(c - first);
    pl.slot[fill[pl.p1[c]]++] = 2 * k;
    pl.slot[fill[pl.p2[c]]++] = 2 * k + 1;
  }
}

}  // namespace dem
