#include "dem/system.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "batch_contact_kernel.hpp"
#include "batch_memory.hpp"
#include "dem/contact_kinematics.hpp"
#include "dem/neighbor_search.hpp"

namespace dem {

namespace {

[[noreturn]] void fail(const std::string& what) {
  throw std::invalid_argument(what);
}

bool finite(const Vec3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

// Below this many items a parallel loop costs more in thread wake-ups than it saves.
constexpr long parallel_threshold = 2048;

int thread_number() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}

int team_size() {
#ifdef _OPENMP
  return omp_get_num_threads();
#else
  return 1;
#endif
}

int largest_team() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

ContactKey key_of(const Particles& p, uint32_t i, uint32_t j, const Image& k) {
  return {p.id[i], p.id[j], k - p.wraps[j] + p.wraps[i]};
}

}  // namespace

void System::validate_scene() const {
  validate(material);
  const Particles& p = particles;
  if (p.size() == 0) fail("the scene has no particles");
  if (!(numerics.dt > 0.0) || !std::isfinite(numerics.dt))
    fail("numerics.dt = " + std::to_string(numerics.dt) + " s must be > 0");
  if (!(numerics.skin >= 0.0) || !std::isfinite(numerics.skin))
    fail("numerics.skin = " + std::to_string(numerics.skin) + " m must be >= 0");
  if (!(numerics.mass_scale > 0.0) || !std::isfinite(numerics.mass_scale))
    fail("numerics.density_scaling = " + std::to_string(numerics.mass_scale) + " must be > 0");
  for (int a = 0; a < 3; ++a)
    if (!(cell.lengths[a] > 0.0) || !std::isfinite(cell.lengths[a]))
      fail("cell length along axis " + std::to_string(a) + " = " + std::to_string(cell.lengths[a]) +
           " m must be > 0");
  if (cell.lees_edwards && !(cell.periodic[0] && cell.periodic[2]))
    fail("Lees-Edwards shear needs periodic x and z");
  if (walls.present() && cell.periodic[2]) fail("walls bound z, so z must not be periodic");
  const size_t n = p.size();
  for (const std::vector<double>* a : {&p.radius, &p.mass, &p.inertia})
    if (a->size() != n) fail("particle arrays differ in length");
  if (p.kind.size() != n || p.x.size() != n || p.v.size() != n || p.w.size() != n)
    fail("particle arrays differ in length");
  for (size_t w = 0; w < walls.list.size(); ++w)
    for (uint32_t i : walls.list[w].pebbles)
      if (i >= n || p.kind[i] != Kind::wall)
        fail("wall " + std::to_string(w) + " lists particle index " + std::to_string(i) +
             ", which is not a wall pebble");
  if (!walls.list.empty() && !walls.present()) fail("a scene has either no walls or two");
  std::unordered_map<uint64_t, size_t> seen;
  for (size_t i = 0; i < p.size(); ++i) {
    std::ostringstream who;
    who << "particle " << p.id[i];
    if (!(p.radius[i] > 0.0) || !std::isfinite(p.radius[i]))
      fail(who.str() + ": radius " + std::to_string(p.radius[i]) + " m must be > 0");
    if (!(p.mass[i] > 0.0) || !std::isfinite(p.mass[i]))
      fail(who.str() + ": mass " + std::to_string(p.mass[i]) + " kg must be > 0");
    if (!finite(p.x[i]) || !finite(p.v[i]) || !finite(p.w[i]))
      fail(who.str() + ": position, velocity or spin is not finite");
    if (!seen.emplace(p.id[i], i).second) fail(who.str() + ": id is used twice");
  }
}

void System::derive_masses() {
  Particles& p = particles;
  p.inv_mass.resize(p.size());
  p.inv_inertia.resize(p.size());
  p.force.resize(p.size(), Vec3::Zero());
  p.torque.resize(p.size(), Vec3::Zero());
  if (p.wraps.size() != p.size()) p.wraps.resize(p.size(), Image::Zero());
  for (size_t i = 0; i < p.size(); ++i) {
    const bool free = p.kind[i] == Kind::grain;
    p.inv_mass[i] = free ? 1.0 / (numerics.mass_scale * p.mass[i]) : 0.0;
    p.inv_inertia[i] = free ? 1.0 / (numerics.mass_scale * p.inertia[i]) : 0.0;
  }
}

void System::set_mass_scale(double lambda) {
  if (!(lambda > 0.0) || !std::isfinite(lambda))
    fail("numerics.density_scaling = " + std::to_string(lambda) + " must be > 0");
  numerics.mass_scale = lambda;
  derive_masses();
  const Particles& p = particles;
  for (size_t c = 0; c < pairs.size(); ++c) {
    const uint32_t i = pairs.p1[c], j = pairs.p2[c];
    pairs.constants.set(c, p.radius[i], p.radius[j],
                        pair_constants(p.radius[i], p.inv_mass[i], p.radius[j], p.inv_mass[j]));
  }
}

void System::initialize() {
  validate_scene();
  derive_masses();
  rebuild();
}

void System::restore(const std::vector<StoredContact>& histories) {
  validate_scene();
  derive_masses();
  if (reference_positions.size() != particles.size())
    fail("neighbour reference has " + std::to_string(reference_positions.size()) +
         " positions for " + std::to_string(particles.size()) + " particles");
  build_pairs(&histories, true);
}

void System::wrap_positions() {
  Particles& p = particles;
  const Vec3& L = cell.lengths;
  for (size_t i = 0; i < p.size(); ++i) {
    Vec3& x = p.x[i];
    // z first: a Lees-Edwards crossing also shifts x.
    for (int a : {2, 0, 1}) {
      if (!cell.periodic[a]) continue;
      int n = static_cast<int>(std::floor(x[a] / L[a]));
      if (n == 0) continue;
      Image e = Image::Zero();
      e[a] = n;
      x -= cell.image_shift(e);
      // Seen from the other side the grain moves with the image frame: the kinetic energy
      // changes by what the boundary does, booked as its work.
      const Vec3 v_new = p.v[i] - cell.image_velocity(e);
      if (p.kind[i] == Kind::grain)
        energy.boundary_work += 0.5 / p.inv_mass[i] * (v_new.squaredNorm() - p.v[i].squaredNorm());
      p.v[i] = v_new;
      p.wraps[i] += e;
      // Round-off can leave x exactly at L after subtracting; keep [0, L).
      if (x[a] >= L[a]) x[a] -= L[a], p.wraps[i][a] += 1;
      if (x[a] < 0.0) x[a] = 0.0;
    }
  }
}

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

// Interleaves the low 21 bits of three integers: the Morton (Z-order) code.
uint64_t spread_bits(uint64_t v) {
  v &= 0x1FFFFF;
  v = (v | v << 32) & 0x1F00000000FFFFull;
  v = (v | v << 16) & 0x1F0000FF0000FFull;
  v = (v | v << 8) & 0x100F00F00F00F00Full;
  v = (v | v << 4) & 0x10C30C30C30C30C3ull;
  v = (v | v << 2) & 0x1249249249249249ull;
  return v;
}

template <class T>
void permute(std::vector<T>& values, const std::vector<uint32_t>& order) {
  std::vector<T> out(values.size());
  for (size_t k = 0; k < order.size(); ++k) out[k] = values[order[k]];
  values.swap(out);
}

}  // namespace

