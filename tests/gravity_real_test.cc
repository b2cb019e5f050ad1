// Issue 13 on the shared BROAD trials (../shared/data/real; tests/support/real_trial.h):
// fit() on the distorted trial as a log with its accelerometer and gyroscope, judged
// under the optical attitude, for issue 12's draws of S, b:
//   - the level half of trial 02 (optical tilt < 25 deg, a vehicle's attitudes): either
//     a refusal that says why (the joint fit's reason in the message), or a calibration
//     whose measured heading error is within 2x its prediction; never a confident wrong
//     answer;
// (The full trials with their accelerometer: tests/broad_trials_test.cc.)
// Skips with a message when the real data is absent.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "magcal/fit.h"
#include "support/real_trial.h"

namespace magcal {
namespace {

using test_support::BroadTrial;
using test_support::RealTrial;

constexpr int kDraws = 3;
constexpr double kLevelTiltDeg = 25.0;  // issue 13's level half
// Never confidently wrong: measured within this factor of the prediction (issue 13).
constexpr double kPredictionFactor = 2.0;
TEST(GravityRealTrials, LevelHalfRefusesOrPredictsItsError) {
  RealTrial trial;
  const test_support::TrialLoad load =
      test_support::load_broad_trial(BroadTrial::k02SlowRotation, &trial);
  if (load.status == test_support::TrialStatus::kAbsent) GTEST_SKIP() << load.message;
  ASSERT_TRUE(load.ok()) << load.message;
  const RealTrial level = test_support::level_part(trial, kLevelTiltDeg);
  for (int draw = 1; draw <= kDraws; ++draw) {
    const Samples samples = test_support::distorted_samples(
        level, test_support::draw_distortion(static_cast<std::uint64_t>(draw)));
    const FitSummary summary = fit(samples, FitOptions());
    EXPECT_TRUE(summary.gravity.attempted);
    std::printf("%s draw %d: %s; accelerometer: %s\n", level.name.c_str(), draw,
                summary.message.c_str(), summary.gravity.reason.c_str());
    if (!summary.ok()) {
      // The refusal carries the joint fit's reason.
      EXPECT_NE(summary.message.find("the accelerometer-aided fit: "), std::string::npos)
          << summary.message;
      continue;
    }
    const double measured =
        test_support::heading_error_deg(level, samples.raw, summary.calibration);
    std::printf("  measured %.3f deg, predicted %.3f\n", measured,
                summary.predicted_heading_error_deg);
    EXPECT_LE(measured, kPredictionFactor * summary.predicted_heading_error_deg)
        << "draw " << draw;
  }
}

}  // namespace
}  // namespace magcal
