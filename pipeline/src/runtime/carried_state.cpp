#include "dem/pipeline/runtime/carried_state.hpp"

#include <algorithm>
#include <array>
#include <stdexcept>
#include <string_view>

namespace dem::pipeline {
namespace {

using nlohmann::json;

// The keys of the record's fields; every other key is carried in `other`.
constexpr std::array<std::string_view, 6> known_keys = {
    "strain_reference_m", "p0", "void_ratio", "residual_strain", "recorded_pressures", "dt_basis"};

std::optional<double> number_of(const json& object, const char* key, const std::string& where) {
  if (!object.contains(key)) return std::nullopt;
  const json& value = object[key];
  if (!value.is_number())
    throw std::runtime_error(where + ": controller key " + key + " = " + value.dump() +
                             " is not a number");
  return value.get<double>();
}

}  // namespace

CarriedState carried_state_from(const json& controller, const std::string& where) {
  CarriedState s;
  if (controller.is_null()) return s;
  if (!controller.is_object())
    throw std::runtime_error(where + ": the controller state is not a JSON object");
  s.strain_reference_m = number_of(controller, "strain_reference_m", where);
  s.p0_pa = number_of(controller, "p0", where);
  s.void_ratio = number_of(controller, "void_ratio", where);
  s.residual_strain = number_of(controller, "residual_strain", where);
  if (controller.contains("recorded_pressures"))
    s.recorded_pressures = controller["recorded_pressures"];
  if (controller.contains("dt_basis")) {
    const json& b = controller["dt_basis"];
    const auto factor = b.is_object() ? number_of(b, "dt_factor", where) : std::nullopt;
    const auto scaling = b.is_object() ? number_of(b, "density_scaling", where) : std::nullopt;
    if (!factor || !scaling)
      throw std::runtime_error(where + ": controller key dt_basis = " + b.dump() +
                               " lacks dt_factor or density_scaling");
    s.dt_basis = StepBasis{*factor, *scaling};
  }
  for (const auto& [key, value] : controller.items())
    if (std::find(known_keys.begin(), known_keys.end(), key) == known_keys.end())
      s.other[key] = value;
  return s;
}

json carried_state_json(const CarriedState& s) {
  json out = s.other.is_object() ? s.other : json::object();
  if (s.strain_reference_m) out["strain_reference_m"] = *s.strain_reference_m;
  if (s.p0_pa) out["p0"] = *s.p0_pa;
  if (s.void_ratio) out["void_ratio"] = *s.void_ratio;
  if (s.residual_strain) out["residual_strain"] = *s.residual_strain;
  if (!s.recorded_pressures.is_null()) out["recorded_pressures"] = s.recorded_pressures;
  if (s.dt_basis)
    out["dt_basis"] = {{"dt_factor", s.dt_basis->dt_factor},
                       {"density_scaling", s.dt_basis->density_scaling}};
  return out;
}

}  // namespace dem::pipeline
