#pragma once
#include <string>

namespace dem::pipeline {

// The current time in UTC as ISO 8601, e.g. 2026-12-12T10:48:17Z (provenance, file metadata).
std::string utc_now();

}  // namespace dem::pipeline
