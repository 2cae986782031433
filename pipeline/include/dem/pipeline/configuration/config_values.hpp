#pragma once
// Typed reads of a resolved configuration, and the contact law of its `material` section.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "dem/material.hpp"

namespace dem::pipeline {

// Typed reads of a resolved configuration. A missing key or a wrong type is a ConfigError
// naming the key (it means the configuration was not resolved with the expected schema).
const nlohmann::json& value_at(const nlohmann::json& resolved, std::string_view dotted_key);
double number_at(const nlohmann::json& resolved, std::string_view dotted_key);
std::int64_t integer_at(const nlohmann::json& resolved, std::string_view dotted_key);
bool flag_at(const nlohmann::json& resolved, std::string_view dotted_key);
std::string string_at(const nlohmann::json& resolved, std::string_view dotted_key);
std::vector<double> numbers_at(const nlohmann::json& resolved, std::string_view dotted_key);
std::vector<std::string> strings_at(const nlohmann::json& resolved, std::string_view dotted_key);

// The contact-law coefficients of the `material` section, checked by dem::validate.
dem::Material material_from(const nlohmann::json& resolved);

}  // namespace dem::pipeline