void System::sort_particles_spatially() {
  Particles& p = particles;
  const size_t n = p.size();
  if (n < 2) return;
  Vec3 lo = p.x[0], hi = p.x[0];
  for (const Vec3& x : p.x) lo = lo.cwiseMin(x), hi = hi.cwiseMax(x);
  // Cells of at least one grain diameter (finer ordering buys nothing), 2^k along each axis:
  // then every power-of-two share of the curve is a box and the halves that two threads own
  // meet on a plane only, which minimises the particles both threads touch.
  double rmax = 0.0;
  for (double r : p.radius) rmax = std::max(rmax, r);
  const Vec3 extent = (hi - lo).cwiseMax(Vec3::Constant(1e-300));
  const double widest_cells =
      std::clamp(extent.maxCoeff() / std::max(2.0 * rmax, 1e-300), 1.0, 2097151.0);
  const uint64_t cells = uint64_t{1} << static_cast<int>(std::floor(std::log2(widest_cells)));
  std::vector<std::pair<uint64_t, uint64_t>> code(n);  // (Morton code, id)
  for (size_t i = 0; i < n; ++i) {
    uint64_t c[3];
    for (int a = 0; a < 3; ++a)
      c[a] = std::min(static_cast<uint64_t>((p.x[i][a] - lo[a]) / extent[a] * double(cells)),
                      cells - 1);
    code[i] = {spread_bits(c[0]) | spread_bits(c[1]) << 1 | spread_bits(c[2]) << 2, p.id[i]};
  }
  std::vector<uint32_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = static_cast<uint32_t>(i);
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return code[a] < code[b]; });
  bool identity = true;
  for (size_t k = 0; k < n && identity; ++k) identity = order[k] == k;
  if (identity) return;
  // The arrays are independent: shared out among the threads, one array each at a time.
  const bool parallel = n > static_cast<size_t>(parallel_threshold);
#pragma omp parallel sections if (parallel)
  {
#pragma omp section
    permute(p.id, order);
#pragma omp section
    permute(p.kind, order);
#pragma omp section
    permute(p.radius, order);
#pragma omp section
    permute(p.mass, order);
#pragma omp section
    permute(p.inertia, order);
#pragma omp section
    permute(p.x, order);
#pragma omp section
    permute(p.v, order);
#pragma omp section
    permute(p.w, order);
#pragma omp section
    permute(p.wraps, order);
#pragma omp section
    permute(p.inv_mass, order);
#pragma omp section
    permute(p.inv_inertia, order);
#pragma omp section
    permute(p.force, order);
#pragma omp section
    permute(p.torque, order);
  }
  std::vector<uint32_t> new_index(n);
  for (size_t k = 0; k < n; ++k) new_index[order[k]] = static_cast<uint32_t>(k);
  for (Wall& wall : walls.list)
    for (uint32_t& i : wall.pebbles) i = new_index[i];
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

namespace {

// Crossing pairs are evaluated in chunks of a fixed size, so that their energy sums are added
// in an order that does not depend on the thread count.
constexpr uint32_t crossing_chunk = 512;

}  // namespace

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

namespace {

// Upper-triangular cell matrix H (image k sits at H k); an axis closed by walls has no images
// and takes a unit column.
Mat3 cell_matrix(const Cell& c) {
  Mat3 h = Mat3::Identity();
  for (int a = 0; a < 3; ++a)
    if (c.periodic[a]) h(a, a) = c.lengths[a];
  if (c.lees_edwards && c.periodic[2]) h(0, 2) = c.shear_offset;
  return h;
}

// The homogeneous motion since the last rebuild, x0 -> x0 + t + G (x0 - c). On a periodic
// axis G deforms as the cell did (G H0 = H - H0 column by column), so that a pair's image
// shift moves with it; along walls it follows them. Any G, t and c give a valid rebuild bound;
// these make the leftover (non-affine) displacements small.
struct AffineMotion {
  Mat3 gradient;
  Vec3 origin, translation;
};

// position(i): particle i's position at the end of the step being taken.
template <class Position>
AffineMotion affine_motion_since_rebuild(const System& s, Position position) {
  const Mat3 h0 = cell_matrix(s.reference_cell);
  AffineMotion m;
  m.gradient = (cell_matrix(s.cell) - h0) * h0.inverse();
  m.origin = 0.5 * s.reference_cell.lengths;
  m.translation.setZero();
  if (s.walls.present() && !s.cell.periodic[2] && !s.walls.bottom().pebbles.empty() &&
      !s.walls.top().pebbles.empty()) {
    const uint32_t b = s.walls.bottom().pebbles[0], t = s.walls.top().pebbles[0];
    const Vec3& xb0 = s.reference_positions[b];
    const Vec3& xt0 = s.reference_positions[t];
    const Vec3 db = position(b) - xb0, dt = position(t) - xt0;
    const double height = xt0.z() - xb0.z();
    if (height > 0.0) m.gradient.col(2) = (dt - db) / height;
    m.origin = xb0;
    m.translation = db;
  }
  return m;
}

// The two largest values of a set, with multiplicity: the same whatever order they come in.
struct TopTwo {
  double first = 0.0, second = 0.0;
  void add(double v) {
    if (v > first) {
      second = first;
      first = v;
    } else if (v > second) {
      second = v;
    }
  }
  void merge(const TopTwo& o) {
    add(o.first);
    add(o.second);
  }
};
#pragma omp declare reduction(top_two:TopTwo \
                              : omp_out.merge(omp_in)) initializer(omp_priv = TopTwo{})

