// The force loop: the contact law on batches of pairs in vector lanes, the per-particle sums
// and the energy ledger's per-step terms.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "batch_contact_kernel.hpp"
#include "batch_memory.hpp"
#include "dem/system.hpp"
#include "system_internal.hpp"

namespace dem {

using namespace system_internal;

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
// act). The steps are lambdas over this function's locals: as free functions over a struct of
// the same values the kernel ran 6 % slower (docs/performance.md).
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
  // The steps of one batch, in the order evaluate_batch takes them.
  // What the law reads of a batch besides its head: the velocities and the stored history.
  auto gather_input = [&](const Head& h, vi pair, bool full, Input& in)
      __attribute__((always_inline)) {
    const uint32_t g = static_cast<uint32_t>(pair[0]);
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
  };
  auto put = [&](Vec3Columns & column, vi pair, const V3& a, int count, bool full)
      __attribute__((always_inline)) {
    store_column(column.x.data(), pair, a.x, count, full);
    store_column(column.y.data(), pair, a.y, count, full);
    store_column(column.z.data(), pair, a.z, count, full);
  };
  // The history the law carries to the next step (a released pair keeps none), the force on
  // 2 and the normal spring, into the pair columns.
  auto store_pair_columns = [&](vi pair, int count, bool full, const Output& out, vm touch, vm acts,
                                const V3& force) __attribute__((always_inline)) {
    auto kept = [&](const V3& a) __attribute__((always_inline)) {
      return select(acts, a, zero3());
    };
    put(pl.shear_force, pair, kept(out.shear_force), count, full);
    put(pl.rolling_moment, pair, kept(out.rolling_moment), count, full);
    put(pl.normal, pair, kept(out.normal), count, full);
    if constexpr (Law::has_dashpots)
      store_column(pl.own_momentum.data(), pair, out.own_momentum, count, full);
    put(pl.force, pair, force, count, full);
    store_column(pl.normal_spring.data(), pair, select(touch, out.normal_spring, vd{}), count,
                 full);
  };
  // Each end's share of a force on 2 and its two moments, into `shares` (two per crossing
  // pair), for the per-particle pass. Subtracting F and adding -F give the same bits, so
  // particle 1's share is -F.
  auto put_crossing_shares = [&](PairList::Share * shares, vi pair, int count, const V3& f,
                                 const V3& m1, const V3& m2) __attribute__((always_inline)) {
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
  // The flags each pair starts its next step with: released, or touching (active) and
  // whether it slides and rolls.
  auto store_flags = [&](vi pair, int count, bool full, const Output& out, vm touch)
      __attribute__((always_inline)) {
    const vm new_flags = (out.released & int64_t{pair_released}) |
                         (touch & ((vm{} + int64_t{pair_active}) | (out.slip & int64_t{pair_slip}) |
                                   (out.rolling_slip & int64_t{pair_rolling_slip})));
    const vb flags = __builtin_convertvector(new_flags, vb);
    if (full)
      std::memcpy(pl.flags.data() + static_cast<uint32_t>(pair[0]), &flags, lanes);
    else
      for (int l = 0; l < count; ++l) pl.flags[pair[l]] = flags[l];
  };
  // An inner batch's loads straight onto its particles, acting lanes in pair order (and the
  // dashpots' part of them where the ledger books it).
  auto add_inner_sums = [&](const Head& h, uint32_t acting, const V3& force, const V3& moment1,
                            const V3& moment2, const V3& damp_force, const V3& damp_moment1,
                            const V3& damp_moment2) __attribute__((always_inline)) {
    const LaneQuads f(force), m1(moment1), m2(moment2);
    vq* force_sum = reinterpret_cast<vq*>(inner_force.data());
    vq* torque_sum = reinterpret_cast<vq*>(inner_torque.data());
    auto add_lane = [&](int l, uint32_t a, uint32_t b) __attribute__((always_inline)) {
      force_sum[a] -= f[l];
      torque_sum[a] += m1[l];
      force_sum[b] += f[l];
      torque_sum[b] += m2[l];
    };
    if constexpr (Track && Law::has_dashpots) {
      // In the same pass as the forces: a second pass over the lanes cost 1.2 ns more per
      // contact-step (N20000, one thread).
      const LaneQuads df(damp_force), dm1(damp_moment1), dm2(damp_moment2);
      vq* damp_force_sum = reinterpret_cast<vq*>(inner_damp_force.data());
      vq* damp_torque_sum = reinterpret_cast<vq*>(inner_damp_torque.data());
      for (uint32_t bits = acting; bits; bits &= bits - 1) {
        const int l = __builtin_ctz(bits);
        const uint32_t a = static_cast<uint32_t>(h.i[l]), b = static_cast<uint32_t>(h.j[l]);
        add_lane(l, a, b);
        damp_force_sum[a] -= df[l];
        damp_torque_sum[a] += dm1[l];
        damp_force_sum[b] += df[l];
        damp_torque_sum[b] += dm2[l];
      }
    } else {
      for (uint32_t bits = acting; bits; bits &= bits - 1) {
        const int l = __builtin_ctz(bits);
        add_lane(l, static_cast<uint32_t>(h.i[l]), static_cast<uint32_t>(h.j[l]));
      }
    }
  };
  // The ledger's heat and boundary work of the acting lanes, in pair order: any other
  // separated pair adds nothing, not even a zero.
  auto add_ledger_terms = [&](const Head& h, uint32_t acting, const Output& out, const V3& force)
      __attribute__((always_inline)) {
    // The image moves with the cell: the power it feeds in is -F . v_image (F acts on 2).
    const vd work = select(h.shifted, -dot(force, h.image_velocity) * dt, vd{});
    for (uint32_t bits = acting; bits; bits &= bits - 1) {
      const int l = __builtin_ctz(bits);
      sum.slip += out.slip_heat[l];
      sum.rolling += out.rolling_heat[l];
      sum.damping += out.damping_heat[l];
      sum.work += work[l];
    }
  };
  // One batch through the law, its results stored and added. Returns how many of its lanes
  // act (touching or released).
  auto evaluate_batch = [&](const Head& h, vi pair, int count, bool full)
                            __attribute__((always_inline))
                                ->uint32_t {
    Input in;
    gather_input(h, pair, full, in);
    Output out;
    evaluate<Law::has_rolling, Law::has_dashpots, Track>(coeff, dt, in, out);
    // A released pair acts once more, along n, and keeps no history.
    const vm touch = h.touch;
    const vm acts = touch | out.released;
    auto kept = [&](const V3& a) __attribute__((always_inline)) {
      return select(acts, a, zero3());
    };
    const V3 force = kept(out.force), moment1 = kept(out.moment1), moment2 = kept(out.moment2);
    constexpr bool ledger_dashpots = Track && Law::has_dashpots;
    V3 damp_force, damp_moment1, damp_moment2;
    if constexpr (ledger_dashpots) {
      damp_force = kept(out.damp_force);
      damp_moment1 = kept(out.damp_moment1);
      damp_moment2 = kept(out.damp_moment2);
    }
    store_pair_columns(pair, count, full, out, touch, acts, force);
    if constexpr (!Inner) {
      put_crossing_shares(pl.share.data(), pair, count, force, moment1, moment2);
      if constexpr (ledger_dashpots)
        put_crossing_shares(damp_share.data(), pair, count, damp_force, damp_moment1, damp_moment2);
    }
    store_flags(pair, count, full, out, touch);
    uint32_t acting = 0;
    for (int l = 0; l < count; ++l) acting |= static_cast<uint32_t>(acts[l] != 0) << l;
    if constexpr (Inner)
      add_inner_sums(h, acting, force, moment1, moment2, damp_force, damp_moment1, damp_moment2);
    if constexpr (Track) add_ledger_terms(h, acting, out, force);
    return static_cast<uint32_t>(__builtin_popcount(acting));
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

  // What the dense batches ahead need is asked for before the hardware prefetchers could:
  // particle 2 is a jump from particle 1 (a crossing pair's is in another block, often in
  // another core's cache), and the two dozen pair columns are more streams than they follow
  // once the pairs no longer fit the last-level cache (docs/performance.md).
  auto prefetch_dense_ahead = [&](uint32_t g) __attribute__((always_inline)) {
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
    const uint32_t ahead = g + column_prefetch_batches * lanes;
    if (ahead >= end) return;
    for (const double* c : std::initializer_list<const double*>{
             k.radius1.data(), k.radius2.data(), k.sqrt_effective_mass.data(),
             k.effective_radius.data(), pl.shear_force.x.data(), pl.shear_force.y.data(),
             pl.shear_force.z.data(), pl.rolling_moment.x.data(), pl.rolling_moment.y.data(),
             pl.rolling_moment.z.data(), pl.normal.x.data(), pl.normal.y.data(), pl.normal.z.data(),
             pl.own_momentum.data()})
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
  };
  // Sparse: the live pairs in pair order, then batches of them. Returns the live pairs.
  auto sweep_sparse = [&]() __attribute__((always_inline)) {
    std::vector<uint32_t>& list = live_scratch[static_cast<size_t>(thread_number())].index;
    list.clear();
    for (uint32_t g = begin; g < end; g += lanes) {
      const int count = static_cast<int>(std::min<uint32_t>(lanes, end - g));
      const Head h = head(consecutive(g, count), count == lanes);
      for (uint32_t bits = live_bits(h, count); bits; bits &= bits - 1)
        list.push_back(g + static_cast<uint32_t>(__builtin_ctz(bits)));
    }
    const uint32_t live_pairs = static_cast<uint32_t>(list.size());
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
    return live_pairs;
  };
  // Dense: every batch, a batch with no live pair skipped. Returns the pairs that act, which
  // stand for the live ones here (a history that ends without a release is rare): the count
  // only chooses the next sweep.
  auto sweep_dense = [&]() __attribute__((always_inline)) {
    uint32_t acting = 0;
    for (uint32_t g = begin; g < end; g += lanes) {
      const int count = static_cast<int>(std::min<uint32_t>(lanes, end - g));
      const bool full = count == lanes;
      const vi pair = consecutive(g, count);
      prefetch_dense_ahead(g);
      const Head h = head(pair, full);
      if (none(h.live)) continue;
      acting += evaluate_batch(h, pair, count, full);
    }
    return acting;
  };

  const uint32_t live_pairs = sparse ? sweep_sparse() : sweep_dense();
  total = sum;
  return live_pairs;
}

namespace {

// A particle's loads: its inner sum plus its shares in slot order (and with the ledger of a
// damped law, their dashpot parts and the rate at which their power changes). Local
// pointers: the stores of the sums could alias the vectors' own pointers.
template <bool LedgerDashpots>
struct ParticleLoadSum {
  const uint32_t* offset;
  const uint32_t* slot;
  const PairList::Share* shares;
  const PaddedSum* inner_f;
  const PaddedSum* inner_t;
  Vec3* force;
  Vec3* torque;
  const PairList::Share* damp_shares;
  const PaddedSum* inner_df;
  const PaddedSum* inner_dt;
  const double* inv_mass;
  const double* inv_inertia;
  double* power_change;
  uint32_t own_begin, own_end;  // the shares this thread wrote

  // Sums particle i's loads onto it. With only_own it gives up (false) at the first share that
  // another thread may still be writing, before reading it: one pass over the slots where a
  // test first and the sum after took two.
  DEM_INLINE bool onto(uint32_t i, bool only_own) const {
    const uint32_t end = offset[i + 1];
    const double* fi = inner_f[i].v;
    const double* ti = inner_t[i].v;
    Vec3 f(fi[0], fi[1], fi[2]), t(ti[0], ti[1], ti[2]);
    if constexpr (LedgerDashpots) {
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
  }
};

}  // namespace

void System::prepare_force_scratch(uint32_t items, bool ledger_dashpots) {
  if (border_particles.size() < static_cast<size_t>(largest_team()))
    border_particles.resize(largest_team());
  if (live_scratch.size() < static_cast<size_t>(largest_team()))
    live_scratch.resize(largest_team());
  // Each block's and chunk's live pairs at its last evaluation choose its way through the
  // pairs this step; after a rebuild, which puts the pairs apart at the blocks' ends, dense.
  if (live_list_version != list_version || item_live.size() != items) {
    item_live.assign(items, UINT32_MAX);
    live_list_version = list_version;
  }
  if (!ledger_dashpots) {
    damp_share_version = UINT64_MAX;
    return;
  }
  if (damp_share_version != list_version || damp_share.size() != pairs.share.size()) {
    damp_share.assign(pairs.share.size(), PairList::Share{Vec3::Zero(), Vec3::Zero()});
    damp_share_version = list_version;
  }
  inner_damp_force.resize(particles.size());
  inner_damp_torque.resize(particles.size());
  damp_power_change.resize(particles.size());
}

bool System::sweeps_sparse(uint32_t item, uint32_t pairs_in_item) const {
  if (pair_sweep != PairSweep::by_live_share) return pair_sweep == PairSweep::sparse;
  return item_live[item] != UINT32_MAX &&
         static_cast<double>(item_live[item]) < sparse_live_share * pairs_in_item;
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
  constexpr bool ledger_dashpots = Track && Law::has_dashpots;
  prepare_force_scratch(blocks + chunks, ledger_dashpots);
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
      item_live[b] =
          evaluate_pairs<Track, true>(law, pb, pe, item_energy[b], sweeps_sparse(b, pe - pb));
    }
    // Pairs across blocks: results per pair, by the thread owning particle 1's block, which
    // holds that end's data in its cache (chunks dealt to whichever thread was free cost 2.3
    // times the processor time on two threads as on one) ...
    for (uint32_t c = share.chunk_begin; c < share.chunk_end; ++c) {
      const uint32_t begin = first + c * crossing_chunk;
      const uint32_t end = std::min(m, begin + crossing_chunk);
      item_live[blocks + c] = evaluate_pairs<Track, false>(law, begin, end, item_energy[blocks + c],
                                                           sweeps_sparse(blocks + c, end - begin));
    }
    // ... then added per particle in pair order, by the thread that owns the particle: at
    // once where the thread evaluated all of the particle's pairs itself, after the barrier
    // where the other threads have a share in it. The work done before the barrier evens out
    // the threads' waits there (one core is often the slower at the pairs, the other at the
    // sums), and the order of every sum stays as it was.
    const ParticleLoadSum<ledger_dashpots> sum{pl.offset.data(),
                                               pl.slot.data(),
                                               pl.share.data(),
                                               inner_force.data(),
                                               inner_torque.data(),
                                               p.force.data(),
                                               p.torque.data(),
                                               damp_share.data(),
                                               inner_damp_force.data(),
                                               inner_damp_torque.data(),
                                               p.inv_mass.data(),
                                               p.inv_inertia.data(),
                                               damp_power_change.data(),
                                               2 * share.chunk_begin * crossing_chunk,
                                               2 * share.chunk_end * crossing_chunk};
    std::vector<uint32_t>& shared = border_particles[thread].index;
    shared.clear();
    for (uint32_t i = share.particle_begin; i < share.particle_end; ++i)
      if (!sum.onto(i, true)) shared.push_back(i);
    if (team_size() == planned_team && planned_team > 1) {
      // The work before the barrier is where a slow core keeps the other waiting.
      const std::chrono::duration<double> busy = std::chrono::steady_clock::now() - started;
      thread_speeds.record(thread, thread_plan_pairs[static_cast<size_t>(thread)], busy.count());
      if (thread == 0) timed = true;
    }
#pragma omp barrier
    for (uint32_t i : shared) sum.onto(i, false);
  }
  if (timed) speeds_changed |= thread_speeds.end_step();
  if constexpr (Track) book_pair_energy(item_energy);
  if constexpr (ledger_dashpots) book_dashpot_power_change();
  sum_wall_loads(Track);
}

void System::book_pair_energy(const std::vector<PairEnergySum>& item_energy) {
  PairEnergySum total;
  for (const PairEnergySum& e : item_energy) total.add(e);
  energy.slip += total.slip;
  energy.rolling_slip += total.rolling;
  energy.damping += total.damping;
  energy.boundary_work += total.work;
}

void System::book_dashpot_power_change() {
  // The pairs booked the dashpots' work at the velocities the forces were computed from, half
  // a step old; the leap-frog's energy moves at the velocities of this step's instant,
  // v + (dt/2) F/m and w + (dt/2) T/I, and the difference is, summed over the particles,
  // (dt/2) (F_d . F / m + M_d . T / I) dt. Without it the ledger would over-book the heat of a
  // strong dashpot by a part lambda dt / 2 of it, lambda the rate at which the dashpots damp
  // the particle. Added in particle order, whatever the threads.
  double change = 0.0;
  for (size_t i = 0; i < particles.size(); ++i) change += damp_power_change[i];
  energy.damping -= 0.5 * numerics.dt * numerics.dt * change;
}

void System::sum_wall_loads(bool track_energy) {
  for (Wall& wall : walls.list) {
    Vec3 f = Vec3::Zero();
    double power = 0.0;
    for (uint32_t i : wall.pebbles) {
      f += particles.force[i];
      // The pebbles move as prescribed; the grains push on them with their force.
      power -= particles.force[i].dot(particles.v[i]);
    }
    wall.force_on_wall = f;
    if (track_energy) energy.boundary_work += power * numerics.dt;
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

}  // namespace dem
