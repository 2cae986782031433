#include "dem/pipeline/configuration/json_text.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "config_text.hpp"
#include "dem/pipeline/configuration/schema.hpp"

namespace dem::pipeline {

using nlohmann::json;
using namespace config_text;

namespace {

// Refuses deep nesting before nlohmann builds the tree: its parser is iterative, but dump()
// and our walk recurse. Tracks strings the way the JSON lexer does, so brackets inside
// strings do not count; on malformed text the parser reports its own error instead.
void check_nesting(std::string_view text, std::string_view source) {
  int depth = 0;
  bool in_string = false, escaped = false;
  std::size_t line = 1, line_start = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      line_start = i + 1;
    }
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxJsonDepth)
        fail(std::string(source) + ":" + std::to_string(line) + ":" +
                 std::to_string(i - line_start + 1),
             "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

// nlohmann reports the count of bytes read up to and including the offending one.
std::pair<std::size_t, std::size_t> line_and_column(std::string_view text, std::size_t byte) {
  const std::size_t offending = std::min(byte > 0 ? byte - 1 : 0, text.size());
  std::size_t line = 1, line_start = 0;
  for (std::size_t i = 0; i < offending; ++i)
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  return {line, offending - line_start + 1};
}

// "[json.exception.parse_error.101] parse error at line 1, column 2: syntax error ..." ->
// "syntax error ...": we give our own position, computed from the byte offset.
std::string parser_reason(const std::string& what) {
  const std::size_t bracket = what.find(']');
  const std::size_t colon = what.find(": ", bracket == std::string::npos ? 0 : bracket);
  std::string reason = colon != std::string::npos     ? what.substr(colon + 2)
                       : bracket != std::string::npos ? what.substr(bracket + 1)
                                                      : what;
  reason.erase(0, reason.find_first_not_of(' '));
  return reason;
}

}  // namespace

json parse_json_text(std::string_view text, std::string_view source) {
  check_nesting(text, source);
  try {
    return json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    const auto [line, column] = line_and_column(text, e.byte);
    fail(std::string(source) + ":" + std::to_string(line) + ":" + std::to_string(column),
         "invalid JSON: " + parser_reason(e.what()));
  } catch (const ConfigError&) {
    throw;
  } catch (const std::exception& e) {
    fail(source, std::string("invalid JSON: ") + parser_reason(e.what()));
  } catch (...) {
    fail(source, "invalid JSON");
  }
}

json read_json_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail(path, "is a directory, not a JSON file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream content;
  content << in.rdbuf();
  if (in.bad()) fail(path, "read error");
  return parse_json_text(content.str(), path);
}

}  // namespace dem::pipeline
