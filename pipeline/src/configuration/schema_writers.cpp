// Schema::reference (Markdown) and Schema::json_schema (JSON Schema 2020-12).
#include "dem/pipeline/configuration/schema.hpp"

#include <cctype>
#include <cmath>
#include <limits>
#include <sstream>

#include "config_text.hpp"
#include "dem/pipeline/formats/number_text.hpp"

namespace dem::pipeline {

using nlohmann::json;
using namespace config_text;

namespace {

// Markdown text from a doc: a pipe ("|gamma_zx|") would end a table cell, and "<name>" would
// be taken for an HTML tag and vanish ("p' < 0.05" and "<=" are safe and stay as written).
std::string markdown_text(const std::string& text) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    const char next = i + 1 < text.size() ? text[i + 1] : ' ';
    const bool opens_tag = c == '<' && (std::isalpha(static_cast<unsigned char>(next)) ||
                                        next == '/' || next == '!' || next == '?');
    if (c == '|' || opens_tag) out += '\\';
    out += c;
  }
  return out;
}

// "array of 3 numbers" rather than "array of numbers, 3 elements" in a separate column.
std::string reference_type(const KeySpec& spec) {
  const bool numbers = spec.type == ValueType::number_array;
  switch (spec.type) {
    case ValueType::object:
      return "section";
    case ValueType::number_array:
    case ValueType::string_array:
      if (spec.length)
        return std::string("array of ")
            .append(std::to_string(*spec.length))
            .append(numbers ? " numbers" : " strings");
      return std::string(type_name(spec.type));
    default:
      return std::string(type_name(spec.type));
  }
}

// A resolved default as a user writes it in the file: shortest round-trip numbers (0.00014,
// not 0.00014000000000000001), strings in quotes.
std::string default_text(const json& value) {
  if (value.is_number_float()) return format_number(value.get<double>());
  if (value.is_array()) {
    std::string text = "[";
    for (std::size_t i = 0; i < value.size(); ++i) {
      if (i) text += ", ";
      text += default_text(value[i]);
    }
    return text + "]";
  }
  return value.dump();
}

// Bounds that are whole numbers are written as integers ("exclusiveMinimum": 0, not 0.0).
json bound_value(double bound) {
  constexpr double largest_exact_integer = 9007199254740992.0;  // 2^53
  if (bound == std::floor(bound) && std::abs(bound) <= largest_exact_integer)
    return static_cast<std::int64_t>(bound);
  return bound;
}

// The range of a number, an integer or a number-array element, as JSON Schema keywords.
void add_range(const KeySpec& spec, bool integer, json& node) {
  if (spec.min) node[spec.min_exclusive ? "exclusiveMinimum" : "minimum"] = bound_value(*spec.min);
  if (spec.max) node[spec.max_exclusive ? "exclusiveMaximum" : "maximum"] = bound_value(*spec.max);
  if (!integer) return;
  // resolve() stores integers as int64 and refuses any it cannot hold.
  constexpr double two_to_63 = 9223372036854775808.0;
  if (!spec.min || *spec.min < -two_to_63)
    node["minimum"] = std::numeric_limits<std::int64_t>::min();
  if (!spec.max || *spec.max >= two_to_63)
    node["maximum"] = std::numeric_limits<std::int64_t>::max();
}

// The type and rule of one scalar value (a key, or an element of an array key).
json scalar_schema(const KeySpec& spec, ValueType type) {
  json node = json::object();
  switch (type) {
    case ValueType::number:
    case ValueType::integer:
      node["type"] = type == ValueType::number ? "number" : "integer";
      add_range(spec, type == ValueType::integer, node);
      break;
    case ValueType::boolean:
      node["type"] = "boolean";
      break;
    case ValueType::string:
      node["type"] = "string";
      if (!spec.allowed.empty()) node["enum"] = spec.allowed;
      break;
    default:
      throw std::logic_error("schema key '" + spec.key + "' is no scalar");
  }
  return node;
}

// The JSON Schema of section (the root for ""), its members' schemas nested inside.
json section_schema(const Schema& schema, const std::string& section) {
  json node = {{"type", "object"}, {"additionalProperties", false}};
  json properties = json::object();
  json required = json::array();
  for (const KeySpec& spec : schema.keys()) {
    if (parent_of(spec.key) != section) continue;
    json member;
    switch (spec.type) {
      case ValueType::object:
        member = section_schema(schema, spec.key);
        break;
      case ValueType::number_array:
      case ValueType::string_array:
        member = {{"type", "array"},
                  {"items",
                   scalar_schema(spec, spec.type == ValueType::number_array ? ValueType::number
                                                                            : ValueType::string)}};
        if (spec.length) member["minItems"] = member["maxItems"] = *spec.length;
        break;
      default:
        member = scalar_schema(spec, spec.type);
    }
    member["description"] = spec.doc;
    if (schema.needed(spec)) {
      required.push_back(last_segment(spec.key));
    } else if (spec.type == ValueType::object) {
      member["default"] = json::object();
    } else {
      member["default"] = schema.check(spec, spec.default_value, "default of " + spec.key);
    }
    properties[last_segment(spec.key)] = std::move(member);
  }
  node["properties"] = std::move(properties);
  if (!required.empty()) node["required"] = std::move(required);
  return node;
}

}  // namespace

std::string Schema::reference() const {
  std::ostringstream out;
  out << "| key | type | meaning (unit) | default | rule |\n|---|---|---|---|---|\n";
  for (const KeySpec& spec : keys_) {
    std::string fallback;
    if (needed(spec))
      fallback = "required";
    else if (spec.type == ValueType::object)
      fallback = "optional";  // left out, it is {}: every member takes its default
    else
      fallback.append("`")
          .append(default_text(check(spec, spec.default_value, "default of " + spec.key)))
          .append("`");
    out << "| `" << spec.key << "` | " << reference_type(spec) << " | " << markdown_text(spec.doc)
        << " | " << markdown_text(fallback) << " | " << markdown_text(spec.rule_text()) << " |\n";
  }
  if (!rule_docs_.empty()) {
    out << "\nRules across keys, checked on the configuration with its defaults filled in:\n\n";
    for (const std::string& doc : rule_docs_) out << "- " << markdown_text(doc) << "\n";
  }
  return out.str();
}

json Schema::json_schema() const {
  json root = section_schema(*this, "");
  root["$schema"] = "https://json-schema.org/draft/2020-12/schema";
  root["title"] = title_;
  std::string description = summary_;
  if (!rule_docs_.empty()) {
    description += std::string(description.empty() ? "" : " ") +
                   "The stages also check rules across keys that this schema cannot express: ";
    for (std::size_t i = 0; i < rule_docs_.size(); ++i)
      description += (i ? "; " : "") + rule_docs_[i];
    description += ".";
  }
  root["description"] = description;
  return root;
}

}  // namespace dem::pipeline