// With u the displacement since the rebuild less the affine motion, a pair left out of the
// list (reference gap >= skin) can touch only once |u_i| + |u_j| + |G| (2 r_max + skin)
// reaches the skin: a bound on the two largest |u|, not twice the largest, so that one
// rattler in free flight does not set the rebuild rate alone.
struct RebuildBound {
  Mat3 gradient;
  Vec3 shift;
  double deformation;  // m, |G| (2 r_max + skin)
  template <class Position>
  RebuildBound(const System& s, double largest_radius, Position position) {
    const AffineMotion affine = affine_motion_since_rebuild(s, position);
    gradient = affine.gradient;
    shift = affine.translation - gradient * affine.origin;
    deformation = gradient.norm() * (2.0 * largest_radius + s.numerics.skin);
  }
  // |u|^2 of a particle now at x, at x0 at the rebuild.
  double squared_leftover(const Vec3& x, const Vec3& x0) const {
    return (x - x0 - gradient * x0 - shift).squaredNorm();
  }
  bool exceeded(const TopTwo& largest, double skin) const {
    return std::sqrt(largest.first) + std::sqrt(largest.second) + deformation > skin;
  }
};

}  // namespace

// How many batches ahead evaluate_pairs asks for a far end's particle data and for the pair
// columns.
constexpr uint32_t far_end_prefetch_batches = 2, column_prefetch_batches = 4;
// Below this share of live pairs (touching, or with a history or a release to clear) a block
// or chunk of pairs is evaluated sparse, in batches of its live pairs (docs/performance.md).
constexpr double sparse_live_share = 0.25;

// Heat and boundary work of a range of pairs, added pair by pair in pair order (J). One cache
// line each: two threads adding into neighbouring sums of one line made N4000 run no faster
// on two threads than on one.
struct alignas(64) PairEnergySum {
  double slip = 0.0, rolling = 0.0, damping = 0.0, work = 0.0;
  void add(const PairEnergySum& o) {
    slip += o.slip;
    rolling += o.rolling;
    damping += o.damping;
    work += o.work;
  }
};

