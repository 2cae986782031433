// The particles in Morton (Z-order) at each rebuild, so that neighbours sit near in memory.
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

}  // namespace dem
