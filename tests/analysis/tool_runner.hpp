#pragma once
// Runs the analysis tools as a user would (a shell command line) and collects their exit
// status and output, for the tests of dem-series, dem-fabric and the figures/report scripts.
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace dem::analysis::test {

inline std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

struct CommandResult {
  int status = -1;  // exit status; -1 when the command did not exit normally
  std::string out, err;
};

// `command` is run by /bin/sh with stdout and stderr captured in files of `scratch`.
inline CommandResult run_command(const std::string& command, const std::string& scratch) {
  const std::string out = scratch + "/command.out", err = scratch + "/command.err";
  const int raw = std::system((command + " >" + out + " 2>" + err).c_str());
  CommandResult result;
  if (raw != -1 && WIFEXITED(raw)) result.status = WEXITSTATUS(raw);
  result.out = read_text(out);
  result.err = read_text(err);
  return result;
}

inline std::string tool(const std::string& name) {
  return std::string(DEM_BIN_DIR) + "/" + name;
}

inline std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

inline std::vector<std::string> fields_of(const std::string& line) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) fields.push_back(field);
  if (!line.empty() && line.back() == ',') fields.emplace_back();
  return fields;
}

}  // namespace dem::analysis::test