// Evaluates the pairs [begin, end): a touching pair gets the law, one found apart after
// touching its release impulse (ContactLaw::release), any other separated one with a history
// a cleared history and zero results; a pair that is none of these (not live) already holds
// the zeros the law would give and is left alone. Two ways through the same lanes:
//  - dense: batches of consecutive pairs, touching or not, loaded whole; a batch with no live
//    pair is skipped (build_pairs puts the pairs apart at the rebuild at a block's end);
//  - sparse: a first pass finds the live pairs, and batches of those are gathered. Once few
//    listed pairs touch (a liquefied specimen: Z below 1 while the list holds every pair within
//    the skin), most dense batches hold one or two live lanes among eight.
// Each pair's arithmetic is the same either way and the sums are added in pair order, so the
// choice, made from the range's live share at its last evaluation, never changes a bit. Inner
// pairs add their forces and moments straight onto the particles; crossing pairs store each
// end's share for the per-particle pass. Returns the number of live pairs (dense: of those that
// act).
template <bool Track, bool Inner, class Law>
uint32_t System::evaluate_pairs(const Law& law, uint32_t begin, uint32_t end, PairEnergySum& total,
                                bool sparse) {
  using namespace batch;
  Particles& p = particles;
  PairList& pl = pairs;
  const Coefficients coeff = coefficients(law);
  const double dt = numerics.dt;
  const uint32_t first_crossing = static_cast<uint32_t>(pl.crossing_begin());
  const double* x = p.x.data()->data();
  const double* v = p.v.data()->data();
  const double* w = p.w.data()->data();
  // image_shift and image_velocity of Cell, term by term.
  const Vec3& L = cell.lengths;
  const bool le = cell.lees_edwards;
  const Vec3& rate = cell.strain_rate;
  vi lane_offset;
  for (int l = 0; l < lanes; ++l) lane_offset[l] = l;
  // Summed here, in registers, and stored once: stores to the pair columns could alias it.
  PairEnergySum sum = total;
  const PairConstantColumns& k = pl.constants;
  typedef uint8_t vb __attribute__((vector_size(lanes)));
  typedef int64_t vl __attribute__((vector_size(lanes * sizeof(int64_t))));

  // The lanes of a batch: `pair` holds the pair of each lane (the last one repeated past
  // `count`); a full batch is `lanes` consecutive pairs from pair[0], loaded whole.
  struct Head {
    vi i, j;
    V3 x1, x2, image_velocity;
    vm shifted, touch, active, live;
    vd r1, r2;
  };
  auto head = [&](vi pair, bool full) __attribute__((always_inline)) {
    Head h;
    const uint32_t g = static_cast<uint32_t>(pair[0]);
    h.i = full ? load_index(pl.p1.data() + g) : gather(pl.p1.data(), pair);
    h.j = full ? load_index(pl.p2.data() + g) : gather(pl.p2.data(), pair);
    h.x1 = gather3(x, h.i);
    h.x2 = gather3(x, h.j);
    const vi kxi = load_column(pl.image.x.data(), g, pair, full),
             kyi = load_column(pl.image.y.data(), g, pair, full),
             kzi = load_column(pl.image.z.data(), g, pair, full);
    h.shifted = ((vl) __builtin_convertvector(kxi | kyi | kzi, vl)) != 0;
    const vd kx = __builtin_convertvector(kxi, vd), ky = __builtin_convertvector(kyi, vd),
             kz = __builtin_convertvector(kzi, vd);
    const V3 shift = {le ? fma(kx, splat(L.x()), kz * cell.shear_offset) : kx * L.x(), ky * L.y(),
                      kz * L.z()};
    h.image_velocity = {le ? fma(kx, splat(rate.x() * L.x()), kz * (cell.shear_rate * L.z()))
                           : kx * (rate.x() * L.x()),
                        ky * (rate.y() * L.y()), kz * (rate.z() * L.z())};
    h.x2 = select(h.shifted, h.x2 + shift, h.x2);
    h.r1 = load_column(k.radius1.data(), g, pair, full);
    h.r2 = load_column(k.radius2.data(), g, pair, full);
    const V3 d = h.x2 - h.x1;
    const vd reach = h.r1 + h.r2;
    h.touch = dot(d, d) < reach * reach;
    vb flags;
    if (full)
      std::memcpy(&flags, pl.flags.data() + g, lanes);
    else
      for (int l = 0; l < lanes; ++l) flags[l] = pl.flags[pair[l]];
    h.active = -__builtin_convertvector(flags & uint8_t{pair_active}, vm);
    const vm was_released = -__builtin_convertvector((flags & uint8_t{pair_released}) >> 3, vm);
    h.live = h.touch | h.active | was_released;
    return h;
  };
  // Returns how many of its lanes act (touching or released).
  auto evaluate_batch = [&](const Head& h, vi pair, int count, bool full)
                            __attribute__((always_inline))
                                ->uint32_t {
    const uint32_t g = static_cast<uint32_t>(pair[0]);
    Input in;
    in.x1 = h.x1;
    in.x2 = h.x2;
    in.r1 = h.r1;
    in.r2 = h.r2;
    in.active = h.active;
    in.v1 = gather3(v, h.i);
    in.w1 = gather3(w, h.i);
    in.v2 = gather3(v, h.j);
    in.w2 = gather3(w, h.j);
    in.v2 = select(h.shifted, in.v2 + h.image_velocity, in.v2);
    in.sqrt_mass = load_column(k.sqrt_effective_mass.data(), g, pair, full);
    in.rbar = load_column(k.effective_radius.data(), g, pair, full);
    auto history = [&](const Vec3Columns& c) __attribute__((always_inline))->V3 {
      return {load_column(c.x.data(), g, pair, full), load_column(c.y.data(), g, pair, full),
              load_column(c.z.data(), g, pair, full)};
    };
    in.shear_force = history(pl.shear_force);
    in.rolling_moment = history(pl.rolling_moment);
    in.old_normal = history(pl.normal);
    if constexpr (Law::has_dashpots)
      in.own_momentum = load_column(pl.own_momentum.data(), g, pair, full);
    in.touch = h.touch;
    Output out;
    evaluate<Law::has_rolling, Law::has_dashpots, Track>(coeff, dt, in, out);

    // A released pair acts once more, along n, and keeps no history.
    const vm touch = h.touch;
    const vm acts = touch | out.released;
    auto kept = [&](const V3& a) __attribute__((always_inline)) {
      return select(acts, a, zero3());
    };
    auto put = [&](Vec3Columns & column, const V3& a) __attribute__((always_inline)) {
      store_column(column.x.data(), pair, a.x, count, full);
      store_column(column.y.data(), pair, a.y, count, full);
      store_column(column.z.data(), pair, a.z, count, full);
    };
    const V3 force = kept(out.force), moment1 = kept(out.moment1), moment2 = kept(out.moment2);
    constexpr bool ledger_dashpots = Track && Law::has_dashpots;
    V3 damp_force, damp_moment1, damp_moment2;
    if constexpr (ledger_dashpots) {
      damp_force = kept(out.damp_force);
      damp_moment1 = kept(out.damp_moment1);
      damp_moment2 = kept(out.damp_moment2);
    }
    put(pl.shear_force, kept(out.shear_force));
    put(pl.rolling_moment, kept(out.rolling_moment));
    put(pl.normal, kept(out.normal));
    if constexpr (Law::has_dashpots)
      store_column(pl.own_momentum.data(), pair, out.own_momentum, count, full);
    put(pl.force, force);
    store_column(pl.normal_spring.data(), pair, select(touch, out.normal_spring, vd{}), count,
                 full);
    if constexpr (!Inner) {
      // Each end's share of a force on 2 and its two moments, into `shares` (two per crossing
      // pair). Subtracting F and adding -F give the same bits, so particle 1's share is -F.
      auto put_shares = [&](PairList::Share * shares, const V3& f, const V3& m1, const V3& m2)
          __attribute__((always_inline)) {
        alignas(64) double lane[9][lanes];
        const vd* parts[] = {&f.x, &f.y, &f.z, &m1.x, &m1.y, &m1.z, &m2.x, &m2.y, &m2.z};
        for (int q = 0; q < 9; ++q) store(lane[q], *parts[q]);
        for (int l = 0; l < count; ++l) {
          PairList::Share* s = &shares[2 * (static_cast<uint32_t>(pair[l]) - first_crossing)];
          s[0].force = Vec3(-lane[0][l], -lane[1][l], -lane[2][l]);
          s[0].torque = Vec3(lane[3][l], lane[4][l], lane[5][l]);
          s[1].force = Vec3(lane[0][l], lane[1][l], lane[2][l]);
          s[1].torque = Vec3(lane[6][l], lane[7][l], lane[8][l]);
        }
      };
      put_shares(pl.share.data(), force, moment1, moment2);
      if constexpr (ledger_dashpots)
        put_shares(damp_share.data(), damp_force, damp_moment1, damp_moment2);
    }
    const vm new_flags = (out.released & int64_t{pair_released}) |
                         (touch & ((vm{} + int64_t{pair_active}) | (out.slip & int64_t{pair_slip}) |
                                   (out.rolling_slip & int64_t{pair_rolling_slip})));
    const vb flags = __builtin_convertvector(new_flags, vb);
    if (full)
      std::memcpy(pl.flags.data() + g, &flags, lanes);
    else
      for (int l = 0; l < count; ++l) pl.flags[pair[l]] = flags[l];

    // Touching and released lanes only, in pair order: any other separated pair adds nothing,
    // not even a zero.
    uint32_t touching = 0;
    for (int l = 0; l < count; ++l) touching |= static_cast<uint32_t>(acts[l] != 0) << l;
    if constexpr (Inner) {
      const LaneQuads f(force), m1(moment1), m2(moment2);
      vq* force_sum = reinterpret_cast<vq*>(inner_force.data());
      vq* torque_sum = reinterpret_cast<vq*>(inner_torque.data());
      auto add_lane = [&](int l, uint32_t a, uint32_t b) __attribute__((always_inline)) {
        force_sum[a] -= f[l];
        torque_sum[a] += m1[l];
        force_sum[b] += f[l];
        torque_sum[b] += m2[l];
      };
      if constexpr (ledger_dashpots) {
        // In the same pass as the forces: a second pass over the lanes cost 1.2 ns more per
        // contact-step (N20000, one thread).
        const LaneQuads df(damp_force), dm1(damp_moment1), dm2(damp_moment2);
        vq* damp_force_sum = reinterpret_cast<vq*>(inner_damp_force.data());
        vq* damp_torque_sum = reinterpret_cast<vq*>(inner_damp_torque.data());
        for (uint32_t bits = touching; bits; bits &= bits - 1) {
          const int l = __builtin_ctz(bits);
          const uint32_t a = static_cast<uint32_t>(h.i[l]), b = static_cast<uint32_t>(h.j[l]);
          add_lane(l, a, b);
          damp_force_sum[a] -= df[l];
          damp_torque_sum[a] += dm1[l];
          damp_force_sum[b] += df[l];
          damp_torque_sum[b] += dm2[l];
        }
      } else {
        for (uint32_t bits = touching; bits; bits &= bits - 1) {
          const int l = __builtin_ctz(bits);
          add_lane(l, static_cast<uint32_t>(h.i[l]), static_cast<uint32_t>(h.j[l]));
        }
      }
    }
    if constexpr (Track) {
      // The image moves with the cell: the power it feeds in is -F . v_image (F acts on 2).
      const vd work = select(h.shifted, -dot(force, h.image_velocity) * dt, vd{});
      for (uint32_t bits = touching; bits; bits &= bits - 1) {
        const int l = __builtin_ctz(bits);
        sum.slip += out.slip_heat[l];
        sum.rolling += out.rolling_heat[l];
        sum.damping += out.damping_heat[l];
        sum.work += work[l];
      }
    }
    return static_cast<uint32_t>(__builtin_popcount(touching));
  };
  auto consecutive = [&](uint32_t g, int count) __attribute__((always_inline)) {
    if (count == lanes) return vi{} + static_cast<int32_t>(g) + lane_offset;
    vi r;
    for (int l = 0; l < lanes; ++l) r[l] = static_cast<int32_t>(g + std::min(l, count - 1));
    return r;
  };
  auto live_bits = [&](const Head& h, int count) __attribute__((always_inline)) {
    uint32_t bits = 0;
    for (int l = 0; l < count; ++l) bits |= static_cast<uint32_t>(h.live[l] != 0) << l;
    return bits;
  };

  uint32_t live_pairs = 0;
  if (sparse) {
    // The live pairs in pair order, then batches of them.
    std::vector<uint32_t>& list = live_scratch[static_cast<size_t>(thread_number())].index;
    list.clear();
    for (uint32_t g = begin; g < end; g += lanes) {
      const int count = static_cast<int>(std::min<uint32_t>(lanes, end - g));
      const Head h = head(consecutive(g, count), count == lanes);
      for (uint32_t bits = live_bits(h, count); bits; bits &= bits - 1)
        list.push_back(g + static_cast<uint32_t>(__builtin_ctz(bits)));
    }
    live_pairs = static_cast<uint32_t>(list.size());
    for (uint32_t q = 0; q < live_pairs; q += lanes) {
      const int count = static_cast<int>(std::min<uint32_t>(lanes, live_pairs - q));
      vi pair;
      for (int l = 0; l < lanes; ++l)
        pair[l] = static_cast<int32_t>(list[q + std::min(l, count - 1)]);
      {
        const uint32_t ahead = q + far_end_prefetch_batches * lanes;
        for (uint32_t a = ahead; a < std::min(live_pairs, ahead + lanes); ++a) {
          const uint32_t far = pl.p2[list[a]];
          __builtin_prefetch(x + 3 * far);
          __builtin_prefetch(v + 3 * far);
          __builtin_prefetch(w + 3 * far);
        }
      }
      evaluate_batch(head(pair, false), pair, count, false);
    }
    total = sum;
    return live_pairs;
  }

  for (uint32_t g = begin; g < end; g += lanes) {
    const int count = static_cast<int>(std::min<uint32_t>(lanes, end - g));
    const bool full = count == lanes;
    const vi pair = consecutive(g, count);
    // What the batches ahead need is asked for before the hardware prefetchers could: particle
    // 2 is a jump from particle 1 (a crossing pair's is in another block, often in another
    // core's cache), and the two dozen pair columns are more streams than they follow once
    // the pairs no longer fit the last-level cache (docs/performance.md).
    {
      const uint32_t ahead = g + far_end_prefetch_batches * lanes;
      if (ahead + lanes <= end)
        for (int l = 0; l < lanes; ++l) {
          const uint32_t far = pl.p2[ahead + l];
          __builtin_prefetch(x + 3 * far);
          __builtin_prefetch(v + 3 * far);
          __builtin_prefetch(w + 3 * far);
        }
    }
    {
      const uint32_t ahead = g + column_prefetch_batches * lanes;
      if (ahead < end) {
        for (const double* c : std::initializer_list<const double*>{
                 k.radius1.data(), k.radius2.data(), k.sqrt_effective_mass.data(),
                 k.effective_radius.data(), pl.shear_force.x.data(), pl.shear_force.y.data(),
                 pl.shear_force.z.data(), pl.rolling_moment.x.data(), pl.rolling_moment.y.data(),
                 pl.rolling_moment.z.data(), pl.normal.x.data(), pl.normal.y.data(),
                 pl.normal.z.data(), pl.own_momentum.data()})
          __builtin_prefetch(c + ahead, 1);
        for (const double* c : std::initializer_list<const double*>{
                 pl.force.x.data(), pl.force.y.data(), pl.force.z.data(), pl.normal_spring.data()})
          __builtin_prefetch(c + ahead, 1);
        for (const int32_t* c : std::initializer_list<const int32_t*>{
                 pl.image.x.data(), pl.image.y.data(), pl.image.z.data()})
          __builtin_prefetch(c + ahead);
        __builtin_prefetch(pl.p1.data() + ahead);
        __builtin_prefetch(pl.p2.data() + ahead);
        __builtin_prefetch(pl.flags.data() + ahead, 1);
      }
    }
    const Head h = head(pair, full);
    if (none(h.live)) continue;
    // The pairs that act stand for the live ones here (a history that ends without a release
    // is rare): the count only chooses the next sweep.
    live_pairs += evaluate_batch(h, pair, count, full);
  }
  total = sum;
  return live_pairs;
}

