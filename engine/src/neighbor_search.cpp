#include "dem/neighbor_search.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace dem {

namespace {

int floor_div(int a, int n) {
  return (a >= 0) ? a / n : -((-a + n - 1) / n);
}

bool image_positive(const Image& k) {
  if (k.x() != 0) return k.x() > 0;
  if (k.y() != 0) return k.y() > 0;
  return k.z() > 0;
}

bool accept(uint32_t a, uint32_t b, const Image& k, const std::vector<Kind>& kind) {
  if (a > b) return false;
  if (a == b && !image_positive(k)) return false;
  return !(kind[a] == Kind::wall && kind[b] == Kind::wall);
}

struct BinGrid {
  int n[3];
  double lo[3], width[3];
  std::vector<uint32_t> start, members;  // counting-sorted particle indices per bin

  int bin_of(double coord, int axis) const {
    const int b = static_cast<int>(std::floor((coord - lo[axis]) / width[axis]));
    return std::clamp(b, 0, n[axis] - 1);
  }
  size_t flat(int bx, int by, int bz) const {
    return (static_cast<size_t>(bz) * n[1] + by) * n[0] + bx;
  }
};

BinGrid make_grid(const std::vector<Vec3>& x, const Cell& cell, double cutoff) {
  BinGrid g;
  for (int a = 0; a < 3; ++a) {
    double lo = 0.0, hi = cell.lengths[a];
    if (!cell.periodic[a]) {
      lo = hi = x.empty() ? 0.0 : x[0][a];
      for (const Vec3& p : x) {
        lo = std::min(lo, p[a]);
        hi = std::max(hi, p[a]);
      }
      hi += 1e-12 * std::max(1.0, std::abs(hi));
    } else if (cell.lengths[a] < cutoff) {
      throw std::invalid_argument("periodic length along axis " + std::to_string(a) + " (" +
                                  std::to_string(cell.lengths[a]) +
                                  " m) is shorter than the neighbour cut-off 2 r_max + skin (" +
                                  std::to_string(cutoff) + " m)");
    }
    const double extent = std::max(hi - lo, 1e-300);
    // Cap the grid so that a sparse, tall non-periodic extent cannot exhaust memory.
    g.n[a] = std::clamp(static_cast<int>(std::floor(extent / cutoff)), 1, 1 << 10);
    g.lo[a] = lo;
    g.width[a] = extent / g.n[a];
  }
  const size_t nbins = static_cast<size_t>(g.n[0]) * g.n[1] * g.n[2];
  std::vector<uint32_t> bin(x.size());
  g.start.assign(nbins + 1, 0);
  for (size_t i = 0; i < x.size(); ++i) {
    bin[i] = static_cast<uint32_t>(
        g.flat(g.bin_of(x[i][0], 0), g.bin_of(x[i][1], 1), g.bin_of(x[i][2], 2)));
    ++g.start[bin[i] + 1];
  }
  for (size_t b = 0; b < nbins; ++b) g.start[b + 1] += g.start[b];
  g.members.resize(x.size());
  std::vector<uint32_t> fill(g.start.begin(), g.start.end() - 1);
  for (size_t i = 0; i < x.size(); ++i) g.members[fill[bin[i]]++] = static_cast<uint32_t>(i);
  return g;
}

void search_from(uint32_t a, const BinGrid& g, const std::vector<Vec3>& x,
                 const std::vector<double>& radius, const std::vector<Kind>& kind, const Cell& cell,
                 double skin, std::vector<PairCandidate>& out) {
  const Vec3& xa = x[a];
  const int home[3] = {g.bin_of(xa[0], 0), g.bin_of(xa[1], 1), g.bin_of(xa[2], 2)};
  const bool le = cell.lees_edwards;
  for (int dz = -1; dz <= 1; ++dz) {
    int bz = home[2] + dz, kz = 0;
    if (cell.periodic[2]) {
      kz = floor_div(bz, g.n[2]);
      bz -= kz * g.n[2];
    } else if (bz < 0 || bz >= g.n[2]) {
      continue;
    }
    if (!cell.periodic[2] && dz != 0 && g.n[2] == 1) continue;
    // Across a Lees-Edwards boundary the image layer is offset in x: search around the
    // bin that x_a falls into in the image's frame.
    const double x_target = xa[0] - ((le && kz != 0) ? kz * cell.shear_offset : 0.0);
    const int bx0 = static_cast<int>(std::floor((x_target - g.lo[0]) / g.width[0]));
    for (int dy = -1; dy <= 1; ++dy) {
      int by = home[1] + dy, ky = 0;
      if (cell.periodic[1]) {
        ky = floor_div(by, g.n[1]);
        by -= ky * g.n[1];
      } else if (by < 0 || by >= g.n[1] || (dy != 0 && g.n[1] == 1)) {
        continue;
      }
      for (int dx = -1; dx <= 1; ++dx) {
        int bx = (cell.periodic[0] ? bx0 : home[0]) + dx, kx = 0;
        if (cell.periodic[0]) {
          kx = floor_div(bx, g.n[0]);
          bx -= kx * g.n[0];
        } else if (bx < 0 || bx >= g.n[0] || (dx != 0 && g.n[0] == 1)) {
          continue;
        }
        const Image k(kx, ky, kz);
        const Vec3 shift = cell.image_shift(k);
        const size_t flat = g.flat(bx, by, bz);
        // Members are in index order and only b >= a is accepted: start at the first such.
        const uint32_t* last = g.members.data() + g.start[flat + 1];
        for (const uint32_t* it = std::lower_bound(g.members.data() + g.start[flat], last, a);
             it != last; ++it) {
          const uint32_t b = *it;
          if (!accept(a, b, k, kind)) continue;
          const double reach = radius[a] + radius[b] + skin;
          if ((x[b] + shift - xa).squaredNorm() < reach * reach) out.push_back({a, b, k});
        }
      }
    }
  }
}

}  // namespace

