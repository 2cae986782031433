#include "dem/pipeline/formats/series_csv.hpp"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace dem::pipeline {

namespace {

// Names are written bare unless they hold a character that CSV would misread.
std::string csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n\r") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) {
    if (c == '"') quoted += '"';
    quoted += c;
  }
  return quoted + '"';
}

void append_number(std::string& out, double value) {
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", value);
  out += text;
}

}  // namespace

std::string lineage_series_csv(const std::vector<CheckpointExtras::Series>& series) {
  std::vector<std::string> columns;
  for (const auto& s : series)
    for (const std::string& c : s.columns)
      if (std::find(columns.begin(), columns.end(), c) == columns.end()) columns.push_back(c);

  std::string out = "stage,segment";
  for (const std::string& c : columns) {
    out += ',';
    out += csv_field(c);
  }
  out += '\n';
  for (size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    // Where each output column sits in this series (-1: absent).
    std::vector<int> source(columns.size(), -1);
    for (size_t c = 0; c < columns.size(); ++c) {
      const auto it = std::find(s.columns.begin(), s.columns.end(), columns[c]);
      if (it != s.columns.end()) source[c] = static_cast<int>(it - s.columns.begin());
    }
    const std::string prefix = csv_field(s.name) + "," + std::to_string(k);
    for (size_t r = 0; r < s.rows.size(); ++r) {
      const std::vector<double>& row = s.rows[r];
      if (row.size() != s.columns.size())
        throw std::invalid_argument("series '" + s.name + "' row " + std::to_string(r) + " has " +
                                    std::to_string(row.size()) + " values for " +
                                    std::to_string(s.columns.size()) + " columns");
      out += prefix;
      for (int index : source) {
        out += ',';
        if (index >= 0) append_number(out, row[index]);
      }
      out += '\n';
    }
  }
  return out;
}

}  // namespace dem::pipeline
