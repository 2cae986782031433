#pragma once
// What a stage leaves in its checkpoint for the stages after it (the checkpoint's
// /cell/controller, JSON), typed: a stage reads it once from its input and writes it once with
// its output. Keys the record does not know are carried forward unchanged.
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace dem::pipeline {

// The dt_factor and density scaling that a state's time step was set with: a stage given the
// same keeps the step, so that a stage split into two runs steps exactly as one.
struct StepBasis {
  double dt_factor = 0.0;
  double density_scaling = 1.0;
  bool operator==(const StepBasis&) const = default;
};

struct CarriedState {
  std::optional<double> strain_reference_m;  // boundary shear displacement at gamma_zx = 0 (m)
  std::optional<double> p0_pa;       // target p' of the last (re)consolidation (Pa), key "p0"
  std::optional<double> void_ratio;  // at the end of that (re)consolidation
  // Its states at consolidation.record_pressures, keyed by the pressure in Pa (null: none).
  nlohmann::json recorded_pressures;
  std::optional<double> residual_strain;  // gamma_zx at the end of the last shear (fraction)
  std::optional<StepBasis> dt_basis;
  nlohmann::json other = nlohmann::json::object();  // keys of no field above, as read
};

// Throws std::runtime_error naming `where` and the key when a known key has the wrong type.
CarriedState carried_state_from(const nlohmann::json& controller, const std::string& where);
// The JSON of the record: its fields that are set, and the other keys.
nlohmann::json carried_state_json(const CarriedState& state);

}  // namespace dem::pipeline
