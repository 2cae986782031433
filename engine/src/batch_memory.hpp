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
  const vi at = index * 3;
  return {gather(base, at), gather(base + 1, at), gather(base + 2, at)};
}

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

// Stores lanes [0, count) of v at column[first ...].
DEM_INLINE void store_column(double* column, uint32_t first, vd v, int count) {
  if (count == lanes) {
    store(column + first, v);
    return;
  }
  for (int l = 0; l < count; ++l) column[first + l] = v[l];
}

}  // namespace dem::batch