template <bool Track, class Law>
void System::compute_forces_with(const Law& law) {
  Particles& p = particles;
  PairList& pl = pairs;
  const uint32_t blocks = static_cast<uint32_t>(pl.blocks());
  const uint32_t first = static_cast<uint32_t>(pl.crossing_begin());
  const uint32_t m = static_cast<uint32_t>(pl.size());
  const uint32_t chunks = (m - first + crossing_chunk - 1) / crossing_chunk;
  // Each block and each chunk of crossing pairs has its own energy sum, added in that order
  // afterwards, so who evaluates an item never changes a bit.
  std::vector<PairEnergySum> item_energy(blocks + chunks);
  if (border_particles.size() < static_cast<size_t>(largest_team()))
    border_particles.resize(largest_team());
  if (live_scratch.size() < static_cast<size_t>(largest_team()))
    live_scratch.resize(largest_team());
  // Each block's and chunk's live pairs at its last evaluation choose its way through the
  // pairs this step; after a rebuild, which puts the pairs apart at the blocks' ends, dense.
  if (live_list_version != list_version || item_live.size() != blocks + chunks) {
    item_live.assign(blocks + chunks, UINT32_MAX);
    live_list_version = list_version;
  }
  auto sparse = [&](uint32_t item, uint32_t pairs_in_item) {
    if (pair_sweep != PairSweep::by_live_share) return pair_sweep == PairSweep::sparse;
    return item_live[item] != UINT32_MAX &&
           static_cast<double>(item_live[item]) < sparse_live_share * pairs_in_item;
  };
  constexpr bool ledger_dashpots = Track && Law::has_dashpots;
  if constexpr (ledger_dashpots) {
    if (damp_share_version != list_version || damp_share.size() != pl.share.size()) {
      damp_share.assign(pl.share.size(), PairList::Share{Vec3::Zero(), Vec3::Zero()});
      damp_share_version = list_version;
    }
    inner_damp_force.resize(p.size());
    inner_damp_torque.resize(p.size());
    damp_power_change.resize(p.size());
  } else {
    damp_share_version = UINT64_MAX;
  }
  const bool parallel = run_parallel();
  const int planned_team = parallel ? largest_team() : 1;
  plan_thread_shares(planned_team);
  // Whether the threads timed their work (in a team of the planned size).
  bool timed = false;
#pragma omp parallel if (parallel)
  {
    const auto started = std::chrono::steady_clock::now();
    const int thread = thread_number();
    const ThreadShare share = share_of(thread, team_size());
    for (uint32_t b = share.block_begin; b < share.block_end; ++b) {
      // Inner pairs: straight onto the particles of the block, in pair order.
      for (uint32_t i = pl.particle_begin[b]; i < pl.particle_begin[b + 1]; ++i) {
        inner_force[i] = inner_torque[i] = PaddedSum{};
        if constexpr (ledger_dashpots) inner_damp_force[i] = inner_damp_torque[i] = PaddedSum{};
      }
      const uint32_t pb = pl.pair_begin[b], pe = pl.pair_begin[b + 1];
      item_live[b] = evaluate_pairs<Track, true>(law, pb, pe, item_energy[b], sparse(b, pe - pb));
    }
    // Pairs across blocks: results per pair, by the thread owning particle 1's block, which
    // holds that end's data in its cache (chunks dealt to whichever thread was free cost 2.3
    // times the processor time on two threads as on one) ...
    for (uint32_t c = share.chunk_begin; c < share.chunk_end; ++c) {
      const uint32_t begin = first + c * crossing_chunk;
      const uint32_t end = std::min(m, begin + crossing_chunk);
      item_live[blocks + c] = evaluate_pairs<Track, false>(law, begin, end, item_energy[blocks + c],
                                                           sparse(blocks + c, end - begin));
    }
    // ... then added per particle in pair order, by the thread that owns the particle: at
    // once where the thread evaluated all of the particle's pairs itself, after the barrier
    // where the other threads have a share in it. The work done before the barrier evens out
    // the threads' waits there (one core is often the slower at the pairs, the other at the
    // sums), and the order of every sum stays as it was.
    const uint32_t own_begin = 2 * share.chunk_begin * crossing_chunk;
    const uint32_t own_end = 2 * share.chunk_end * crossing_chunk;
    // Local pointers: the stores of the sums could alias the vectors' own pointers.
    const uint32_t* const offset = pl.offset.data();
    const uint32_t* const slot = pl.slot.data();
    const PairList::Share* const shares = pl.share.data();
    const PaddedSum* const inner_f = inner_force.data();
    const PaddedSum* const inner_t = inner_torque.data();
    Vec3* const force = p.force.data();
    Vec3* const torque = p.torque.data();
    const PairList::Share* const damp_shares = damp_share.data();
    const PaddedSum* const inner_df = inner_damp_force.data();
    const PaddedSum* const inner_dt = inner_damp_torque.data();
    const double* const inv_mass = p.inv_mass.data();
    const double* const inv_inertia = p.inv_inertia.data();
    double* const power_change = damp_power_change.data();
    // Particle i's inner sum plus its shares in slot order. With only_own it gives up (false)
    // at the first share that another thread may still be writing, before reading it: one
    // pass over the slots where a test first and the sum after took two.
    auto sum_onto = [&](uint32_t i, bool only_own) -> bool {
      const uint32_t end = offset[i + 1];
      const double* fi = inner_f[i].v;
      const double* ti = inner_t[i].v;
      Vec3 f(fi[0], fi[1], fi[2]), t(ti[0], ti[1], ti[2]);
      if constexpr (ledger_dashpots) {
        const double* dfi = inner_df[i].v;
        const double* dti = inner_dt[i].v;
        Vec3 df(dfi[0], dfi[1], dfi[2]), dm(dti[0], dti[1], dti[2]);
        for (uint32_t s = offset[i]; s < end; ++s) {
          const uint32_t k = slot[s];
          if (only_own && (k < own_begin || k >= own_end)) return false;
          f += shares[k].force;
          t += shares[k].torque;
          df += damp_shares[k].force;
          dm += damp_shares[k].torque;
        }
        power_change[i] = df.dot(f) * inv_mass[i] + dm.dot(t) * inv_inertia[i];
      } else {
        for (uint32_t s = offset[i]; s < end; ++s) {
          const uint32_t k = slot[s];
          if (only_own && (k < own_begin || k >= own_end)) return false;
          f += shares[k].force;
          t += shares[k].torque;
        }
      }
      force[i] = f;
      torque[i] = t;
      return true;
    };
    std::vector<uint32_t>& shared = border_particles[thread].index;
    shared.clear();
    for (uint32_t i = share.particle_begin; i < share.particle_end; ++i)
      if (!sum_onto(i, true)) shared.push_back(i);
    if (team_size() == planned_team && planned_team > 1) {
      // The work before the barrier is where a slow core keeps the other waiting.
      const std::chrono::duration<double> busy = std::chrono::steady_clock::now() - started;
      thread_speeds.record(thread, thread_plan_pairs[static_cast<size_t>(thread)], busy.count());
      if (thread == 0) timed = true;
    }
#pragma omp barrier
    for (uint32_t i : shared) sum_onto(i, false);
  }
  if (timed) speeds_changed |= thread_speeds.end_step();
  if constexpr (Track) {
    PairEnergySum total;
    for (const PairEnergySum& e : item_energy) total.add(e);
    energy.slip += total.slip;
    energy.rolling_slip += total.rolling;
    energy.damping += total.damping;
    energy.boundary_work += total.work;
  }
  if constexpr (ledger_dashpots) {
    // The pairs booked the dashpots' work at the velocities the forces were computed from,
    // half a step old; the leap-frog's energy moves at the velocities of this step's instant,
    // v + (dt/2) F/m and w + (dt/2) T/I, and the difference is, summed over the particles,
    // (dt/2) (F_d . F / m + M_d . T / I) dt. Without it the ledger would over-book the heat
    // of a strong dashpot by a part lambda dt / 2 of it, lambda the rate at which the dashpots
    // damp the particle. Added in particle order, whatever the threads.
    double change = 0.0;
    for (size_t i = 0; i < p.size(); ++i) change += damp_power_change[i];
    energy.damping -= 0.5 * numerics.dt * numerics.dt * change;
  }
  for (Wall& wall : walls.list) {
    Vec3 f = Vec3::Zero();
    double power = 0.0;
    for (uint32_t i : wall.pebbles) {
      f += p.force[i];
      // The pebbles move as prescribed; the grains push on them with p.force.
      power -= p.force[i].dot(p.v[i]);
    }
    wall.force_on_wall = f;
    if constexpr (Track) energy.boundary_work += power * numerics.dt;
  }
}

