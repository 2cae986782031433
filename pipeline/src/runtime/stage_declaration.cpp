#include "dem/pipeline/runtime/stage_declaration.hpp"

#include "dem/pipeline/formats/number_text.hpp"

#include <cmath>
#include <stdexcept>

namespace dem::pipeline {
namespace {

using nlohmann::json;

constexpr std::string_view declarations_text =
#include "stage_declarations_text.inc"
    ;

[[noreturn]] void malformed(const std::string& where, const std::string& what) {
  throw std::logic_error("stages/declarations.json: " + where + ": " + what);
}

std::string text_of(const json& object, const char* key, const std::string& where) {
  if (!object.contains(key) || !object[key].is_string())
    malformed(where, std::string(key) + " must be a string");
  return object[key].get<std::string>();
}

std::vector<std::string> texts_of(const json& object, const char* key, const std::string& where) {
  std::vector<std::string> out;
  if (!object.contains(key)) return out;
  if (!object[key].is_array()) malformed(where, std::string(key) + " must be a list of strings");
  for (const json& item : object[key]) {
    if (!item.is_string()) malformed(where, std::string(key) + " must be a list of strings");
    out.push_back(item.get<std::string>());
  }
  return out;
}

ArgumentType type_named(const std::string& name, const std::string& where) {
  if (name == "real") return ArgumentType::real;
  if (name == "count") return ArgumentType::count;
  if (name == "text") return ArgumentType::text;
  if (name == "choice") return ArgumentType::choice;
  malformed(where, "unknown type '" + name + "' (real, count, text or choice)");
}

StageArgument argument_from(const json& a, const std::string& stage) {
  StageArgument out;
  out.key = text_of(a, "key", stage);
  const std::string where = stage + " argument " + out.key;
  out.flag = text_of(a, "flag", where);
  if (out.flag.rfind("--", 0) != 0) malformed(where, "flag must start with --");
  out.type = type_named(text_of(a, "type", where), where);
  out.unit = text_of(a, "unit", where);
  out.help = text_of(a, "help", where);
  out.choices = texts_of(a, "choices", where);
  if ((out.type == ArgumentType::choice) != !out.choices.empty())
    malformed(where, "choices go with type choice, and only with it");
  if (a.contains("default")) out.fallback = text_of(a, "default", where);
  out.required = a.value("required", false);
  if (a.contains("minimum_exclusive")) out.minimum_exclusive = a["minimum_exclusive"].get<double>();
  if (a.contains("maximum")) out.maximum = a["maximum"].get<double>();
  out.input_kinds = texts_of(a, "input_kinds", where);
  out.example = a.value("example", json());
  if (out.example.is_null() && out.type != ArgumentType::choice)
    malformed(where, "an argument that is no choice needs an example");
  return out;
}

std::vector<StageDeclaration> parse_declarations() {
  const json file = json::parse(declarations_text);
  std::vector<StageDeclaration> stages;
  for (const json& s : file.at("stages")) {
    StageDeclaration d;
    d.executable = text_of(s, "executable", "a stage");
    const std::string& where = d.executable;
    d.stage = text_of(s, "stage", where);
    d.description = text_of(s, "description", where);
    d.needs_input = s.value("needs_input", true);
    d.input_kinds = texts_of(s, "input_kinds", where);
    d.output_kinds = texts_of(s, "output_kinds", where);
    if (d.output_kinds.empty()) malformed(where, "output_kinds is empty");
    d.one_of = texts_of(s, "one_of", where);
    for (const json& a : s.at("arguments")) d.arguments.push_back(argument_from(a, where));
    for (const std::string& key : d.one_of)
      if (!d.argument(key)) malformed(where, "one_of names an undeclared argument " + key);
    for (const json& u : s.at("uses")) {
      StageUse use;
      use.name = text_of(u, "name", where + " use");
      if (u.contains("study_kind") && !u["study_kind"].is_null())
        use.study_kind = text_of(u, "study_kind", where + " use " + use.name);
      use.arguments = u.value("arguments", json::object());
      for (const auto& [key, value] : use.arguments.items())
        if (!d.argument(key)) malformed(where + " use " + use.name, "undeclared argument " + key);
      use.sections = texts_of(u, "sections", where + " use " + use.name);
      d.uses.push_back(std::move(use));
    }
    if (d.uses.empty()) malformed(where, "no uses");
    for (const StageDeclaration& other : stages)
      if (other.executable == d.executable) malformed(where, "declared twice");
    stages.push_back(std::move(d));
  }
  return stages;
}

}  // namespace

const StageArgument* StageDeclaration::argument(std::string_view key) const {
  for (const StageArgument& a : arguments)
    if (a.key == key) return &a;
  return nullptr;
}

const std::vector<StageDeclaration>& stage_declarations() {
  static const std::vector<StageDeclaration> stages = parse_declarations();
  return stages;
}

const StageDeclaration& stage_declaration(std::string_view executable) {
  for (const StageDeclaration& d : stage_declarations())
    if (d.executable == executable) return d;
  throw std::invalid_argument("no stage " + std::string(executable) +
                              " is declared in stages/declarations.json");
}

std::string_view stage_declarations_text() {
  return declarations_text;
}

std::vector<std::string> replay_words(const StageDeclaration& stage,
                                      const nlohmann::json& arguments) {
  if (!arguments.is_object())
    throw std::invalid_argument("the recorded arguments are not a JSON object");
  std::vector<std::string> words;
  for (const auto& [key, value] : arguments.items()) {
    const StageArgument* a = stage.argument(key);
    const std::string what = "argument " + key + " = " + value.dump();
    if (!a)
      throw std::invalid_argument("cannot replay " + what + ": " + stage.executable +
                                  " declares no such argument");
    bool fits = false;
    std::string text;
    switch (a->type) {
      case ArgumentType::real:
        fits = value.is_number() && std::isfinite(value.get<double>());
        if (fits) text = format_number(value.get<double>());
        break;
      case ArgumentType::count:
        fits = value.is_number_unsigned();
        if (fits) text = std::to_string(value.get<uint64_t>());
        break;
      case ArgumentType::text:
      case ArgumentType::choice:
        fits = value.is_string();
        if (fits) text = value.get<std::string>();
        break;
    }
    if (!fits) throw std::invalid_argument("cannot replay " + what + ": not a " + a->unit);
    words.push_back(a->flag + "=" + text);
  }
  return words;
}

}  // namespace dem::pipeline
