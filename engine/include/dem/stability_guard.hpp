#pragma once
// Run-time checks that tell a blown-up integration from a result. They read the state and
// never change it; a stage calls them often enough that nothing non-finite reaches a file.
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "dem/system.hpp"

namespace dem {

struct GuardLimits {
  // Largest overlap allowed, as a fraction of the smaller radius of the pair. The same default
  // as the pipeline's numerics.max_overlap_fraction: at the paper's stiffness a 100 kPa packing
  // overlaps by about 0.1 % of a radius, so half a radius is a contact that has blown up.
  double max_overlap_fraction = 0.5;
  // Energy created (kinetic + strain - initial - boundary work + dissipated), as a fraction
  // of the energy scale max(initial + |boundary work|, strain energy): above it the
  // integration is unstable.
  double max_energy_creation = 0.5;
};

// The energy the balance starts from, taken when a stage starts (with current forces).
struct EnergyBaseline {
  double kinetic_plus_strain = 0.0;  // J
  EnergyLedger ledger;               // the ledger at that moment
  // Where the boundaries were: a boundary that has moved while the ledger recorded no work at
  // all means the work is not being booked, and then no energy balance can be judged.
  Vec3 cell_lengths = Vec3::Zero();     // m
  double shear_offset = 0.0;            // m
  std::vector<Vec3> wall_displacement;  // m, per wall
};

struct GuardTrip {
  std::string quantity;  // e.g. "non-finite velocity", "overlap", "grain outside walls"
  uint64_t step = 0;
  std::string where;  // "grain 1234", "contact 12-345", "top wall", ...
  double value = 0.0;
  // NaN when the only limit is being finite.
  double limit = std::numeric_limits<double>::quiet_NaN();
  std::string detail;           // optional context (energies, stresses), appended after "; "
  std::string message() const;  // one line naming step, where, quantity, value and limit
};

EnergyBaseline energy_baseline(const System& s);
// The first violated check, or nothing when the state is sound. Forces must be current. The
// checks, in order: finite position, velocity, spin, force and torque of every particle; the
// overlap of every active pair; every grain between the walls (and within a cell length of
// the periodic cell); the energy balance, skipped while boundaries move with no work booked.
std::optional<GuardTrip> check_stability(const System& s, const GuardLimits& limits,
                                         const EnergyBaseline& baseline);

}  // namespace dem
