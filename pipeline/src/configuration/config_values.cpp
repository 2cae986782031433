#include "dem/pipeline/configuration/config_values.hpp"

#include <limits>

#include "config_text.hpp"
#include "dem/pipeline/configuration/schema.hpp"

namespace dem::pipeline {

using nlohmann::json;
using namespace config_text;

namespace {

[[noreturn]] void wrong_accessor(std::string_view key, std::string_view expected,
                                 const json& value) {
  throw ConfigError("configuration key " + in_quotes(key) + " is " + describe_value(value) +
                    ", expected " + std::string(expected));
}

}  // namespace

const json& value_at(const json& resolved, std::string_view dotted_key) {
  const json* value = find_path(resolved, dotted_key);
  if (!value) throw ConfigError("configuration has no key " + in_quotes(dotted_key));
  return *value;
}

double number_at(const json& resolved, std::string_view dotted_key) {
  const json& value = value_at(resolved, dotted_key);
  if (!value.is_number()) wrong_accessor(dotted_key, "a number", value);
  return value.get<double>();
}

std::int64_t integer_at(const json& resolved, std::string_view dotted_key) {
  const json& value = value_at(resolved, dotted_key);
  if (!value.is_number_integer() ||
      (value.is_number_unsigned() &&
       value.get<std::uint64_t>() >
           static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())))
    wrong_accessor(dotted_key, "an integer", value);
  return value.get<std::int64_t>();
}

bool flag_at(const json& resolved, std::string_view dotted_key) {
  const json& value = value_at(resolved, dotted_key);
  if (!value.is_boolean()) wrong_accessor(dotted_key, "a boolean", value);
  return value.get<bool>();
}

std::string string_at(const json& resolved, std::string_view dotted_key) {
  const json& value = value_at(resolved, dotted_key);
  if (!value.is_string()) wrong_accessor(dotted_key, "a string", value);
  return value.get<std::string>();
}

std::vector<double> numbers_at(const json& resolved, std::string_view dotted_key) {
  const json& value = value_at(resolved, dotted_key);
  if (!value.is_array()) wrong_accessor(dotted_key, "an array of numbers", value);
  std::vector<double> out;
  for (const json& element : value) {
    if (!element.is_number()) wrong_accessor(dotted_key, "an array of numbers", value);
    out.push_back(element.get<double>());
  }
  return out;
}

std::vector<std::string> strings_at(const json& resolved, std::string_view dotted_key) {
  const json& value = value_at(resolved, dotted_key);
  if (!value.is_array()) wrong_accessor(dotted_key, "an array of strings", value);
  std::vector<std::string> out;
  for (const json& element : value) {
    if (!element.is_string()) wrong_accessor(dotted_key, "an array of strings", value);
    out.push_back(element.get<std::string>());
  }
  return out;
}

dem::Material material_from(const json& resolved) {
  dem::Material m;
  m.density = number_at(resolved, "material.density");
  m.kn = number_at(resolved, "material.kn");
  m.ks = number_at(resolved, "material.ks");
  m.mu = number_at(resolved, "material.mu");
  m.mu_r = number_at(resolved, "material.mu_r");
  m.beta_n = number_at(resolved, "material.beta_n");
  m.beta_s = number_at(resolved, "material.beta_s");
  const std::int64_t mode = integer_at(resolved, "material.dashpot_mode");
  if (!dem::is_dashpot_mode(mode))
    throw ConfigError("key 'material.dashpot_mode' = " + std::to_string(mode) +
                      " is out of range: must be in [0, 3]");
  m.dashpot_mode = static_cast<dem::DashpotMode>(mode);
  try {
    dem::validate(m);
  } catch (const std::exception& e) {
    throw ConfigError(std::string("material: ") + e.what());
  }
  return m;
}

}  // namespace dem::pipeline
