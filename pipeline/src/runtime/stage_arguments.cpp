#include "dem/pipeline/runtime/stage_arguments.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "dem/pipeline/formats/number_text.hpp"

namespace dem::pipeline {
namespace {

std::string listed(const std::vector<std::string>& items, const std::string& last_joint) {
  std::string out;
  for (size_t k = 0; k < items.size(); ++k) {
    if (k > 0) out += k + 1 == items.size() ? last_joint : ", ";
    out += items[k];
  }
  return out;
}

}  // namespace

DeclaredOptions::DeclaredOptions(CLI::App& app, const StageDeclaration& stage)
    : stage_(stage),
      reals_(stage.arguments.size(), 0.0),
      counts_(stage.arguments.size(), 0),
      texts_(stage.arguments.size()) {
  for (size_t k = 0; k < stage.arguments.size(); ++k) {
    const StageArgument& a = stage.arguments[k];
    std::string help = a.help + " [" + a.unit + "]";
    if (a.fallback) help += " (default " + *a.fallback + ")";
    CLI::Option* option = nullptr;
    switch (a.type) {
      case ArgumentType::real:
        option = app.add_option(a.flag, reals_[k], help);
        break;
      case ArgumentType::count:
        option = app.add_option(a.flag, counts_[k], help);
        break;
      case ArgumentType::text:
        option = app.add_option(a.flag, texts_[k], help);
        break;
      case ArgumentType::choice:
        option = app.add_option(a.flag, texts_[k], help)->check(CLI::IsMember(a.choices));
        break;
    }
    if (a.required) option->required();
    options_.push_back(option);
  }
  // At most one of a group here; at least one is check_declared_arguments' to say.
  for (const std::string& key : stage.one_of)
    for (const std::string& other : stage.one_of)
      if (key != other) {
        const auto index = [&](const std::string& k) {
          return static_cast<size_t>(stage.argument(k) - stage.arguments.data());
        };
        options_[index(key)]->excludes(options_[index(other)]);
      }
}

nlohmann::json DeclaredOptions::recorded() const {
  nlohmann::json out = nlohmann::json::object();
  for (size_t k = 0; k < stage_.arguments.size(); ++k) {
    const StageArgument& a = stage_.arguments[k];
    if (options_[k]->count() == 0) {
      if (a.fallback) out[a.key] = *a.fallback;
      continue;
    }
    switch (a.type) {
      case ArgumentType::real:
        out[a.key] = reals_[k];
        break;
      case ArgumentType::count:
        out[a.key] = counts_[k];
        break;
      case ArgumentType::text:
      case ArgumentType::choice:
        out[a.key] = texts_[k];
        break;
    }
  }
  return out;
}

void check_input_kind(const StageDeclaration& stage, const std::string& kind,
                      const std::string& input_path) {
  if (stage.input_kinds.empty() || std::find(stage.input_kinds.begin(), stage.input_kinds.end(),
                                             kind) != stage.input_kinds.end())
    return;
  throw std::invalid_argument(input_path + " holds a '" + kind + "' state; " + stage.executable +
                              " needs one of: " + listed(stage.input_kinds, ", "));
}

void check_declared_arguments(const StageDeclaration& stage, const nlohmann::json& arguments,
                              const std::string& input_kind) {
  if (!stage.one_of.empty()) {
    std::vector<std::string> flags;
    size_t given = 0;
    for (const std::string& key : stage.one_of) {
      flags.push_back(stage.argument(key)->flag);
      given += arguments.contains(key) ? 1 : 0;
    }
    if (given != 1) throw std::invalid_argument("give one of " + listed(flags, " or "));
  }
  for (const StageArgument& a : stage.arguments) {
    if (!arguments.contains(a.key)) continue;
    if (a.type == ArgumentType::real) {
      const double value = arguments[a.key].get<double>();
      const bool below = a.minimum_exclusive && !(value > *a.minimum_exclusive);
      const bool above = a.maximum && !(value <= *a.maximum);
      if (!std::isfinite(value) || below || above) {
        std::string range = "a finite number";
        if (a.minimum_exclusive || a.maximum)
          range = "in " +
                  (a.minimum_exclusive ? "(" + format_number(*a.minimum_exclusive) : "(-inf") +
                  ", " + (a.maximum ? format_number(*a.maximum) + "]" : "inf)");
        throw std::invalid_argument(a.flag + " must be " + range + " [" + a.unit + "], got " +
                                    format_number(value));
      }
    }
    if (!a.input_kinds.empty() && !input_kind.empty() &&
        std::find(a.input_kinds.begin(), a.input_kinds.end(), input_kind) == a.input_kinds.end())
      throw std::invalid_argument(a.flag + " needs a " + listed(a.input_kinds, " or ") +
                                  " state, got '" + input_kind + "'");
  }
}

}  // namespace dem::pipeline
