#pragma once
// Validated experiment configuration, in its parts: the schema facility, JSON text, overrides,
// the experiment schema and the typed reads of a resolved configuration.
#include "dem/pipeline/configuration/config_override.hpp"
#include "dem/pipeline/configuration/config_values.hpp"
#include "dem/pipeline/configuration/experiment_schema.hpp"
#include "dem/pipeline/configuration/json_text.hpp"
#include "dem/pipeline/configuration/schema.hpp"
