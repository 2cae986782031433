#include "dem/pipeline/runtime/progress.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace dem::pipeline {

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  char buf[64];
  const long s = static_cast<long>(seconds + 0.5);
  if (s >= 3600)
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s % 3600) / 60);
  else if (s >= 60)
    std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  else
    std::snprintf(buf, sizeof buf, "%lds", s);
  return buf;
}

std::optional<double> eta_seconds(double elapsed_s, double fraction) {
  if (!std::isfinite(elapsed_s) || !std::isfinite(fraction)) return std::nullopt;
  if (fraction < kEtaMinFraction || elapsed_s < kEtaMinElapsedSeconds) return std::nullopt;
  if (fraction >= 1.0) return 0.0;
  return elapsed_s * (1.0 - fraction) / fraction;
}

Progress::Progress(std::string stage, double interval_s)
    : stage_(std::move(stage)), interval_s_(interval_s) {
  start_ = last_ = std::chrono::steady_clock::now();
}

void Progress::update(double fraction, const std::string& detail, bool force) {
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_).count();
  if (!force && since < interval_s_) return;
  last_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  fraction = std::clamp(fraction, 0.0, 1.0);
  const std::optional<double> eta = eta_seconds(elapsed, fraction);
  const std::string eta_text = eta ? format_duration(*eta) : "\u2013";
  std::fprintf(stderr, "[%s] %5.1f%%  %s  elapsed %s  ETA %s\n", stage_.c_str(), 100.0 * fraction,
               detail.c_str(), format_duration(elapsed).c_str(), eta_text.c_str());
  printed_ = true;
}

}  // namespace dem::pipeline