void System::compute_forces() {
  with_law(material, [this](const auto& law) {
    if (numerics.track_energy)
      compute_forces_with<true>(law);
    else
      compute_forces_with<false>(law);
  });
}

void System::set_wall_kinematics() {
  Particles& p = particles;
  for (const Wall& wall : walls.list) {
    for (uint32_t i : wall.pebbles) {
      // Pebbles follow the lateral strain of the periodic cell, as their images do.
      p.v[i] = wall.velocity +
               Vec3(cell.strain_rate.x() * p.x[i].x(), cell.strain_rate.y() * p.x[i].y(), 0.0);
      p.w[i].setZero();
    }
  }
}

void System::advance() {
  Particles& p = particles;
  const double dt = numerics.dt;
  set_wall_kinematics();
  for (Wall& wall : walls.list) {
    wall.z += wall.velocity.z() * dt;
    wall.displacement += wall.velocity * dt;
  }
  cell.advance(dt);
  // One expression for the loop and the prediction below, so that both give the same bits.
  auto kicked = [dt](const Vec3& v, const Vec3& f, double inv_mass) -> Vec3 {
    return v + f * (inv_mass * dt);
  };
  auto next_velocity = [&](uint32_t i) -> Vec3 {
    return p.kind[i] == Kind::grain ? kicked(p.v[i], p.force[i], p.inv_mass[i]) : p.v[i];
  };
  // The rebuild check rides on the integration loop (one pass over the particles, not two):
  // its affine motion needs the reference pebbles' positions at the end of this step, which
  // are computed here exactly as the loop will compute them.
  const RebuildBound bound(*this, largest_radius,
                           [&](uint32_t i) -> Vec3 { return p.x[i] + next_velocity(i) * dt; });
  TopTwo largest;
#pragma omp parallel reduction(top_two : largest) if (run_parallel())
  {
    const ThreadShare share = share_of(thread_number(), team_size());
    // Local pointers and a local bound: stores through Vec3 could alias the vectors' own
    // pointers, which the loop then reloaded from memory at every particle.
    const RebuildBound local_bound = bound;
    Vec3* const x = p.x.data();
    Vec3* const v = p.v.data();
    Vec3* const w = p.w.data();
    const Vec3* const force = p.force.data();
    const Vec3* const torque = p.torque.data();
    const Vec3* const x0 = reference_positions.data();
    const double* const inv_mass = p.inv_mass.data();
    const double* const inv_inertia = p.inv_inertia.data();
    const Kind* const kind = p.kind.data();
    for (uint32_t i = share.particle_begin; i < share.particle_end; ++i) {
      // A border particle's lines are also in the other core's cache: asking for them to be
      // written well ahead overlaps the wait for the other copy to be dropped. 64 particles
      // are about 0.3 us ahead, near this host's cache-line trip between its two cores (16
      // ahead left the integration on two threads at 1.3 times one thread's time, 64 at 1.1).
      constexpr uint32_t ahead = 64;
      if (i + ahead < share.particle_end) {
        __builtin_prefetch(x[i + ahead].data(), 1);
        __builtin_prefetch(v[i + ahead].data(), 1);
        __builtin_prefetch(w[i + ahead].data(), 1);
      }
      if (kind[i] == Kind::grain) {
        v[i] = kicked(v[i], force[i], inv_mass[i]);
        w[i] += torque[i] * (inv_inertia[i] * dt);
      }
      x[i] += v[i] * dt;
      largest.add(local_bound.squared_leftover(x[i], x0[i]));
    }
  }
  time += dt;
  ++step;
  if (bound.exceeded(largest, numerics.skin)) {
    rebuild();
    hold_step_to_sliding_dashpots();
  }
}

