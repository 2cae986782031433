#include "dem/pipeline/config.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "dem/pipeline/number_text.hpp"
#include "dem/time_step.hpp"

namespace dem::pipeline {

using nlohmann::json;

namespace {

// One printable line: stages print the message as their single line on stderr, and a key or
// a parser excerpt from a hostile file may hold newlines or broken UTF-8.
std::string one_printable_line(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (unsigned char c : text) {
    if (c >= 0x20 && c < 0x7f) {
      out.push_back(static_cast<char>(c));
    } else {
      static constexpr char hex[] = "0123456789abcdef";
      out += "\\x";
      out.push_back(hex[c >> 4]);
      out.push_back(hex[c & 0xf]);
    }
  }
  return out.empty() ? std::string("configuration error") : out;
}

// Appends rather than `"'" + std::string(key)`: GCC 12 warns falsely (-Wrestrict) on a
// literal plus a temporary string once inlined.
std::string in_quotes(std::string_view key) {
  std::string quoted;
  quoted.reserve(key.size() + 2);
  quoted += '\'';
  quoted += key;
  quoted += '\'';
  return quoted;
}

// "string \"NaN\"", "number 2.5", "array of 3 elements": never dumps containers, whose depth
// is not ours to trust, and cuts long strings.
std::string describe_value(const json& value) {
  constexpr std::size_t max_chars = 40;
  switch (value.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return value.get<bool>() ? "boolean true" : "boolean false";
    case json::value_t::string: {
      const auto& s = value.get_ref<const std::string&>();
      std::string shown = s.size() > max_chars ? s.substr(0, max_chars) + "..." : s;
      return "string \"" + shown + "\"";
    }
    case json::value_t::number_integer:
      return "integer " + std::to_string(value.get<std::int64_t>());
    case json::value_t::number_unsigned:
      return "integer " + std::to_string(value.get<std::uint64_t>());
    case json::value_t::number_float:
      return "number " + format_number(value.get<double>());
    case json::value_t::array:
      return "array of " + std::to_string(value.size()) + " elements";
    case json::value_t::object:
      return "object";
    default:
      return "binary value";
  }
}

// The value as written in a range message ("= 2.5").
std::string scalar_text(const json& value) {
  if (value.is_number_float()) return format_number(value.get<double>());
  if (value.is_number_unsigned()) return std::to_string(value.get<std::uint64_t>());
  if (value.is_number_integer()) return std::to_string(value.get<std::int64_t>());
  return describe_value(value);
}

std::vector<std::string> split_dotted(std::string_view dotted) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = dotted.find('.', start);
    parts.emplace_back(
        dotted.substr(start, dot == std::string_view::npos ? dotted.npos : dot - start));
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  return parts;
}

std::string parent_of(std::string_view dotted) {
  const std::size_t dot = dotted.rfind('.');
  return dot == std::string_view::npos ? std::string() : std::string(dotted.substr(0, dot));
}

std::string last_segment(std::string_view dotted) {
  const std::size_t dot = dotted.rfind('.');
  return std::string(dot == std::string_view::npos ? dotted : dotted.substr(dot + 1));
}

// The member at a dotted path, or nullptr if any level is missing or not an object.
template <class Json>
Json* find_path(Json& root, std::string_view dotted) {
  Json* node = &root;
  for (const std::string& part : split_dotted(dotted)) {
    if (!node->is_object()) return nullptr;
    const auto it = node->find(part);
    if (it == node->end()) return nullptr;
    node = &*it;
  }
  return node;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
      diagonal = above;
    }
  }
  return row[b.size()];
}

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

[[noreturn]] void fail(std::string_view source, const std::string& problem) {
  throw ConfigError(std::string(source) + ": " + problem);
}

