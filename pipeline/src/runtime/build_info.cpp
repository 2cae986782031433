#include "dem/pipeline/runtime/build_info.hpp"

#include "engine_version.inc"  // DEM_GIT_DESCRIBE, written at each build

namespace dem::pipeline {

std::string engine_version() {
  return DEM_GIT_DESCRIBE;
}
std::string compiler() {
  return DEM_COMPILER;
}
std::string build_flags() {
  return DEM_BUILD_FLAGS;
}

}  // namespace dem::pipeline
