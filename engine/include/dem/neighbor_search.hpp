#pragma once
// Candidate pairs within a cut-off: linked cells over the periodic cell, with periodic and
// Lees-Edwards images, and the O(N^2) reference it is tested against.
#include <vector>

#include "dem/cell.hpp"
#include "dem/types.hpp"

namespace dem {

struct PairCandidate {
  uint32_t a, b;  // particle indices, a <= b
  Image image;    // b is seen at x_b + H image; for a == b the image is lexicographically > 0
};

// Every pair (a, b, k) with |x_b + H k - x_a| < r_a + r_b + skin, once per unordered pair and
// image, skipping pairs of two wall pebbles. The order depends only on the inputs, not on the
// thread count. Requires each periodic length >= 2 max(r) + skin.
void find_pairs(const std::vector<Vec3>& x, const std::vector<double>& radius,
                const std::vector<Kind>& kind, const Cell& cell, double skin,
                std::vector<PairCandidate>& out);

// The plain all-pairs, all-images search, for tests.
void find_pairs_brute_force(const std::vector<Vec3>& x, const std::vector<double>& radius,
                            const std::vector<Kind>& kind, const Cell& cell, double skin,
                            std::vector<PairCandidate>& out);

}  // namespace dem
