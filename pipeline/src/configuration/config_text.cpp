#include "config_text.hpp"

#include <algorithm>

#include "dem/pipeline/configuration/schema.hpp"
#include "dem/pipeline/formats/number_text.hpp"

namespace dem::pipeline::config_text {

using nlohmann::json;

// One printable line: stages print the message as their single line on stderr, and a key or
// a parser excerpt from a hostile file may hold newlines or broken UTF-8.
std::string one_printable_line(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (unsigned char c : text) {
    if (c >= 0x20 && c < 0x7f) {
      out.push_back(static_cast<char>(c));
    } else {
      static constexpr char hex[] = "0123456789abcdef";
      out += "\\x";
      out.push_back(hex[c >> 4]);
      out.push_back(hex[c & 0xf]);
    }
  }
  return out.empty() ? std::string("configuration error") : out;
}

// Appends rather than `"'" + std::string(key)`: GCC 12 warns falsely (-Wrestrict) on a
// literal plus a temporary string once inlined.
std::string in_quotes(std::string_view key) {
  std::string quoted;
  quoted.reserve(key.size() + 2);
  quoted += '\'';
  quoted += key;
  quoted += '\'';
  return quoted;
}

// "string \"NaN\"", "number 2.5", "array of 3 elements": never dumps containers, whose depth
// is not ours to trust, and cuts long strings.
std::string describe_value(const json& value) {
  constexpr std::size_t max_chars = 40;
  switch (value.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return value.get<bool>() ? "boolean true" : "boolean false";
    case json::value_t::string: {
      const auto& s = value.get_ref<const std::string&>();
      std::string shown = s.size() > max_chars ? s.substr(0, max_chars) + "..." : s;
      return "string \"" + shown + "\"";
    }
    case json::value_t::number_integer:
      return "integer " + std::to_string(value.get<std::int64_t>());
    case json::value_t::number_unsigned:
      return "integer " + std::to_string(value.get<std::uint64_t>());
    case json::value_t::number_float:
      return "number " + format_number(value.get<double>());
    case json::value_t::array:
      return "array of " + std::to_string(value.size()) + " elements";
    case json::value_t::object:
      return "object";
    default:
      return "binary value";
  }
}

// The value as written in a range message ("= 2.5").
std::string scalar_text(const json& value) {
  if (value.is_number_float()) return format_number(value.get<double>());
  if (value.is_number_unsigned()) return std::to_string(value.get<std::uint64_t>());
  if (value.is_number_integer()) return std::to_string(value.get<std::int64_t>());
  return describe_value(value);
}

std::vector<std::string> split_dotted(std::string_view dotted) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = dotted.find('.', start);
    parts.emplace_back(
        dotted.substr(start, dot == std::string_view::npos ? dotted.npos : dot - start));
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  return parts;
}

std::string parent_of(std::string_view dotted) {
  const std::size_t dot = dotted.rfind('.');
  return dot == std::string_view::npos ? std::string() : std::string(dotted.substr(0, dot));
}

std::string last_segment(std::string_view dotted) {
  const std::size_t dot = dotted.rfind('.');
  return std::string(dot == std::string_view::npos ? dotted : dotted.substr(dot + 1));
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
      diagonal = above;
    }
  }
  return row[b.size()];
}

[[noreturn]] void fail(std::string_view source, const std::string& problem) {
  throw ConfigError(std::string(source) + ": " + problem);
}

}  // namespace dem::pipeline::config_text
