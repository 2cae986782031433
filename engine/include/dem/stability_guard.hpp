#pragma once
// Run-time checks that tell a blown-up integration from a result. They read the state and
// never change it; a stage calls them often enough that nothing non-finite reaches a file.
#include <cstdint>
#include <optional>
#include <string>

#include "dem/system.hpp"

namespace dem {

struct GuardLimits {
  // Largest overlap allowed, as a fraction of the smaller radius of the pair.
  double max_overlap_fraction = 0.05;
  // Energy created (kinetic + strain - initial - boundary work + dissipated), as a fraction
  // of the energy scale max(initial + |boundary work|, strain energy): above it the
  // integration is unstable.
  double max_energy_creation = 0.5;
};

// The energy the balance starts from, taken when a stage starts.
struct EnergyBaseline {
  double kinetic_plus_strain = 0.0;  // J
  EnergyLedger ledger;               // the ledger at that moment
};

struct GuardTrip {
  std::string quantity;  // e.g. "non-finite velocity", "overlap", "grain outside walls"
  uint64_t step = 0;
  std::string where;     // "grain 1234", "contact 12-345", "top wall", ...
  double value = 0.0;
  double limit = 0.0;
  std::string message() const;  // one line naming step, where, quantity, value and limit
};

EnergyBaseline energy_baseline(const System& s);
// The first violated check, or nothing when the state is sound. Forces must be current.
std::optional<GuardTrip> check_stability(const System& s, const GuardLimits& limits,
                                         const EnergyBaseline& baseline);

}  // namespace dem
