#pragma once
// The experiment file's schema (every key, its unit, default and range), and the reading of
// an experiment file with its overrides: what a stage's --config and --set give.
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "dem/pipeline/configuration/schema.hpp"

namespace dem::pipeline {

// The experiment file: sections material, numerics, specimen, consolidation,
// reconsolidation, cyclic, branches, monotonic, run (see reference() for every key).
const Schema& experiment_schema();
// experiment_schema().resolve(config, source).
nlohmann::json resolve(const nlohmann::json& config, std::string_view source = "configuration");
// Reads path, applies the overrides in order, resolves: what a stage's --config/--set give.
nlohmann::json load_experiment(const std::string& path,
                               const std::vector<std::string>& overrides = {});

}  // namespace dem::pipeline
