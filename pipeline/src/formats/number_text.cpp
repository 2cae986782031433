#include "dem/pipeline/formats/number_text.hpp"

#include <charconv>

namespace dem::pipeline {

std::string format_number(double value) {
  char buffer[64];
  const auto result =
      std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::general);
  return std::string(buffer, result.ptr);
}

}  // namespace dem::pipeline
