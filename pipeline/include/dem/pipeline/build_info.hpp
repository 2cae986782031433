#pragma once
// What built this binary: recorded in every provenance event.
#include <string>

namespace dem::pipeline {

std::string engine_version();  // git describe --always --dirty at build time
std::string compiler();        // compiler id and version
std::string build_flags();     // build type and optimisation flags

}  // namespace dem::pipeline
