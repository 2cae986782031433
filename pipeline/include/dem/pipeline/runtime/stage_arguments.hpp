#pragma once
// A declared stage's own arguments on its command line: the options, their --help (with the
// unit), the JSON they are recorded as in the provenance event, and the checks that the
// declaration states (exactly one of a group, a range, the kinds of input an argument needs).
#include <CLI/CLI.hpp>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dem/pipeline/runtime/stage_declaration.hpp"

namespace dem::pipeline {

class DeclaredOptions {
 public:
  // Adds every argument of `stage` to `app`; the object must outlive the parse.
  DeclaredOptions(CLI::App& app, const StageDeclaration& stage);
  // The arguments given (and the defaults of those not given), keyed as declared: a real as a
  // JSON number, a count as an unsigned integer, a text or choice as a string.
  nlohmann::json recorded() const;

 private:
  const StageDeclaration& stage_;
  std::vector<CLI::Option*> options_;
  std::vector<double> reals_;
  std::vector<uint64_t> counts_;
  std::vector<std::string> texts_;
};

// Throws std::invalid_argument, naming the flag, where the recorded arguments break the
// declaration: a one_of group not given exactly once, a real that is not finite or is out of
// its range, an argument whose input kinds exclude `input_kind` (the kind of the input
// checkpoint; empty for a stage without one).
// Throws std::invalid_argument naming the file where the input's `kind` is none of the stage's.
void check_input_kind(const StageDeclaration& stage, const std::string& kind,
                      const std::string& input_path);

void check_declared_arguments(const StageDeclaration& stage, const nlohmann::json& arguments,
                              const std::string& input_kind);

}  // namespace dem::pipeline
