#include "dem/pipeline/configuration/schema.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "config_text.hpp"
#include "dem/pipeline/formats/number_text.hpp"

namespace dem::pipeline {

using nlohmann::json;
using namespace config_text;

namespace {

bool in_range(const KeySpec& spec, double v) {
  if (spec.min && (spec.min_exclusive ? !(v > *spec.min) : !(v >= *spec.min))) return false;
  if (spec.max && (spec.max_exclusive ? !(v < *spec.max) : !(v <= *spec.max))) return false;
  return true;
}

std::string range_problem(std::string_view key, const json& value, const KeySpec& spec) {
  return "key " + in_quotes(key) + " = " + scalar_text(value) + " is out of range: must be " +
         spec.rule_text();
}

std::string type_problem(std::string_view key, std::string_view expected, const json& value) {
  return "key " + in_quotes(key) + " must be " + std::string(expected) + ", got " +
         describe_value(value);
}

// Checks a number (or a number-array element) named key; on success writes the double.
std::string check_number(const KeySpec& spec, std::string_view key, const json& value, json& out) {
  if (!value.is_number()) return type_problem(key, "a number", value);
  const double v = value.get<double>();
  if (!std::isfinite(v))
    return "key " + in_quotes(key) + " = " + scalar_text(value) +
           " is out of range: must be a finite number";
  if (!in_range(spec, v)) return range_problem(key, value, spec);
  out = v;
  return {};
}

std::string check_integer(const KeySpec& spec, std::string_view key, const json& value, json& out) {
  if (!value.is_number()) return type_problem(key, "an integer", value);
  constexpr double two_to_63 = 9223372036854775808.0;
  std::int64_t v = 0;
  if (value.is_number_float()) {
    const double d = value.get<double>();
    if (!std::isfinite(d))
      return "key " + in_quotes(key) + " = " + scalar_text(value) +
             " is out of range: must be a finite integer";
    if (d != std::floor(d)) return type_problem(key, "an integer", value);
    if (!in_range(spec, d)) return range_problem(key, value, spec);
    if (!(d >= -two_to_63 && d < two_to_63))
      return "key " + in_quotes(key) + " = " + scalar_text(value) +
             " is out of range: must fit a 64-bit signed integer";
    v = static_cast<std::int64_t>(d);
  } else if (value.is_number_unsigned()) {
    const std::uint64_t u = value.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
      return "key " + in_quotes(key) + " = " + scalar_text(value) +
             " is out of range: must fit a 64-bit signed integer";
    v = static_cast<std::int64_t>(u);
  } else {
    v = value.get<std::int64_t>();
  }
  if (!in_range(spec, static_cast<double>(v))) return range_problem(key, value, spec);
  out = v;
  return {};
}

std::string check_string(const KeySpec& spec, std::string_view key, const json& value, json& out) {
  if (!value.is_string()) return type_problem(key, "a string", value);
  const auto& s = value.get_ref<const std::string&>();
  if (!spec.allowed.empty() &&
      std::find(spec.allowed.begin(), spec.allowed.end(), s) == spec.allowed.end())
    return "key " + in_quotes(key) + " = " + describe_value(value) + " is out of range: must be " +
           spec.rule_text();
  out = s;
  return {};
}

// Returns an empty string when value fits spec, with the normalised value in out.
std::string check_value(const KeySpec& spec, const json& value, json& out) {
  const std::string& key = spec.key;
  switch (spec.type) {
    case ValueType::number:
      return check_number(spec, key, value, out);
    case ValueType::integer:
      return check_integer(spec, key, value, out);
    case ValueType::boolean:
      if (!value.is_boolean()) return type_problem(key, "a boolean (true or false)", value);
      out = value;
      return {};
    case ValueType::string:
      return check_string(spec, key, value, out);
    case ValueType::object:
      if (!value.is_object()) return type_problem(key, "an object (a section)", value);
      out = json::object();
      return {};
    case ValueType::number_array:
    case ValueType::string_array: {
      const bool numbers = spec.type == ValueType::number_array;
      if (!value.is_array())
        return type_problem(key, numbers ? "an array of numbers" : "an array of strings", value);
      if (spec.length && value.size() != *spec.length)
        return "key " + in_quotes(key) + " must have " + std::to_string(*spec.length) +
               " elements, got " + std::to_string(value.size());
      out = json::array();
      for (std::size_t i = 0; i < value.size(); ++i) {
        const std::string element_key = key + "[" + std::to_string(i) + "]";
        json element;
        std::string problem = numbers ? check_number(spec, element_key, value[i], element)
                                      : check_string(spec, element_key, value[i], element);
        if (!problem.empty()) return problem;
        out.push_back(std::move(element));
      }
      return {};
    }
  }
  return "key " + in_quotes(key) + " has an unknown schema type";
}

}  // namespace

ConfigError::ConfigError(const std::string& message)
    : std::runtime_error(one_printable_line(message)) {}

std::string_view type_name(ValueType type) {
  switch (type) {
    case ValueType::number:
      return "number";
    case ValueType::integer:
      return "integer";
    case ValueType::boolean:
      return "boolean";
    case ValueType::string:
      return "string";
    case ValueType::object:
      return "object";
    case ValueType::number_array:
      return "array of numbers";
    case ValueType::string_array:
      return "array of strings";
  }
  return "unknown";
}

KeySpec& KeySpec::require() {
  required = true;
  return *this;
}
KeySpec& KeySpec::default_to(json value) {
  default_value = std::move(value);
  return *this;
}
KeySpec& KeySpec::greater_than(double bound) {
  min = bound;
  min_exclusive = true;
  return *this;
}
KeySpec& KeySpec::at_least(double bound) {
  min = bound;
  min_exclusive = false;
  return *this;
}
KeySpec& KeySpec::less_than(double bound) {
  max = bound;
  max_exclusive = true;
  return *this;
}
KeySpec& KeySpec::at_most(double bound) {
  max = bound;
  max_exclusive = false;
  return *this;
}
KeySpec& KeySpec::one_of(std::vector<std::string> values) {
  allowed = std::move(values);
  return *this;
}
KeySpec& KeySpec::elements(std::size_t count) {
  length = count;
  return *this;
}

std::string KeySpec::rule_text() const {
  if (!allowed.empty()) {
    std::string text = "one of ";
    for (std::size_t i = 0; i < allowed.size(); ++i) text += (i ? ", '" : "'") + allowed[i] + "'";
    return text;
  }
  if (min && max)
    return std::string("in ") + (min_exclusive ? "(" : "[") + format_number(*min) + ", " +
           format_number(*max) + (max_exclusive ? ")" : "]");
  if (min) return (min_exclusive ? "> " : ">= ") + format_number(*min);
  if (max) return (max_exclusive ? "< " : "<= ") + format_number(*max);
  return {};
}

KeySpec& Schema::add(std::string dotted_key, ValueType type, std::string doc) {
  if (dotted_key.empty() || index_.count(dotted_key))
    throw std::logic_error("schema key '" + dotted_key + "' is empty or declared twice");
  for (const std::string& part : split_dotted(dotted_key))
    if (part.empty()) throw std::logic_error("schema key '" + dotted_key + "' has an empty part");
  const std::string parent = parent_of(dotted_key);
  if (!parent.empty()) {
    const KeySpec* section = find(parent);
    if (!section || section->type != ValueType::object)
      throw std::logic_error("schema key '" + dotted_key + "' needs section '" + parent +
                             "' declared before it");
  }
  KeySpec spec;
  spec.key = std::move(dotted_key);
  spec.type = type;
  spec.doc = std::move(doc);
  index_.emplace(spec.key, keys_.size());
  keys_.push_back(std::move(spec));
  return keys_.back();
}

void Schema::add_rule(std::string doc, CrossRule rule) {
  rule_docs_.push_back(std::move(doc));
  rules_.push_back(std::move(rule));
}

void Schema::describe(std::string title, std::string summary) {
  title_ = std::move(title);
  summary_ = std::move(summary);
}

bool Schema::needed(const KeySpec& spec) const {
  if (spec.required) return true;
  if (spec.type != ValueType::object) return false;
  const std::string prefix = spec.key + ".";
  return std::any_of(keys_.begin(), keys_.end(), [&](const KeySpec& member) {
    return member.required && member.key.starts_with(prefix);
  });
}

const KeySpec* Schema::find(std::string_view dotted_key) const {
  const auto it = index_.find(dotted_key);
  return it == index_.end() ? nullptr : &keys_[it->second];
}

std::optional<std::string> Schema::suggest(std::string_view unknown_key) const {
  constexpr std::size_t max_distance = 2;
  const KeySpec* best = nullptr;
  std::size_t best_distance = max_distance + 1;
  for (const KeySpec& spec : keys_) {
    // "material" is no useful answer to "material.x": the section exists, the member does not.
    if (unknown_key.starts_with(spec.key + ".")) continue;
    const std::size_t longer = std::max(spec.key.size(), unknown_key.size());
    const std::size_t shorter = std::min(spec.key.size(), unknown_key.size());
    if (longer - shorter >= best_distance) continue;  // the distance is at least that
    const std::size_t d = edit_distance(unknown_key, spec.key);
    if (d < best_distance) {
      best_distance = d;
      best = &spec;
    }
  }
  if (best) return best->key;
  // A right key in the wrong section ("specimen.density" for "material.density").
  const std::string leaf = last_segment(unknown_key);
  for (const KeySpec& spec : keys_)
    if (spec.key != unknown_key && last_segment(spec.key) == leaf) return spec.key;
  return std::nullopt;
}

json Schema::check(const KeySpec& spec, const json& value, std::string_view source) const {
  json normalised;
  const std::string problem = check_value(spec, value, normalised);
  if (!problem.empty()) fail(source, problem);
  return normalised;
}

json Schema::resolve(const json& config, std::string_view source) const {
  if (!config.is_object())
    fail(source, "the configuration must be a JSON object, got " + describe_value(config));

  // Unknown keys first: a misspelt required key should be reported as the typo it is.
  std::function<void(const json&, const std::string&)> reject_unknown =
      [&](const json& node, const std::string& prefix) {
        for (auto it = node.begin(); it != node.end(); ++it) {
          const std::string& name = it.key();
          const std::string dotted = prefix.empty() ? name : prefix + "." + name;
          const bool plain_name = !name.empty() && name.find('.') == std::string::npos;
          const KeySpec* spec = plain_name ? find(dotted) : nullptr;
          if (!spec) {
            std::string problem = "unknown key " + in_quotes(dotted);
            if (!plain_name && find(dotted))
              problem += " (write sections as nested objects, not dotted names)";
            else if (auto near = suggest(dotted))
              problem += " (did you mean " + in_quotes(*near) + "?)";
            fail(source, problem);
          }
          if (spec->type == ValueType::object && it->is_object()) reject_unknown(*it, dotted);
        }
      };
  reject_unknown(config, "");

  json resolved = json::object();
  for (const KeySpec& spec : keys_) {
    const std::string parent = parent_of(spec.key);
    // Sections precede their members, so the parent is already resolved (or we threw).
    json& parent_node = parent.empty() ? resolved : *find_path(resolved, parent);
    const std::string leaf = last_segment(spec.key);
    if (const json* given = find_path(config, spec.key)) {
      parent_node[leaf] = check(spec, *given, source);
      continue;
    }
    if (spec.type == ValueType::object) {
      if (spec.required) fail(source, "missing required section " + in_quotes(spec.key));
      for (const KeySpec& member : keys_)
        if (member.required && member.key.starts_with(spec.key + "."))
          fail(source, "missing section " + in_quotes(spec.key) + " (it holds the required key " +
                           in_quotes(member.key) + ")");
      parent_node[leaf] = json::object();
      continue;
    }
    if (spec.required)
      fail(source, "missing required key " + in_quotes(spec.key) + " (" +
                       std::string(type_name(spec.type)) + ": " + spec.doc + ")");
    parent_node[leaf] = check(spec, spec.default_value, std::string(source) + " (default)");
  }
  for (const CrossRule& rule : rules_)
    if (auto problem = rule(resolved)) fail(source, *problem);
  return resolved;
}

}  // namespace dem::pipeline
