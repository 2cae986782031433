#pragma once
// `--set dotted.key=JSON`: one value of a configuration replaced, checked against its key.
#include <nlohmann/json.hpp>
#include <string_view>

#include "dem/pipeline/configuration/schema.hpp"

namespace dem::pipeline {

// Applies "dotted.key=JSON" to config: the key must be in the schema and the value must be
// valid JSON of the key's type and range. Errors name the override.
void apply_override(nlohmann::json& config, std::string_view assignment);
void apply_override(nlohmann::json& config, std::string_view assignment, const Schema& schema);

}  // namespace dem::pipeline
