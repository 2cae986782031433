#include "grain_contacts.hpp"

namespace dem::analysis {

GrainContacts grain_contacts(const dem::System& loaded) {
  dem::System system = loaded;
  system.compute_forces();
  const dem::PairList& pairs = system.pairs;
  const dem::Particles& particles = system.particles;
  GrainContacts out;
  out.grains = particles.grain_count();
  for (size_t c = 0; c < pairs.size(); ++c) {
    const dem::ContactHistory history = pairs.history(c);
    if (!history.active || !(pairs.normal_spring[c] > 0.0)) continue;
    if (particles.kind[pairs.p1[c]] != dem::Kind::grain ||
        particles.kind[pairs.p2[c]] != dem::Kind::grain)
      continue;
    out.normals.push_back(history.normal);
    out.normal_forces.push_back(pairs.normal_spring[c]);
  }
  return out;
}

}  // namespace dem::analysis
