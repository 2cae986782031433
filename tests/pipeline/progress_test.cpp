#include "dem/pipeline/runtime/progress.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace pl = dem::pipeline;

TEST(Progress, NoEtaWhileTooLittleIsDone) {
  // The servo stage's first line: 0.03 % after 1.4 s would extrapolate to over an hour.
  EXPECT_FALSE(pl::eta_seconds(1.4, 0.0003).has_value());
  EXPECT_FALSE(pl::eta_seconds(3600.0, 0.5 * pl::kEtaMinFraction).has_value());
  EXPECT_FALSE(pl::eta_seconds(0.5 * pl::kEtaMinElapsedSeconds, 0.5).has_value());
  EXPECT_FALSE(pl::eta_seconds(100.0, std::numeric_limits<double>::quiet_NaN()).has_value());
}

TEST(Progress, EtaExtrapolatesLinearlyOnceItMeansSomething) {
  const auto eta = pl::eta_seconds(60.0, 0.25);
  ASSERT_TRUE(eta.has_value());
  EXPECT_DOUBLE_EQ(*eta, 180.0);
  EXPECT_DOUBLE_EQ(*pl::eta_seconds(60.0, 1.0), 0.0);
  EXPECT_DOUBLE_EQ(*pl::eta_seconds(60.0, 1.5), 0.0);
}

TEST(Progress, DurationsReadAsHoursMinutesSeconds) {
  EXPECT_EQ(pl::format_duration(42.0), "42s");
  EXPECT_EQ(pl::format_duration(125.0), "2m05s");
  EXPECT_EQ(pl::format_duration(3 * 3600.0 + 7 * 60.0), "3h07m");
  EXPECT_EQ(pl::format_duration(-1.0), "?");
}
