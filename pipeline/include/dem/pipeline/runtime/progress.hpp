#pragma once
// Progress lines on stderr for long runs: percent, the stage's own numbers, and an ETA ("ETA –"
// until it can be estimated), at most every `interval_s` seconds.
#include <chrono>
#include <optional>
#include <string>

namespace dem::pipeline {

class Progress {
 public:
  explicit Progress(std::string stage, double interval_s = 5.0);
  // fraction in [0, 1]; `detail` is printed as is (e.g. "gamma=-1.2% p'=45 kPa").
  void update(double fraction, const std::string& detail, bool force = false);

 private:
  std::string stage_;
  double interval_s_;
  std::chrono::steady_clock::time_point start_, last_;
  bool printed_ = false;
};

std::string format_duration(double seconds);

// The remaining time extrapolated from the share done so far, or nullopt while that share is
// too small or too recent to extrapolate from: a servo stage reports a few tenths of a percent
// in its first second, which would extrapolate to hundreds of hours.
inline constexpr double kEtaMinFraction = 0.02;
inline constexpr double kEtaMinElapsedSeconds = 2.0;
std::optional<double> eta_seconds(double elapsed_s, double fraction);

}  // namespace dem::pipeline