void System::hold_step_to_sliding_dashpots() {
  if (!(numerics.sliding_dashpot_fraction > 0.0) || !material.has_dashpots()) return;
  const double limit = numerics.sliding_dashpot_fraction * sliding_dashpot_step_limit(*this);
  if (numerics.dt > limit) {
    numerics.dt = limit;
    ++numerics.step_cuts;
  }
}

double System::centre_z() const {
  if (walls.present()) return 0.5 * (walls.bottom().z + walls.top().z);
  return 0.5 * cell.lengths.z();
}

void System::add_affine_velocity(const Vec3& rate_change, double shear_change) {
  Particles& p = particles;
  const Vec3 centre(0.5 * cell.lengths.x(), 0.5 * cell.lengths.y(), centre_z());
  for (size_t i = 0; i < p.size(); ++i) {
    if (p.kind[i] != Kind::grain) continue;
    const Vec3 r = p.x[i] - centre;
    Vec3 kick = rate_change.cwiseProduct(r);
    kick.x() += shear_change * r.z();
    // The boundaries impose this motion, so its kinetic energy is their work, as for a grain
    // crossing a moving image. Unbooked, it reads as created energy in a gas, whose whole
    // energy it can be. The kinetic energy is that of the full-step velocity.
    const Vec3 full_step = p.v[i] + 0.5 * numerics.dt * p.force[i] * p.inv_mass[i];
    energy.boundary_work +=
        0.5 / p.inv_mass[i] * ((full_step + kick).squaredNorm() - full_step.squaredNorm());
    p.v[i] += kick;
  }
  // The kick is an imposed change of velocity, not the work of a force: each contact's own
  // momentum (ContactHistory::own_momentum) moves with it, or the normal dashpot would read the
  // jump as an acceleration by the other contacts and act on half of it again. Across a pair,
  // image or wall pebble included, the field changes the normal rate by n . G l.
  for (size_t c = 0; c < pairs.size(); ++c) {
    if (!pairs.active(c)) continue;
    const Vec3 l = p.x[pairs.p2[c]] + cell.image_shift(pairs.image[c]) - p.x[pairs.p1[c]];
    Vec3 change = rate_change.cwiseProduct(l);
    change.x() += shear_change * l.z();
    const double sqrt_mass = pairs.constants.sqrt_effective_mass[c];
    pairs.own_momentum[c] += sqrt_mass * sqrt_mass * pairs.normal[c].dot(change);
  }
}

double System::volume() const {
  if (walls.present()) return cell.lengths.x() * cell.lengths.y() * walls.gap();
  return cell.volume();
}

double System::grain_volume() const {
  double v = 0.0;
  for (size_t i = 0; i < particles.size(); ++i)
    if (particles.kind[i] == Kind::grain) v += std::pow(particles.radius[i], 3);
  return v * 4.0 / 3.0 * std::numbers::pi;
}

}  // namespace dem
