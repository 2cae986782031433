#include "dem/pipeline/formats/state_hash.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "scenes.hpp"

namespace dem::pipeline {
namespace {

using test::Boundary;
using test::make_scene;

// A scene that has run a little, so that contacts carry history and some grains have wrapped.
System scene_in_motion(Boundary boundary) {
  System s = make_scene(boundary);
  s.run(200);
  return s;
}

// Index of a contact history in the pair list that is active (so stored_contacts() has it).
size_t active_pair(const System& s) {
  for (size_t c = 0; c < s.pairs.size(); ++c)
    if (s.pairs.active(c)) return c;
  ADD_FAILURE() << "the scene has no active contact";
  return 0;
}

double next_up(double value) {
  return std::nextafter(value, INFINITY);
}

TEST(StateHash, IsSixtyFourHexDigitsAndDeterministic) {
  const System s = scene_in_motion(Boundary::walls);
  const std::string hash = state_hash(s);
  EXPECT_EQ(hash.size(), 64u);
  EXPECT_EQ(hash.find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_EQ(state_hash(s), hash);
  const System copy = s;
  EXPECT_EQ(state_hash(copy), hash);
}

TEST(StateHash, ExplicitContactsEqualTheStoredOnes) {
  const System s = scene_in_motion(Boundary::lees_edwards);
  ASSERT_FALSE(s.stored_contacts().empty());
  EXPECT_EQ(state_hash(s, s.stored_contacts()), state_hash(s));
  EXPECT_NE(state_hash(s, {}), state_hash(s));
}

TEST(StateHash, IgnoresDerivedQuantities) {
  System s = scene_in_motion(Boundary::walls);
  const std::string before = state_hash(s);
  // What compute_forces() and System::restore() derive again (not compute_forces() itself:
  // it advances the contact histories, which are state).
  s.particles.force.assign(s.particles.size(), Vec3(1, 2, 3));
  s.particles.torque.assign(s.particles.size(), Vec3(4, 5, 6));
  s.particles.inv_mass.assign(s.particles.size(), 123.0);
  s.particles.inv_inertia.assign(s.particles.size(), 456.0);
  for (size_t c = 0; c < s.pairs.size(); ++c) s.pairs.force.set(c, Vec3(7, 8, 9));
  s.pairs.normal_spring.assign(s.pairs.size(), 1.0);
  s.walls.list[0].force_on_wall = Vec3(1, 1, 1);
  s.rebuild_count += 7;
  EXPECT_EQ(state_hash(s), before);
}

// Each case changes one part of the state by as little as possible: the hash must see it.
struct Mutation {
  const char* what;
  std::function<void(System&)> apply;
};

TEST(StateHash, SeesTheSmallestChangeOfEveryPartOfTheState) {
  const std::vector<Mutation> mutations = {
      {"particle id", [](System& s) { s.particles.id[3] = 999; }},
      {"particle kind", [](System& s) { s.particles.kind[0] = Kind::wall; }},
      {"radius", [](System& s) { s.particles.radius[1] = next_up(s.particles.radius[1]); }},
      {"mass", [](System& s) { s.particles.mass[1] = next_up(s.particles.mass[1]); }},
      {"inertia", [](System& s) { s.particles.inertia[1] = next_up(s.particles.inertia[1]); }},
      {"position", [](System& s) { s.particles.x[5].y() = next_up(s.particles.x[5].y()); }},
      {"velocity", [](System& s) { s.particles.v[5].z() = next_up(s.particles.v[5].z()); }},
      {"spin", [](System& s) { s.particles.w[5].x() = next_up(s.particles.w[5].x()); }},
      {"wraps", [](System& s) { s.particles.wraps[2].x() += 1; }},
      {"reference position",
       [](System& s) { s.reference_positions[4].x() = next_up(s.reference_positions[4].x()); }},
      {"cell length", [](System& s) { s.cell.lengths.x() = next_up(s.cell.lengths.x()); }},
      {"cell periodicity", [](System& s) { s.cell.periodic[1] = false; }},
      {"cell strain rate", [](System& s) { s.cell.strain_rate.z() = 1e-300; }},
      {"Lees-Edwards flag", [](System& s) { s.cell.lees_edwards = !s.cell.lees_edwards; }},
      {"shear offset", [](System& s) { s.cell.shear_offset = next_up(s.cell.shear_offset); }},
      {"shear rate", [](System& s) { s.cell.shear_rate = next_up(s.cell.shear_rate); }},
      {"reference cell",
       [](System& s) { s.reference_cell.lengths.z() = next_up(s.reference_cell.lengths.z()); }},
      {"reference shear offset", [](System& s) { s.reference_cell.shear_offset = -1e-300; }},
      {"wall pebbles",
       [](System& s) { std::swap(s.walls.list[0].pebbles[0], s.walls.list[0].pebbles[1]); }},
      {"wall z", [](System& s) { s.walls.list[1].z = next_up(s.walls.list[1].z); }},
      {"wall pebble radius",
       [](System& s) { s.walls.list[1].pebble_radius = next_up(s.walls.list[1].pebble_radius); }},
      {"wall velocity", [](System& s) { s.walls.list[0].velocity.y() = -0.0; }},
      {"wall displacement",
       [](System& s) {
         s.walls.list[0].displacement.x() = next_up(s.walls.list[0].displacement.x());
       }},
      {"contact shear force",
       [](System& s) {
         std::vector<double>& f = s.pairs.shear_force.x;
         const size_t c = active_pair(s);
         f[c] = next_up(f[c]);
       }},
      {"contact rolling moment",
       [](System& s) {
         std::vector<double>& m = s.pairs.rolling_moment.y;
         const size_t c = active_pair(s);
         m[c] = next_up(m[c]);
       }},
      {"contact normal",
       [](System& s) {
         std::vector<double>& n = s.pairs.normal.z;
         const size_t c = active_pair(s);
         n[c] = next_up(n[c]);
       }},
      {"contact slip flag", [](System& s) { s.pairs.flags[active_pair(s)] ^= pair_slip; }},
      {"contact rolling slip flag",
       [](System& s) { s.pairs.flags[active_pair(s)] ^= pair_rolling_slip; }},
      {"contact deactivated", [](System& s) { s.pairs.flags[active_pair(s)] &= ~pair_active; }},
      {"step", [](System& s) { s.step += 1; }},
      {"time", [](System& s) { s.time = next_up(s.time); }},
      {"dt", [](System& s) { s.numerics.dt = next_up(s.numerics.dt); }},
      {"skin", [](System& s) { s.numerics.skin = next_up(s.numerics.skin); }},
      {"boundary work",
       [](System& s) { s.energy.boundary_work = next_up(s.energy.boundary_work); }},
      {"slip heat", [](System& s) { s.energy.slip = next_up(s.energy.slip); }},
      {"rolling heat", [](System& s) { s.energy.rolling_slip = next_up(s.energy.rolling_slip); }},
      {"damping heat", [](System& s) { s.energy.damping = next_up(s.energy.damping); }},
      {"mass scale", [](System& s) { s.numerics.mass_scale = next_up(s.numerics.mass_scale); }},
      {"density", [](System& s) { s.material.density = next_up(s.material.density); }},
      {"kn", [](System& s) { s.material.kn = next_up(s.material.kn); }},
      {"ks", [](System& s) { s.material.ks = next_up(s.material.ks); }},
      {"mu", [](System& s) { s.material.mu = next_up(s.material.mu); }},
      {"mu_r", [](System& s) { s.material.mu_r = next_up(s.material.mu_r); }},
      {"beta_n", [](System& s) { s.material.beta_n = next_up(s.material.beta_n); }},
      {"beta_s", [](System& s) { s.material.beta_s = next_up(s.material.beta_s); }},
      {"dashpot mode", [](System& s) { s.material.dashpot_mode = DashpotMode::no_tension; }},
  };
  const System original = scene_in_motion(Boundary::walls);
  const std::string original_hash = state_hash(original);
  for (const Mutation& m : mutations) {
    System changed = original;
    m.apply(changed);
    EXPECT_NE(state_hash(changed), original_hash) << "the hash does not see: " << m.what;
  }
}

TEST(StateHash, TellsNegativeFromPositiveZero) {
  System s = make_scene(Boundary::periodic);
  s.particles.w[0].x() = 0.0;
  const std::string positive = state_hash(s);
  s.particles.w[0].x() = -0.0;
  EXPECT_NE(state_hash(s), positive);
}

TEST(StateHash, MovingAWallPebbleListBetweenWallsChangesTheHash) {
  // Sections are delimited by counts: moving an entry from one list to the next must show.
  System s = scene_in_motion(Boundary::walls);
  const std::string before = state_hash(s);
  s.walls.list[1].pebbles.insert(s.walls.list[1].pebbles.begin(), s.walls.list[0].pebbles.back());
  s.walls.list[0].pebbles.pop_back();
  EXPECT_NE(state_hash(s), before);
}

}  // namespace
}  // namespace dem::pipeline