// Refuses deep nesting before nlohmann builds the tree: its parser is iterative, but dump()
// and our walk recurse. Tracks strings the way the JSON lexer does, so brackets inside
// strings do not count; on malformed text the parser reports its own error instead.
void check_nesting(std::string_view text, std::string_view source) {
  int depth = 0;
  bool in_string = false, escaped = false;
  std::size_t line = 1, line_start = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      line_start = i + 1;
    }
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        fail(std::string(source) + ":" + std::to_string(line) + ":" +
                 std::to_string(i - line_start + 1),
             "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

// nlohmann reports the count of bytes read up to and including the offending one.
std::pair<std::size_t, std::size_t> line_and_column(std::string_view text, std::size_t byte) {
  const std::size_t offending = std::min(byte > 0 ? byte - 1 : 0, text.size());
  std::size_t line = 1, line_start = 0;
  for (std::size_t i = 0; i < offending; ++i)
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  return {line, offending - line_start + 1};
}

// "[json.exception.parse_error.101] parse error at line 1, column 2: syntax error ..." ->
// "syntax error ...": we give our own position, computed from the byte offset.
std::string parser_reason(const std::string& what) {
  const std::size_t bracket = what.find(']');
  const std::size_t colon = what.find(": ", bracket == std::string::npos ? 0 : bracket);
  std::string reason = colon != std::string::npos     ? what.substr(colon + 2)
                       : bracket != std::string::npos ? what.substr(bracket + 1)
                                                      : what;
  reason.erase(0, reason.find_first_not_of(' '));
  return reason;
}

void add_consolidation_section(Schema& s, const std::string& section, const std::string& doc,
                               bool zero_shear_stress) {
  s.add(section, ValueType::object, doc);
  s.add(section + ".p_target", ValueType::number, "target mean stress p (Pa)")
      .greater_than(0)
      .default_to(1e5);
  s.add(section + ".tolerance", ValueType::number,
        "relative tolerance |sigma_ii/p_target - 1| that every axis must reach (dimensionless)")
      .greater_than(0)
      .default_to(5e-3);
  s.add(section + ".max_strain_rate", ValueType::number,
        "largest servo strain rate of a cell axis or the wall gap (1/s)")
      .greater_than(0)
      .default_to(1.0);
  s.add(section + ".gain", ValueType::number,
        "servo gain alpha: fraction of the stress error corrected per control step "
        "(dimensionless)")
      .greater_than(0)
      .at_most(1)
      .default_to(0.3);
  s.add(section + ".unbalanced_ratio", ValueType::number,
        "equilibrium criterion: mean unbalanced force / mean contact force (dimensionless)")
      .greater_than(0)
      .default_to(1e-4);
  s.add(section + ".hold_steps", ValueType::integer,
        "steps the stress and equilibrium criteria must hold before the stage ends (steps)")
      .at_least(0)
      .default_to(2000);
  s.add(section + ".max_steps", ValueType::integer,
        "safety stop: the stage fails after this many steps (steps)")
      .at_least(1)
      .default_to(50000000);
  s.add(section + ".record_pressures", ValueType::number_array,
        "mean stresses passed on the way to p_target at which the state is recorded (Pa)")
      .greater_than(0)
      .default_to(json::array({50000.0, 100000.0}));
  s.add(section + ".zero_shear_stress", ValueType::boolean,
        "true: the servo also shears the walls in x until |tau_zx| is within tolerance times "
        "p_target, an isotropic stress state; false: the walls hold their shear offset and "
        "tau_zx stays what the input state carries (boolean)")
      .default_to(zero_shear_stress);
}

// The shear-rate control of a constant-volume shear section (monotonic, cyclic), read by
// shear_rate_control() in stage_settings.cpp.
void add_rate_control_keys(Schema& s, const std::string& section) {
  s.add(section + ".rate_mode", ValueType::string,
        "how the shear rate is set (text): 'fixed' at strain_rate; 'inertial' every "
        "numerics.sample_interval steps from the sampled p' so that the inertial number "
        "I = rate d sqrt(rho/max(p', rate_floor_pressure)) (d the mean grain diameter, rho the "
        "scaled density) stays at target_inertial_number, never above strain_rate")
      .one_of({"fixed", "inertial"})
      .default_to("fixed");
  s.add(section + ".target_inertial_number", ValueType::number,
        "inertial number kept by rate_mode 'inertial'; at most numerics.max_inertial_number "
        "(dimensionless)")
      .greater_than(0)
      .default_to(1e-4);
  s.add(section + ".rate_floor_pressure", ValueType::number,
        "floor on p' in rate_mode 'inertial': below it the rate stays at the rate for this p', "
        "so a liquefied specimen is still sheared (Pa)")
      .greater_than(0)
      .default_to(1e3);
}

// Branch names end up in file names (recon_<name>.h5), so they are kept to a safe alphabet.
bool is_file_name_safe(const std::string& name) {
  if (name.empty()) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
           c == '-';
  });
}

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

