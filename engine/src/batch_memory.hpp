#pragma once
// Moving the data of a batch of pairs between memory and the lanes of batch_contact_kernel.hpp:
// contiguous loads and stores for columns of consecutive pairs, gathers for what lives with
// the particles. Values are moved, never rounded or combined, so the bits never depend on how
// data reached or left a lane.
#include <cstdint>
#include <cstring>

#include "batch_contact_kernel.hpp"

#if defined(__AVX512F__) || defined(__AVX2__)
#include <immintrin.h>
#endif

namespace dem::batch {

typedef int32_t vi __attribute__((vector_size(lanes * sizeof(int32_t))));

DEM_INLINE vd load(const double* a) {
  vd r;
  std::memcpy(&r, a, sizeof r);
  return r;
}
DEM_INLINE void store(double* a, vd v) {
  std::memcpy(a, &v, sizeof v);
}
DEM_INLINE vi load_index(const uint32_t* a) {
  vi r;
  std::memcpy(&r, a, sizeof r);
  return r;
}

// base[index[l]] for every lane l, one lane at a time: where the build has no gather.
template <class Vector, class T>
DEM_INLINE Vector gather_lane_by_lane(const T* base, vi index) {
  Vector r;
  for (int l = 0; l < lanes; ++l) r[l] = static_cast<decltype(r[0] + 0)>(base[index[l]]);
  return r;
}

// base[index[l]] for every lane l. The masked gathers, all lanes on: the plain ones start from
// an undefined register, which GCC warns about.
DEM_INLINE vd gather(const double* base, vi index) {
#if defined(__AVX512F__)
  return (vd)_mm512_mask_i32gather_pd(_mm512_setzero_pd(), 0xFF, (__m256i)index, base, 8);
#elif defined(__AVX2__)
  return (vd)_mm256_mask_i32gather_pd(_mm256_setzero_pd(), base, (__m128i)index,
                                      _mm256_castsi256_pd(_mm256_set1_epi64x(-1)), 8);
#else
  return gather_lane_by_lane<vd>(base, index);
#endif
}
DEM_INLINE vi gather(const int32_t* base, vi index) {
#if defined(__AVX2__) && defined(__AVX512F__)
  return (vi)_mm256_mask_i32gather_epi32(_mm256_setzero_si256(), base, (__m256i)index,
                                         _mm256_set1_epi32(-1), 4);
#elif defined(__AVX2__)
  return (vi)_mm_mask_i32gather_epi32(_mm_setzero_si128(), base, (__m128i)index, _mm_set1_epi32(-1),
                                      4);
#else
  return gather_lane_by_lane<vi>(base, index);
#endif
}
DEM_INLINE vi gather(const uint32_t* base, vi index) {
  return gather_lane_by_lane<vi>(base, index);
}
// The vector at base + 3 index[l] (an array of Vec3).
DEM_INLINE V3 gather3(const double* base, vi index) {
#if defined(__AVX512F__) && defined(__AVX512VL__)
  // Eight loads of one (x, y, z) each, then a transpose: fewer load operations than three
  // gathers of eight. The masked loads never touch the double after a vector's z.
  typedef int64_t vk __attribute__((vector_size(lanes * sizeof(int64_t))));
  auto two = [&](int l) {
    const __m256d first = _mm256_maskz_loadu_pd(0x7, base + 3 * index[l]);
    const __m256d second = _mm256_maskz_loadu_pd(0x7, base + 3 * index[l + 1]);
    return (vd)__builtin_shufflevector(first, second, 0, 1, 2, 3, 4, 5, 6, 7);
  };
  const vd q01 = two(0), q23 = two(2), q45 = two(4), q67 = two(6);
  const vk pick_xy = {0, 4, 8, 12, 1, 5, 9, 13}, pick_z = {2, 6, 10, 14, 3, 7, 11, 15};
  const vd xy_low = __builtin_shuffle(q01, q23, pick_xy);
  const vd xy_high = __builtin_shuffle(q45, q67, pick_xy);
  const vd z_low = __builtin_shuffle(q01, q23, pick_z);
  const vd z_high = __builtin_shuffle(q45, q67, pick_z);
  const vk low_halves = {0, 1, 2, 3, 8, 9, 10, 11}, high_halves = {4, 5, 6, 7, 12, 13, 14, 15};
  return {__builtin_shuffle(xy_low, xy_high, low_halves),
          __builtin_shuffle(xy_low, xy_high, high_halves),
          __builtin_shuffle(z_low, z_high, low_halves)};
#else
  const vi at = index * 3;
  return {gather(base, at), gather(base + 1, at), gather(base + 2, at)};
#endif
}

// One particle's padded sum, (x, y, z, 0): what one lane adds on with one instruction.
typedef double vq __attribute__((vector_size(4 * sizeof(double)), __may_alias__));

// The lanes of a V3 as quads (x, y, z, 0), lane l at quad[l].
struct LaneQuads {
  alignas(64) double quad[lanes][4];
  DEM_INLINE explicit LaneQuads(const V3& a) {
#if defined(__AVX512F__)
    typedef int64_t vk __attribute__((vector_size(lanes * sizeof(int64_t))));
    const vd xy_low = __builtin_shuffle(a.x, a.y, vk{0, 8, 1, 9, 2, 10, 3, 11});
    const vd xy_high = __builtin_shuffle(a.x, a.y, vk{4, 12, 5, 13, 6, 14, 7, 15});
    const vd z0_low = __builtin_shuffle(a.z, vd{}, vk{0, 8, 1, 9, 2, 10, 3, 11});
    const vd z0_high = __builtin_shuffle(a.z, vd{}, vk{4, 12, 5, 13, 6, 14, 7, 15});
    const vk first = {0, 1, 8, 9, 2, 3, 10, 11}, second = {4, 5, 12, 13, 6, 7, 14, 15};
    store(quad[0], __builtin_shuffle(xy_low, z0_low, first));
    store(quad[2], __builtin_shuffle(xy_low, z0_low, second));
    store(quad[4], __builtin_shuffle(xy_high, z0_high, first));
    store(quad[6], __builtin_shuffle(xy_high, z0_high, second));
#else
    for (int l = 0; l < lanes; ++l) {
      quad[l][0] = a.x[l];
      quad[l][1] = a.y[l];
      quad[l][2] = a.z[l];
      quad[l][3] = 0.0;
    }
#endif
  }
  DEM_INLINE vq operator[](int l) const {
    vq r;
    std::memcpy(&r, quad[l], sizeof r);
    return r;
  }
};

// A column of pair values for the batch: loaded at once when the batch is a full run of
// consecutive pairs from `first`, else pair by pair (`pair` repeats the last valid one).
DEM_INLINE vd load_column(const double* column, uint32_t first, vi pair, bool full) {
  return full ? load(column + first) : gather(column, pair);
}

DEM_INLINE vi load_column(const int32_t* column, uint32_t first, vi pair, bool full) {
  if (!full) return gather(column, pair);
  vi r;
  std::memcpy(&r, column + first, sizeof r);
  return r;
}

// Stores lanes [0, count) of v at the pairs of `pair`: at once where the batch is a full run of
// consecutive pairs from pair[0], else pair by pair.
DEM_INLINE void store_column(double* column, vi pair, vd v, int count, bool full) {
  if (full) {
    store(column + pair[0], v);
    return;
  }
  for (int l = 0; l < count; ++l) column[pair[l]] = v[l];
}

}  // namespace dem::batch
