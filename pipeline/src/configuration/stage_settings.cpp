#include "dem/pipeline/configuration/stage_settings.hpp"

#include <cstdio>
#include <stdexcept>

#include "dem/material.hpp"
#include "dem/pipeline/configuration/config.hpp"

namespace dem::pipeline {

namespace {

uint64_t count_at(const nlohmann::json& config, const std::string& key) {
  return static_cast<uint64_t>(integer_at(config, key));
}

}  // namespace

LoopSettings loop_settings(const nlohmann::json& config) {
  LoopSettings s;
  s.sample_interval = count_at(config, "numerics.sample_interval");
  s.guard_interval = count_at(config, "numerics.guard_interval");
  s.max_inertial_number = number_at(config, "numerics.max_inertial_number");
  s.energy_closure_warning = number_at(config, "numerics.energy_closure_warning");
  s.limits.max_overlap_fraction = number_at(config, "numerics.max_overlap_fraction");
  s.limits.max_energy_creation = number_at(config, "numerics.max_energy_creation");
  return s;
}

StageNumerics numerics_settings(const nlohmann::json& config) {
  StageNumerics s;
  s.dt_factor = number_at(config, "numerics.dt_factor");
  s.force_dt = flag_at(config, "numerics.force_dt");
  s.density_scaling = number_at(config, "numerics.density_scaling");
  s.skin_fraction = number_at(config, "numerics.skin_fraction");
  s.threads = integer_at(config, "numerics.threads");
  s.share_cores = flag_at(config, "numerics.share_cores");
  s.seed = count_at(config, "numerics.seed");
  return s;
}

SpecimenSettings specimen_settings(const nlohmann::json& config) {
  SpecimenSettings s;
  s.n_grains = static_cast<size_t>(integer_at(config, "specimen.n_grains"));
  s.diameters_m = numbers_at(config, "specimen.diameters");
  s.mass_fractions = numbers_at(config, "specimen.mass_fractions");
  s.void_ratio = number_at(config, "specimen.void_ratio");
  s.aspect = number_at(config, "specimen.aspect");
  s.walls = flag_at(config, "specimen.walls");
  s.wall_pebble_diameter_m = number_at(config, "specimen.wall_pebble_diameter");
  s.generation_pressure_pa = number_at(config, "specimen.generation_pressure");
  s.to_pressure = string_at(config, "specimen.generation_target") == "pressure";
  s.generation_mu = number_at(config, "specimen.generation_mu");
  s.generation_mu_r = number_at(config, "specimen.generation_mu_r");
  s.friction_onset_void_ratio = number_at(config, "specimen.friction_onset_void_ratio");
  s.frictionless_rate_factor = number_at(config, "specimen.frictionless_rate_factor");
  s.relax_steps = count_at(config, "specimen.relax_steps");
  return s;
}

ShearRateControl shear_rate_control(const nlohmann::json& config, const std::string& section) {
  ShearRateControl c;
  c.inertial = string_at(config, section + ".rate_mode") == "inertial";
  c.max_rate_per_s = number_at(config, section + ".strain_rate");
  c.target_inertial = number_at(config, section + ".target_inertial_number");
  c.floor_pressure_pa = number_at(config, section + ".rate_floor_pressure");
  return c;
}

CyclicSettings cyclic_settings(const nlohmann::json& config) {
  CyclicSettings s;
  s.strain_control = string_at(config, "cyclic.control") == "strain";
  s.csr = number_at(config, "cyclic.csr");
  s.max_strain = number_at(config, "cyclic.max_strain");
  s.strain_amplitude = number_at(config, "cyclic.strain_amplitude");
  s.cycles = integer_at(config, "cyclic.cycles");
  s.samples_per_cycle = integer_at(config, "cyclic.samples_per_cycle");
  s.stop_at_liquefaction = flag_at(config, "cyclic.stop_at_liquefaction");
  s.end_on_residual_strain = string_at(config, "cyclic.end") == "residual_strain";
  s.end_strain = number_at(config, "cyclic.end_strain");
  s.max_cycles = integer_at(config, "cyclic.max_cycles");
  s.rate = shear_rate_control(config, "cyclic");
  s.liquefied_rate = s.rate;
  const double liquefied = number_at(config, "cyclic.liquefied_strain_rate");
  s.liquefied_rate_set = liquefied > 0.0;
  if (s.liquefied_rate_set) s.liquefied_rate.max_rate_per_s = liquefied;
  return s;
}

MonotonicSettings monotonic_settings(const nlohmann::json& config) {
  return {number_at(config, "monotonic.max_strain"), shear_rate_control(config, "monotonic")};
}

ServoSettings servo_settings(const nlohmann::json& config, const std::string& section) {
  const auto key = [&](const char* k) { return section + "." + k; };
  ServoSettings s;
  s.p_target_pa = number_at(config, key("p_target"));
  s.tolerance = number_at(config, key("tolerance"));
  s.max_strain_rate_per_s = number_at(config, key("max_strain_rate"));
  s.gain = number_at(config, key("gain"));
  s.unbalanced_ratio = number_at(config, key("unbalanced_ratio"));
  s.hold_steps = count_at(config, key("hold_steps"));
  s.max_steps = count_at(config, key("max_steps"));
  s.zero_shear_stress = flag_at(config, key("zero_shear_stress"));
  s.record_pressures_pa = numbers_at(config, key("record_pressures"));
  return s;
}

void require_reachable_equilibrium(const nlohmann::json& config, const std::string& section,
                                   const std::string& friction_key) {
  const double beta_n = number_at(config, "material.beta_n");
  const double beta_s = number_at(config, "material.beta_s");
  const int mode = static_cast<int>(integer_at(config, "material.dashpot_mode"));
  const double mu = number_at(config, friction_key);
  // Without friction every contact slides, and these modes cut the shear dashpot then.
  const bool cut_while_sliding = cuts_shear_dashpot_while_sliding(static_cast<DashpotMode>(mode));
  const bool shear_dashpot_acts = beta_s > 0.0 && (!cut_while_sliding || mu > 0.0);
  if (beta_n > 0.0 || shear_dashpot_acts) return;
  // Sliders dissipate only while they slide; the vibrations of stuck contacts then never
  // decay (fuzz-scenes: k_s/k_n 0.1 held the unbalanced ratio at 7e-3 for 5e7 steps), and a
  // law with no force that dissipates settles only by the integrator's own error (a
  // frictionless generation with beta_n 0 and the shear dashpot cut lost all its kinetic
  // energy unbooked: energy closure 1.0).
  char buf[480];
  if (beta_s > 0.0)
    std::snprintf(buf, sizeof buf,
                  "material.beta_n = 0, and material.beta_s = %g never acts: material.dashpot_mode "
                  "= %d cuts the shear dashpot while a contact slides, and with %s = 0 every "
                  "contact slides, so the servo never meets %s.unbalanced_ratio = %g; give the law "
                  "a normal dashpot (beta_n > 0), dashpot_mode 0 or 1, or friction",
                  beta_s, mode, friction_key.c_str(), section.c_str(),
                  number_at(config, section + ".unbalanced_ratio"));
  else
    std::snprintf(buf, sizeof buf,
                  "material.beta_n = 0 and material.beta_s = 0: no dashpot damps the packing's "
                  "vibrations, so the servo never meets %s.unbalanced_ratio = %g; give the law a "
                  "dashpot (beta_n or beta_s > 0)",
                  section.c_str(), number_at(config, section + ".unbalanced_ratio"));
  throw std::invalid_argument(buf);
}

}  // namespace dem::pipeline