[[noreturn]] void wrong_accessor(std::string_view key, std::string_view expected,
                                 const json& value) {
  throw ConfigError("configuration key " + in_quotes(key) + " is " + describe_value(value) +
                    ", expected " + std::string(expected));
}

Schema build_experiment_schema() {
  Schema s;
  s.describe("DEM experiment configuration",
             "One experiment of the DEM pipeline, read by dem-specimen, dem-consolidate, "
             "dem-cyclic, dem-shear and dem-run: every quantity in SI units (each key's "
             "description gives its unit in parentheses), unknown keys refused.");
  const dem::Material paper;  // the paper's Table 1 values are the defaults
  s.add("name", ValueType::string, "experiment name, used for runs/<name>/ (text)").require();

  s.add("material", ValueType::object, "contact-law coefficients (rolling-resistance linear)")
      .require();
  s.add("material.density", ValueType::number, "grain density (kg/m^3)")
      .greater_than(0)
      .default_to(paper.density);
  s.add("material.kn", ValueType::number, "normal contact stiffness k_n (N/m)")
      .greater_than(0)
      .default_to(paper.kn);
  s.add("material.ks", ValueType::number, "shear contact stiffness k_s (N/m)")
      .at_least(0)
      .default_to(paper.ks);
  s.add("material.mu", ValueType::number, "sliding friction coefficient (dimensionless)")
      .at_least(0)
      .default_to(paper.mu);
  s.add("material.mu_r", ValueType::number,
        "rolling friction coefficient, 0 switches rolling resistance off (dimensionless)")
      .at_least(0)
      .default_to(paper.mu_r);
  s.add("material.beta_n", ValueType::number, "normal critical damping ratio (dimensionless)")
      .at_least(0)
      .less_than(1)
      .default_to(paper.beta_n);
  s.add("material.beta_s", ValueType::number, "shear critical damping ratio (dimensionless)")
      .at_least(0)
      .less_than(1)
      .default_to(paper.beta_s);
  s.add("material.dashpot_mode", ValueType::integer,
        "dashpot limits (PFC dp_mode): 0 always on, 1 no tensile normal force, 2 shear "
        "dashpot off while sliding, 3 both")
      .at_least(0)
      .at_most(3)
      .default_to(0);

  s.add("numerics", ValueType::object, "time step, density scaling, neighbour search, threads");
  s.add("numerics.dt_factor", ValueType::number,
        "time step as a fraction of the critical estimate; above 1 needs force_dt "
        "(dimensionless)")
      .greater_than(0)
      .at_most(2)
      .default_to(dem::default_dt_factor);
  s.add("numerics.force_dt", ValueType::boolean,
        "allow dt_factor above 1 (beyond the stability estimate; for tests of the estimate)")
      .default_to(false);
  s.add("numerics.density_scaling", ValueType::number,
        "factor on every mass and inertia, 1 = none (dimensionless)")
      .greater_than(0)
      .default_to(1.0);
  s.add("numerics.max_inertial_number", ValueType::number,
        "quasi-static limit on the inertial number I = rate D50 sqrt(rho/p) (dimensionless)")
      .greater_than(0)
      .default_to(1e-3);
  s.add("numerics.skin_fraction", ValueType::number,
        "Verlet skin as a fraction of the mean grain diameter (dimensionless)")
      .at_least(0)
      .default_to(0.1);
  s.add("numerics.sample_interval", ValueType::integer,
        "steps between two samples of the time series (steps)")
      .at_least(1)
      .default_to(1000);
  s.add("numerics.threads", ValueType::integer, "worker threads, 0 = all cores (count)")
      .at_least(0)
      .default_to(0);
  s.add("numerics.share_cores", ValueType::boolean,
        "share this machine's cores with the stages running beside this one (make -j): each "
        "second the stage takes cores / running stages threads, at most numerics.threads "
        "(0: no cap); under Slurm the job's CPUs are its share")
      .default_to(false);
  s.add("numerics.max_overlap_fraction", ValueType::number,
        "guard: a run fails when an overlap exceeds this fraction of the smaller radius "
        "(dimensionless)")
      .greater_than(0)
      .at_most(1)
      .default_to(0.5);
  s.add("numerics.max_energy_creation", ValueType::number,
        "guard: a run fails when kinetic + strain energy exceeds its start + boundary work - "
        "dissipation by more than this fraction of max(start + |boundary work|, strain "
        "energy) (dimensionless)")
      .greater_than(0)
      .default_to(0.5);
  s.add("numerics.energy_closure_warning", ValueType::number,
        "energy balance closure (change of kinetic + strain energy + heat - boundary work, over "
        "the boundary work) above which a stage warns and the report flags it (dimensionless)")
      .greater_than(0)
      .default_to(0.02);
  s.add("numerics.guard_interval", ValueType::integer,
        "steps between two stability checks; the last step of a stage is always checked "
        "(steps)")
      .at_least(1)
      .default_to(100);
  s.add("numerics.seed", ValueType::integer, "seed of the random generator (integer)")
      .at_least(0)
      .default_to(1);

  s.add("specimen", ValueType::object, "generation of the specimen (dem-specimen)");
  s.add("specimen.n_grains", ValueType::integer,
        "number of grains (count; engine indices are 32-bit)")
      .require()
      .at_least(1)
      .at_most(1e9);
  s.add("specimen.diameters", ValueType::number_array,
        "the three grain diameters, small to large (m)")
      .greater_than(0)
      .elements(3)
      .default_to(json::array({1.4e-4, 1.8e-4, 2.3e-4}));
  s.add("specimen.mass_fractions", ValueType::number_array,
        "solid mass fraction of each diameter, summing to 1 (dimensionless)")
      .at_least(0)
      .elements(3)
      .default_to(json::array({1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0}));
  s.add("specimen.void_ratio", ValueType::number,
        "target void ratio e0 of the generated specimen, before consolidation (dimensionless)")
      .greater_than(0)
      .default_to(0.743);
  s.add("specimen.aspect", ValueType::number, "specimen height / width, Lz / Lx (dimensionless)")
      .greater_than(0)
      .default_to(1.0);
  s.add("specimen.generation_mu", ValueType::number,
        "sliding friction while the specimen is generated (dimensionless)")
      .at_least(0)
      .default_to(0.0);
  s.add("specimen.generation_mu_r", ValueType::number,
        "rolling friction while the specimen is generated (dimensionless)")
      .at_least(0)
      .default_to(0.0);
  s.add("specimen.friction_onset_void_ratio", ValueType::number,
        "void ratio down to which the gas is compressed without friction (mu = mu_r = 0); "
        "generation_mu and generation_mu_r act from there on, so that this key sets the "
        "density at which the frictional network forms and generation_mu how it forms; 0: "
        "friction from the start (dimensionless)")
      .at_least(0)
      .default_to(0.0);
  s.add("specimen.frictionless_rate_factor", ValueType::number,
        "factor on the compression rate while the gas is frictionless (above "
        "friction_onset_void_ratio); a faster gas is hotter when friction switches on and jams "
        "with fewer contacts, so the factor is part of the generation's calibration "
        "(dimensionless)")
      .greater_than(0)
      .at_most(100)
      .default_to(1.0);
  s.add("specimen.relax_steps", ValueType::integer,
        "time steps of constant-volume relaxation after the compression of generation_target "
        "'void_ratio' (count)")
      .at_least(0)
      .default_to(20000);
  s.add("specimen.generation_target", ValueType::string,
        "where the generation's compression stops (text): 'void_ratio' at specimen.void_ratio "
        "(a frictionless gas there is not jammed); 'pressure' when the jammed packing carries "
        "specimen.generation_pressure in equilibrium (the consolidation section's servo settings), "
        "its e set by specimen.generation_mu")
      .one_of({"void_ratio", "pressure"})
      .default_to("void_ratio");
  s.add("specimen.generation_pressure", ValueType::number,
        "mean stress that sets the generation's compression rate through "
        "numerics.max_inertial_number and, with generation_target 'pressure', where it stops; "
        "with 'void_ratio', 20 times it during generation is an error (Pa)")
      .greater_than(0)
      .default_to(5e3);
  s.add("specimen.wall_pebble_diameter", ValueType::number,
        "diameter of the bonded particles that make the rough walls (m)")
      .greater_than(0)
      .default_to(1.8e-4);
  s.add("specimen.walls", ValueType::boolean,
        "rigid rough walls at top and bottom (true, the paper) or a fully periodic cell (false)")
      .default_to(true);

  add_consolidation_section(s, "consolidation",
                            "isotropic consolidation of the specimen (dem-consolidate)", false);
  add_consolidation_section(
      s, "reconsolidation",
      "reconsolidation of each branch state to isotropic stress (dem-consolidate --section "
      "reconsolidation)",
      true);

  s.add("cyclic", ValueType::object,
        "constant-volume cyclic simple shear, stress- or strain-controlled (dem-cyclic)");
  s.add("cyclic.control", ValueType::string,
        "what reverses the shear (text): 'stress' at tau = +-CSR p0, the liquefaction test; "
        "'strain' at gamma_zx = +-strain_amplitude about the start strain, each cycle measured "
        "for the secant modulus, damping ratio and pore pressure ratio (modulus and damping "
        "curves)")
      .one_of({"stress", "strain"})
      .default_to("stress");
  s.add("cyclic.strain_amplitude", ValueType::number,
        "single amplitude gamma_a of engineering shear strain at which control 'strain' "
        "reverses (fraction)")
      .greater_than(0)
      .at_most(0.5)
      .default_to(1e-4);
  s.add("cyclic.csr", ValueType::number,
        "cyclic stress ratio CSR = tau_amp / p0, p0 the mean stress at the start "
        "(dimensionless)")
      .greater_than(0)
      .default_to(0.25);
  s.add("cyclic.cycles", ValueType::integer,
        "number of loading cycles; with control 'strain', of measured loops after the first "
        "quarter cycle (count)")
      .at_least(1)
      .default_to(10);
  s.add("cyclic.strain_rate", ValueType::number,
        "engineering shear strain rate d(gamma_zx)/dt (1/s)")
      .require()
      .greater_than(0);
  s.add("cyclic.max_strain", ValueType::number,
        "strain limit of control 'stress': a half-cycle also ends when |gamma_zx| reaches "
        "this, as the double-amplitude limit of a laboratory test (fraction)")
      .greater_than(0)
      .default_to(0.2);
  s.add("cyclic.samples_per_cycle", ValueType::integer,
        "extra samples, besides every numerics.sample_interval steps: one whenever tau has "
        "changed by 3 CSR p0 / samples_per_cycle or gamma_zx by 3 max_strain / "
        "samples_per_cycle (control 'strain': 3 strain_amplitude / samples_per_cycle) since "
        "the last sample, so that a cycle has at least this many samples whether the specimen "
        "is stiff or flows; 0: none (count)")
      .at_least(0)
      .at_most(100000)
      .default_to(0);
  s.add("cyclic.end", ValueType::string,
        "where control 'stress' ends (text): 'cycles' at tau = 0 after cyclic.cycles cycles "
        "(the paper's protocol); 'residual_strain' after initial liquefaction, at the first "
        "tau = 0 after a reversal at -tau_amp where gamma_zx is at or below cyclic.end_strain "
        "(the paper's [a] as a state), or after cyclic.max_cycles cycles if that never comes")
      .one_of({"cycles", "residual_strain"})
      .default_to("cycles");
  s.add("cyclic.end_strain", ValueType::number,
        "with end 'residual_strain': the engineering shear strain at or below which tau = 0 "
        "after a reversal at -tau_amp ends the stage (fraction; -0.036, the near edge of the "
        "paper's -5.1 +- 1.5 %)")
      .at_least(-1)
      .less_than(0)
      .default_to(-0.036);
  s.add("cyclic.max_cycles", ValueType::integer,
        "with end 'residual_strain': the cycles after which the stage ends at tau = 0 all the "
        "same, its summary's end then 'max_cycles' (count)")
      .at_least(1)
      .default_to(40);
  s.add("cyclic.stop_at_liquefaction", ValueType::boolean,
        "end the stage at initial liquefaction, the first check with p' < 0.05 p0, instead of "
        "after the cycles (true or false)")
      .default_to(false);
  add_rate_control_keys(s, "cyclic");

  s.add("branches", ValueType::object,
        "states a..e: shear from the cyclic end state to each residual strain (dem-shear)");
  // Limited to [-1, 1] so that a strain written in percent (-3 for -3 %) is caught.
  s.add("branches.residual_strains", ValueType::number_array,
        "target shear strain gamma_zx of each branch (fraction, -0.03 = -3 %)")
      .at_least(-1)
      .at_most(1)
      .default_to(json::array({-0.03, -0.02, -0.01, 0.028}));
  s.add("branches.names", ValueType::string_array,
        "name of each branch, used in file names (letters, digits, _ and -)")
      .default_to(json::array({"b", "c", "d", "e"}));

  s.add("monotonic", ValueType::object, "monotonic simple shear in + and - x (dem-shear)");
  s.add("monotonic.strain_rate", ValueType::number,
        "engineering shear strain rate d(gamma_zx)/dt (1/s)")
      .require()
      .greater_than(0);
  s.add("monotonic.max_strain", ValueType::number,
        "shear strain |gamma_zx| at which the test ends (fraction)")
      .greater_than(0)
      .default_to(0.1);
  add_rate_control_keys(s, "monotonic");

  s.add("modulus", ValueType::object,
        "modulus-reduction and damping curves: strain-controlled cycles of dem-cyclic at each "
        "amplitude from the consolidated state (make modulus-curve)");
  s.add("modulus.strain_amplitudes", ValueType::number_array,
        "single amplitudes gamma_a of engineering shear strain, each a branch; G_max is the "
        "smallest one's modulus (fraction)")
      .greater_than(0)
      .at_most(0.5)
      .default_to(json::array({1e-5, 2.7e-5, 7.2e-5, 1.9e-4, 5.2e-4, 1.4e-3, 3.7e-3, 1e-2}));
  s.add("modulus.cycles", ValueType::integer, "measured cycles at each amplitude (count)")
      .at_least(1)
      .default_to(3);
  s.add("modulus.cycle_period_s", ValueType::number,
        "duration of one cycle, the same at every amplitude, so that the strain rate is "
        "4 gamma_a / period; 0: 4 max(strain_amplitudes) / cyclic.strain_rate, the largest "
        "amplitude at the cyclic stage's rate (s)")
      .at_least(0)
      .default_to(0.0);

  s.add("run", ValueType::object, "free dynamics (dem-run)");
  s.add("run.steps", ValueType::integer, "steps when --steps is not given (steps)")
      .at_least(0)
      .default_to(1000);

  s.add_rule(
      "'numerics.dt_factor' above 1 needs 'numerics.force_dt' = true",
      [](const json& r) -> std::optional<std::string> {
        const double factor = r["numerics"]["dt_factor"].get<double>();
        if (factor > 1.0 && !r["numerics"]["force_dt"].get<bool>())
          return "key 'numerics.dt_factor' = " + format_number(factor) +
                 " exceeds the critical time step estimate (1); set 'numerics.force_dt' = true to "
                 "allow it";
        return std::nullopt;
      });
  // The inertial mode's rate is judged by its target, not by check_quasi_static's strain_rate
  // (only a cap there), so the quasi-static limit is checked here.
  s.add_rule(
      "in 'cyclic' and 'monotonic', 'rate_mode' = 'inertial' needs "
      "'target_inertial_number' <= 'numerics.max_inertial_number'",
      [](const json& r) -> std::optional<std::string> {
        const double limit = r["numerics"]["max_inertial_number"].get<double>();
        for (const char* section : {"cyclic", "monotonic"}) {
          const json& sec = r[section];
          const double target = sec["target_inertial_number"].get<double>();
          if (sec["rate_mode"].get<std::string>() == "inertial" && target > limit)
            return std::string("key '") + section +
                   ".target_inertial_number' = " + format_number(target) +
                   " exceeds 'numerics.max_inertial_number' = " + format_number(limit);
        }
        return std::nullopt;
      });
  s.add_rule("'specimen.mass_fractions' sum to 1 (within 1e-9)",
             [](const json& r) -> std::optional<std::string> {
               double sum = 0.0;
               for (const json& f : r["specimen"]["mass_fractions"]) sum += f.get<double>();
               if (std::abs(sum - 1.0) > 1e-9)
                 return "key 'specimen.mass_fractions' sums to " + format_number(sum) +
                        ", must sum to 1 (within 1e-9)";
               return std::nullopt;
             });
  s.add_rule(
      "'branches.residual_strains' and 'branches.names' have equal lengths; the names "
      "are distinct, each non-empty letters, digits, '_' or '-'",
      [](const json& r) -> std::optional<std::string> {
        const json& strains = r["branches"]["residual_strains"];
        const json& names = r["branches"]["names"];
        if (strains.size() != names.size())
          return "keys 'branches.residual_strains' (" + std::to_string(strains.size()) +
                 " elements) and 'branches.names' (" + std::to_string(names.size()) +
                 " elements) must have equal lengths";
        std::set<std::string> seen;
        for (std::size_t i = 0; i < names.size(); ++i) {
          const std::string& name = names[i].get_ref<const std::string&>();
          if (!is_file_name_safe(name))
            return "key 'branches.names[" + std::to_string(i) + "]' = \"" + name +
                   "\" must be non-empty letters, digits, '_' or '-'";
          if (!seen.insert(name).second)
            return "key 'branches.names[" + std::to_string(i) + "]' = \"" + name +
                   "\" repeats an earlier name";
        }
        return std::nullopt;
      });
  // G_max is measured at the smallest amplitude and checked against the next one.
  s.add_rule("'modulus.strain_amplitudes' holds at least two distinct amplitudes",
             [](const json& r) -> std::optional<std::string> {
               std::set<double> distinct;
               for (const json& a : r["modulus"]["strain_amplitudes"])
                 distinct.insert(a.get<double>());
               if (distinct.size() < 2)
                 return "key 'modulus.strain_amplitudes' must hold at least two distinct "
                        "amplitudes, has " +
                        std::to_string(distinct.size());
               return std::nullopt;
             });
  return s;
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

json parse_json_text(std::string_view text, std::string_view source) {
  check_nesting(text, source);
  try {
    return json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    const auto [line, column] = line_and_column(text, e.byte);
    fail(std::string(source) + ":" + std::to_string(line) + ":" + std::to_string(column),
         "invalid JSON: " + parser_reason(e.what()));
  } catch (const ConfigError&) {
    throw;
  } catch (const std::exception& e) {
    fail(source, std::string("invalid JSON: ") + parser_reason(e.what()));
  } catch (...) {
    fail(source, "invalid JSON");
  }
}

json read_json_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail(path, "is a directory, not a JSON file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream content;
  content << in.rdbuf();
  if (in.bad()) fail(path, "read error");
  return parse_json_text(content.str(), path);
}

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

const Schema& experiment_schema() {
  static const Schema schema = build_experiment_schema();
  return schema;
}

json resolve(const json& config, std::string_view source) {
  return experiment_schema().resolve(config, source);
}

json load_experiment(const std::string& path, const std::vector<std::string>& overrides) {
  json config = read_json_file(path);
  if (!config.is_object())
    fail(path, "the configuration must be a JSON object, got " + describe_value(config));
  for (const std::string& assignment : overrides) apply_override(config, assignment);
  return resolve(config, overrides.empty() ? path : path + " with --set overrides");
}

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
