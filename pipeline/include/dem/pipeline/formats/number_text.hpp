#pragma once
// Numbers in messages: the shortest text that reads back as the same double.
#include <string>

namespace dem::pipeline {

std::string format_number(double value);

}  // namespace dem::pipeline
