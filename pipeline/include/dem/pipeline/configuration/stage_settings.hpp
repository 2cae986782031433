#pragma once
// The typed settings of the loading stages. A stage reads the sections it uses from the
// resolved configuration into these once, at the start of its protocol; the loading loop and
// the protocols then take these values and never go back to the JSON.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dem/stability_guard.hpp"

namespace dem::pipeline {

// What every loading loop reads of `numerics`.
struct LoopSettings {
  uint64_t sample_interval = 1;         // steps between two series samples
  uint64_t guard_interval = 1;          // steps between two stability checks
  double max_inertial_number = 0.0;     // the quasi-static limit (dimensionless)
  double energy_closure_warning = 0.0;  // |closure| (fraction of the boundary work) that warns
  dem::GuardLimits limits;              // max_overlap_fraction, max_energy_creation
};
LoopSettings loop_settings(const nlohmann::json& config);

// The rest of `numerics`: how a stage sets up its scene's step, skin, threads and seed.
struct StageNumerics {
  double dt_factor = 0.0;        // dt as a fraction of critical_time_step (dimensionless)
  bool force_dt = false;         // allow dt_factor above 1
  double density_scaling = 1.0;  // factor on every mass and inertia (dimensionless)
  double skin_fraction = 0.0;    // Verlet skin as a fraction of the mean grain diameter
  int64_t threads = 0;           // OpenMP threads (0: every core)
  bool share_cores = false;      // follow the stages running beside this one
  uint64_t seed = 0;             // of the specimen's random placement
};
StageNumerics numerics_settings(const nlohmann::json& config);

// The `specimen` section (dem-specimen's generation).
struct SpecimenSettings {
  size_t n_grains = 0;
  std::vector<double> diameters_m;     // the size classes
  std::vector<double> mass_fractions;  // of each class, summing to 1
  double void_ratio = 0.0;             // target e of the generation
  double aspect = 0.0;                 // height / width between the walls' contact planes
  bool walls = false;                  // rough walls of bonded pebbles at z (else periodic)
  double wall_pebble_diameter_m = 0.0;
  double generation_pressure_pa = 0.0;  // the compression's cap (or target)
  bool to_pressure = false;             // generation_target "pressure" (else the void ratio)
  double generation_mu = 0.0, generation_mu_r = 0.0;  // friction while the packing forms
  double friction_onset_void_ratio = 0.0;  // frictionless down to this e (0: from the start)
  double frictionless_rate_factor = 0.0;   // rate factor of the frictionless phase
  uint64_t relax_steps = 0;                // steps of free relaxation at the end
};
SpecimenSettings specimen_settings(const nlohmann::json& config);

// How a shear stage drives its boundary shear rate: the `rate_mode`, `strain_rate`,
// `target_inertial_number` and `rate_floor_pressure` keys of its section (monotonic or cyclic).
struct ShearRateControl {
  bool inertial = false;           // false: always max_rate_per_s ("fixed")
  double max_rate_per_s = 0.0;     // the section's strain_rate (1/s); a cap in the inertial mode
  double target_inertial = 0.0;    // inertial number kept by the inertial mode (dimensionless)
  double floor_pressure_pa = 0.0;  // p' below which the inertial mode stops slowing down (Pa)
};
ShearRateControl shear_rate_control(const nlohmann::json& config, const std::string& section);

// The `cyclic` section (dem-cyclic, and the rate of the branches of dem-shear --to-strain).
struct CyclicSettings {
  bool strain_control = false;    // cyclic.control "strain" (else "stress")
  double csr = 0.0;               // tau amplitude / p'0 of the stress mode
  double max_strain = 0.0;        // |gamma| that ends a half-cycle of the stress mode
  double strain_amplitude = 0.0;  // gamma_a of the strain mode
  int64_t cycles = 0;             // full cycles to run
  int64_t samples_per_cycle = 0;  // extra samples per cycle (0: only the sample interval)
  bool stop_at_liquefaction = false;
  // cyclic.end 'residual_strain': after initial liquefaction, end at the first tau = 0 after a
  // reversal at -tau_amp where gamma <= end_strain, or after max_cycles cycles.
  bool end_on_residual_strain = false;
  double end_strain = 0.0;  // fraction, negative
  int64_t max_cycles = 0;   // count
  ShearRateControl rate;    // before initial liquefaction
  // From initial liquefaction on, and in the branch shears from [a]: cyclic.strain_rate, or
  // cyclic.liquefied_strain_rate where that is set (then also the inertial mode's cap).
  ShearRateControl liquefied_rate;
  bool liquefied_rate_set = false;  // cyclic.liquefied_strain_rate > 0
};
CyclicSettings cyclic_settings(const nlohmann::json& config);

// The `monotonic` section (dem-shear --monotonic).
struct MonotonicSettings {
  double max_strain = 0.0;  // |gamma| at which the shear stops
  ShearRateControl rate;
};
MonotonicSettings monotonic_settings(const nlohmann::json& config);

// A stress-servo section: `consolidation` or `reconsolidation` (dem-consolidate; the
// specimen's generation hold uses `consolidation`'s servo keys).
struct ServoSettings {
  double p_target_pa = 0.0;
  double tolerance = 0.0;  // relative stress error that counts as settled
  double max_strain_rate_per_s = 0.0;
  double gain = 0.0;
  double unbalanced_ratio = 0.0;  // equilibrium criterion
  uint64_t hold_steps = 0;        // steps settled before the equilibrium check
  uint64_t max_steps = 0;
  bool zero_shear_stress = false;  // also shear the walls until tau_zx = 0
  std::vector<double> record_pressures_pa;
};
ServoSettings servo_settings(const nlohmann::json& config, const std::string& section);
// Throws std::invalid_argument, naming the settings, where the servo of `section` could never
// reach its equilibrium criterion: a law with no dashpot that acts (beta_n = beta_s = 0, or
// beta_n = 0 with the shear dashpot cut while sliding and `friction_key`, the friction in
// effect, 0).
void require_reachable_equilibrium(const nlohmann::json& config, const std::string& section,
                                   const std::string& friction_key);

}  // namespace dem::pipeline
