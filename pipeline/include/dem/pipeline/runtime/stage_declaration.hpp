#pragma once
// The loading stages as stages/declarations.json declares them, once for the C++ and the Python
// side: each stage's executable, arguments (type, unit, help), the kinds of checkpoint it reads
// and writes, and its uses (the configuration sections each way of running it reads). The
// stages' command lines, dem-provenance's replay and the make rules' stamp groups all read it.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace dem::pipeline {

enum class ArgumentType { real, count, text, choice };

struct StageArgument {
  std::string key;   // as recorded in the provenance event, e.g. "to_strain"
  std::string flag;  // on the command line, e.g. "--to-strain"
  ArgumentType type = ArgumentType::real;
  std::string unit;  // what the number or text is measured in
  std::string help;
  std::vector<std::string> choices;     // ArgumentType::choice
  std::optional<std::string> fallback;  // recorded when the flag is not given (a choice)
  bool required = false;
  std::optional<double> minimum_exclusive, maximum;  // ArgumentType::real
  std::vector<std::string> input_kinds;              // narrower than the stage's; empty: its own
  nlohmann::json example;  // a value the replay test runs the stage with (null: the choices)
};

struct StageUse {
  std::string name;                       // the stamp group, e.g. "branches"
  std::optional<std::string> study_kind;  // its name in a side study's stage object, if any
  nlohmann::json arguments;               // the arguments that select it (null: any value)
  std::vector<std::string> sections;      // the configuration sections it reads
};

struct StageDeclaration {
  std::string executable;  // e.g. "dem-shear"
  std::string stage;       // e.g. "shear"
  std::string description;
  bool needs_input = true;
  std::vector<std::string> input_kinds;  // empty: any kind
  std::vector<std::string> output_kinds;
  std::vector<std::string> one_of;  // exactly one of these argument keys is given
  std::vector<StageArgument> arguments;
  std::vector<StageUse> uses;

  const StageArgument* argument(std::string_view key) const;
};

// All stages, in the file's order. The file is checked when first read: a malformed
// declaration is a build defect, reported with the stage and field it concerns.
const std::vector<StageDeclaration>& stage_declarations();
// The declaration of `executable` (e.g. "dem-cyclic"); throws std::invalid_argument if none.
const StageDeclaration& stage_declaration(std::string_view executable);
// The text of stages/declarations.json as compiled in.
std::string_view stage_declarations_text();

// The command-line words that give a stage the recorded `arguments` again ("--flag=value", so
// that a negative strain or a "-" direction is not read as an option; reals as the shortest text
// that reads back as the same double). Throws std::invalid_argument naming an argument
// that the stage does not declare or whose value has the wrong type.
std::vector<std::string> replay_words(const StageDeclaration& stage,
                                      const nlohmann::json& arguments);

}  // namespace dem::pipeline
