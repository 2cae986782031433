#pragma once
// JSON text and files read with errors a user can act on: the source, line and column, and
// excess nesting refused before parsing.
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace dem::pipeline {

// Deeper nesting than this is refused before parsing: the schema needs three levels, and
// recursive consumers of the tree (dump, our walk) must never see thousands.
inline constexpr int kMaxJsonDepth = 64;

// Parses JSON text. Errors name the source and line:column; invalid UTF-8, excess nesting
// and any other failure of the parser become ConfigError.
nlohmann::json parse_json_text(std::string_view text, std::string_view source);
// Reads and parses a file; the source in messages is the path.
nlohmann::json read_json_file(const std::string& path);

}  // namespace dem::pipeline
