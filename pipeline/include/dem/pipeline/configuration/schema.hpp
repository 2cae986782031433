#pragma once
// A small schema facility for JSON configuration: typed keys with ranges, defaults and docs,
// rules across keys, and resolve(), which checks a configuration and fills in its defaults.
// Every failure is a ConfigError with a one-line message that names the source and the key.
#include <cstddef>
#include <deque>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace dem::pipeline {

// Every configuration failure. The message is forced onto one printable line (control and
// non-ASCII bytes are escaped as \xNN), because stages print it as their one-line reason.
class ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& message);
};

enum class ValueType { number, integer, boolean, string, object, number_array, string_array };
std::string_view type_name(ValueType type);

// One key of a schema. Build it with the fluent setters:
//   schema.add("material.kn", ValueType::number, "normal stiffness (N/m)").greater_than(0);
struct KeySpec {
  std::string key;  // dotted path, e.g. "material.kn"
  ValueType type = ValueType::number;
  std::string doc;  // one line, with units
  bool required = false;
  nlohmann::json default_value;  // null: no default (objects default to {})
  // Numbers and integers, and each element of a number array.
  std::optional<double> min, max;
  bool min_exclusive = false, max_exclusive = false;
  std::vector<std::string> allowed;   // strings and string-array elements; empty = any
  std::optional<std::size_t> length;  // arrays: exact element count

  KeySpec& require();
  KeySpec& default_to(nlohmann::json value);
  KeySpec& greater_than(double bound);
  KeySpec& at_least(double bound);
  KeySpec& less_than(double bound);
  KeySpec& at_most(double bound);
  KeySpec& one_of(std::vector<std::string> values);
  KeySpec& elements(std::size_t count);

  // The range or choice rule in words ("> 0", "in [0, 1)", "one of 'a', 'b'"); empty if none.
  std::string rule_text() const;
};

// A rule across keys, checked on the resolved configuration (all defaults present). Returns
// an error message that names the keys involved, or nullopt when the rule holds.
using CrossRule = std::function<std::optional<std::string>(const nlohmann::json& resolved)>;

class Schema {
 public:
  // Declares a key. Its parent ("a" for "a.b") must already be declared as an object, so
  // keys are kept in an order where sections come before their members. Throws
  // std::logic_error on a duplicate or an undeclared parent (a programming error).
  KeySpec& add(std::string dotted_key, ValueType type, std::string doc);
  // doc states the rule in one line, naming its keys, for reference() and json_schema().
  void add_rule(std::string doc, CrossRule rule);
  // The title and one-line summary of the configuration, for json_schema().
  void describe(std::string title, std::string summary);

  const KeySpec* find(std::string_view dotted_key) const;
  const std::deque<KeySpec>& keys() const { return keys_; }

  // The known key nearest to an unknown one (edit distance <= 2, else the same last segment
  // in another section), if any.
  std::optional<std::string> suggest(std::string_view unknown_key) const;

  // Checks a configuration and returns it with every default filled in: numbers as doubles,
  // integers as int64 (3.0 becomes 3). Unknown keys are reported first, then keys in
  // declaration order, then the cross rules. Errors read "<source>: <problem>".
  nlohmann::json resolve(const nlohmann::json& config,
                         std::string_view source = "configuration") const;

  // Checks one value against one key (the override path): returns the normalised value.
  nlohmann::json check(const KeySpec& spec, const nlohmann::json& value,
                       std::string_view source) const;

  // True for a key resolve() refuses to do without: a required key, or a section that holds
  // one at any depth (a missing section would leave that key missing).
  bool needed(const KeySpec& spec) const;

  // Markdown reference for users: a table of every key (key, type, meaning with its unit,
  // default, rule), then the rules across keys as a list.
  std::string reference() const;

  // JSON Schema (draft 2020-12) of the same keys, for editors and validators: nested objects
  // that refuse unknown members, required lists, types, ranges, choices, array lengths,
  // defaults as resolve() fills them in. The rules across keys are beyond JSON Schema; the
  // top-level description states them.
  nlohmann::json json_schema() const;

 private:
  std::deque<KeySpec> keys_;  // deque: references handed out by add() stay valid
  std::map<std::string, std::size_t, std::less<>> index_;
  std::vector<CrossRule> rules_;
  std::vector<std::string> rule_docs_;
  std::string title_ = "Configuration", summary_;
};

}  // namespace dem::pipeline
