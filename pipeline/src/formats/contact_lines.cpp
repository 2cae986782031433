#include "dem/pipeline/formats/contact_lines.hpp"

#include <algorithm>
#include <utility>

namespace dem::pipeline {

std::vector<ContactLine> grain_contact_lines(const dem::System& state) {
  dem::System evaluated = state;
  evaluated.compute_forces();
  const dem::PairList& pairs = evaluated.pairs;
  const dem::Particles& particles = evaluated.particles;

  std::vector<std::pair<dem::ContactKey, ContactLine>> keyed;
  for (size_t c = 0; c < pairs.size(); ++c) {
    const dem::ContactHistory history = pairs.history(c);
    // dem::measure()'s test: a NaN force does not count as touching.
    if (!history.active || !(pairs.normal_spring[c] > 0.0)) continue;
    const uint32_t i = pairs.p1[c], j = pairs.p2[c];
    if (!particles.is_grain(i) || !particles.is_grain(j)) continue;
    const dem::Image image = pairs.image[c];
    ContactLine line;
    line.from = particles.x[i];
    line.to = particles.x[j] + evaluated.cell.image_shift(image);
    line.normal_force = pairs.normal_spring[c];
    line.shear_force = history.shear_force.norm();
    line.sliding = history.slip;
    line.rolling_slip = history.rolling_slip;
    line.id1 = particles.id[i];
    line.id2 = particles.id[j];
    keyed.push_back({dem::ContactKey{line.id1, line.id2, image}, line});
  }
  std::sort(keyed.begin(), keyed.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });

  std::vector<ContactLine> lines;
  lines.reserve(keyed.size());
  for (const auto& entry : keyed) lines.push_back(entry.second);
  return lines;
}

}  // namespace dem::pipeline
