#pragma once
// How the configuration code writes keys and values into its one-line messages, and walks
// dotted paths: shared by the schema, the overrides, the experiment file and the typed reads.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace dem::pipeline::config_text {

std::string one_printable_line(std::string_view text);
std::string in_quotes(std::string_view key);
std::string describe_value(const nlohmann::json& value);
std::string scalar_text(const nlohmann::json& value);
std::vector<std::string> split_dotted(std::string_view dotted);
std::string parent_of(std::string_view dotted);
std::string last_segment(std::string_view dotted);
std::size_t edit_distance(std::string_view a, std::string_view b);
[[noreturn]] void fail(std::string_view source, const std::string& problem);

// The member at a dotted path, or nullptr if any level is missing or not an object.
template <class Json>
Json* find_path(Json& root, std::string_view dotted) {
  Json* node = &root;
  for (const std::string& part : split_dotted(dotted)) {
    if (!node->is_object()) return nullptr;
    const auto it = node->find(part);
    if (it == node->end()) return nullptr;
    node = &*it;
  }
  return node;
}

}  // namespace dem::pipeline::config_text