void find_pairs(const std::vector<Vec3>& x, const std::vector<double>& radius,
                const std::vector<Kind>& kind, const Cell& cell, double skin,
                std::vector<PairCandidate>& out) {
  out.clear();
  if (x.empty()) return;
  const double rmax = *std::max_element(radius.begin(), radius.end());
  const BinGrid grid = make_grid(x, cell, 2.0 * rmax + skin);
  const uint32_t n = static_cast<uint32_t>(x.size());
  int threads = 1;
#ifdef _OPENMP
  threads = omp_get_max_threads();
#endif
  // Contiguous particle ranges per thread, concatenated in range order: the same list for
  // any thread count.
  if (n < 2048) threads = 1;  // thread start-up costs more than a small search
  if (threads == 1) {
    for (uint32_t a = 0; a < n; ++a) search_from(a, grid, x, radius, kind, cell, skin, out);
    return;
  }
  // Each thread's part lives on between searches: fresh buffers of megabytes cost page
  // faults at every rebuild.
  static thread_local std::vector<PairCandidate> part;
  std::vector<size_t> part_size(threads), part_begin(threads + 1, 0);
#pragma omp parallel num_threads(threads)
  {
    // The team may be smaller than asked for (OMP_DYNAMIC, thread limits): split among those
    // that came, so that no particle goes unsearched.
    int t = 0, team = 1;
#ifdef _OPENMP
    t = omp_get_thread_num();
    team = omp_get_num_threads();
#endif
    const uint32_t lo = static_cast<uint32_t>(uint64_t(n) * t / team);
    const uint32_t hi = static_cast<uint32_t>(uint64_t(n) * (t + 1) / team);
    part.clear();
    for (uint32_t a = lo; a < hi; ++a) search_from(a, grid, x, radius, kind, cell, skin, part);
    part_size[t] = part.size();
#pragma omp barrier
#pragma omp single
    {
      for (int k = 0; k < team; ++k) part_begin[k + 1] = part_begin[k] + part_size[k];
      out.resize(part_begin[team]);
    }
    std::copy(part.begin(), part.end(), out.begin() + static_cast<std::ptrdiff_t>(part_begin[t]));
  }
}

void find_pairs_brute_force(const std::vector<Vec3>& x, const std::vector<double>& radius,
                            const std::vector<Kind>& kind, const Cell& cell, double skin,
                            std::vector<PairCandidate>& out) {
  out.clear();
  const int ky_max = cell.periodic[1] ? 2 : 0;
  const int kz_max = cell.periodic[2] ? 2 : 0;
  for (uint32_t a = 0; a < x.size(); ++a) {
    for (uint32_t b = a; b < x.size(); ++b) {
      for (int kz = -kz_max; kz <= kz_max; ++kz) {
        int kx_max = 0;
        if (cell.periodic[0]) {
          const double off = cell.lees_edwards ? std::abs(kz * cell.shear_offset) : 0.0;
          kx_max = 2 + static_cast<int>(std::ceil(off / cell.lengths[0]));
        }
        for (int ky = -ky_max; ky <= ky_max; ++ky) {
          for (int kx = -kx_max; kx <= kx_max; ++kx) {
            const Image k(kx, ky, kz);
            if (!accept(a, b, k, kind)) continue;
            const double reach = radius[a] + radius[b] + skin;
            if ((x[b] + cell.image_shift(k) - x[a]).squaredNorm() < reach * reach)
              out.push_back({a, b, k});
          }
        }
      }
    }
  }
}

}  // namespace dem
