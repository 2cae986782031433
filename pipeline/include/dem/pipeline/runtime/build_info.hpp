#pragma once
// What built this binary: recorded in every provenance event.
#include <string>

namespace dem::pipeline {

// The last commit that changed the compiled sources (12 hex digits), "-dirty" when they have
// uncommitted changes, "unknown" outside git; stamped at build time.
std::string engine_version();
std::string compiler();     // compiler id and version
std::string build_flags();  // build type and optimisation flags

}  // namespace dem::pipeline
