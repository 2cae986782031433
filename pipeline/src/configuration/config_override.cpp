#include "dem/pipeline/configuration/config_override.hpp"

#include "config_text.hpp"
#include "dem/pipeline/configuration/experiment_schema.hpp"
#include "dem/pipeline/configuration/json_text.hpp"

namespace dem::pipeline {

using nlohmann::json;
using namespace config_text;

void apply_override(json& config, std::string_view assignment) {
  apply_override(config, assignment, experiment_schema());
}

void apply_override(json& config, std::string_view assignment, const Schema& schema) {
  const std::string source = "override '" + std::string(assignment) + "'";
  const std::size_t equals = assignment.find('=');
  if (equals == std::string_view::npos)
    fail(source, "expected dotted.key=JSON (for example material.mu=0.5)");
  const std::string key(assignment.substr(0, equals));
  const std::string_view text = assignment.substr(equals + 1);
  const KeySpec* spec = schema.find(key);
  if (!spec) {
    std::string problem = "unknown key " + in_quotes(key);
    if (auto near = schema.suggest(key)) problem += " (did you mean " + in_quotes(*near) + "?)";
    fail(source, problem);
  }
  json value;
  try {
    value = parse_json_text(text, source);
  } catch (const ConfigError& e) {
    std::string hint;
    if (spec->type == ValueType::string || spec->type == ValueType::string_array)
      hint = " (a JSON string needs quotes: " + key + "='\"...\"')";
    throw ConfigError(e.what() + hint);
  }
  // Sections may be replaced whole; their members are checked when the result is resolved.
  schema.check(*spec, value, source);

  if (config.is_null()) config = json::object();
  json* node = &config;
  const std::vector<std::string> parts = split_dotted(key);
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    if (!node->is_object())
      fail(source, "cannot set " + in_quotes(key) + ": the configuration there is " +
                       describe_value(*node) + ", not an object");
    node = &(*node)[parts[i]];
    if (node->is_null()) *node = json::object();
  }
  if (!node->is_object())
    fail(source, "cannot set " + in_quotes(key) + ": " + in_quotes(parent_of(key)) + " is " +
                     describe_value(*node) + ", not an object");
  (*node)[parts.back()] = std::move(value);
}

}  // namespace dem::pipeline
