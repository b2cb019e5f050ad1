// Issue 12 on real recordings: the BROAD trials 02 and 21 (../shared/data/real), their
// magnetometer distorted by known S, b (tests/support/real_trial.h), calibrated by
// magcal with the trial's accelerometer and gyroscope, and judged under the optical
// attitude:
//   - magcal's heading error is at or below the best of the algebraic, calibrated-space
//     and orthogonal maximum-likelihood (time-weighted magcal) fits on every draw, and
//     its mean over the draws at or below the MotionCal-like fit's;
//   - it accepts the calibration, and the measured heading error lies within 2x of the
//     predicted one (0.5 <= measured / predicted <= 2);
//   - on every draw it meets issue 12's targets, the MotionCal figures of the issue's
//     table: 0.96 deg on trial 02, 2.68 on trial 21;
//   - with the accelerometer (issue 13) its heading error is no worse than the
//     magnitude-only fit's by more than 10 % (the gyroscope off in both);
//   - with the gyroscope (docs/gyroscope.md) it is below the magnitude-only fit's on
//     every draw, and the magnetometer's timing against the gyroscope, a property of
//     the IMU, agrees between the two trials.
// Skips with a message when the real data is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "magcal/fit.h"
#include "magcal/samples.h"
#include "support/peer_fits.h"
#include "support/real_trial.h"

namespace magcal {
namespace {

using test_support::BroadTrial;
using test_support::Distortion;
using test_support::PeerFit;
using test_support::RealTrial;

constexpr int kDraws = 3;

// Issue 12's table: MotionCal's heading error on the trial, degrees.
double motioncal_table_deg(BroadTrial trial) {
  return trial == BroadTrial::k02SlowRotation ? 0.96 : 2.68;
}

// The orthogonal maximum-likelihood fit of |h| (magcal's own refinement) with plain
// time weighting: what magcal did before the fit was direction-balanced.
PeerFit time_weighted_peer(const Samples& samples) {
  FitOptions options;
  options.weighting = Weighting::kTime;
  options.on_poor_quality = OnPoorQuality::kWarn;
  options.gyroscope.use = false;  // a magnitude-only peer
  const FitSummary summary = fit(samples, options);
  PeerFit peer;
  peer.method = "orthogonal ML (time-weighted)";
  peer.calibration = summary.calibration;
  peer.usable = summary.ok();
  peer.accepted = summary.ok();
  peer.message = summary.message;
  return peer;
}

class BroadTrials : public ::testing::TestWithParam<BroadTrial> {};

TEST_P(BroadTrials, BeatsThePeersAndPredictsItsError) {
  RealTrial trial;
  const test_support::TrialLoad load = test_support::load_broad_trial(GetParam(), &trial);
  if (load.status == test_support::TrialStatus::kAbsent) GTEST_SKIP() << load.message;
  ASSERT_TRUE(load.ok()) << load.message;
  double magcal_sum = 0.0, motioncal_sum = 0.0;
  for (int draw = 1; draw <= kDraws; ++draw) {
    const Distortion distortion =
        test_support::draw_distortion(static_cast<std::uint64_t>(draw));
    const Samples samples = test_support::distorted_samples(trial, distortion);
    const FitSummary summary = fit(samples, FitOptions());
    ASSERT_TRUE(summary.ok()) << "draw " << draw << ": " << summary.message;
    const double measured =
        test_support::heading_error_deg(trial, samples.raw, summary.calibration);
    const double predicted = summary.predicted_heading_error_deg;
    double best_peer = 1e9;
    std::string peer_figures;
    for (const PeerFit& peer : {test_support::algebraic_peer(samples.raw),
                                test_support::calibrated_space_peer(samples.raw),
                                time_weighted_peer(samples)}) {
      ASSERT_TRUE(peer.usable) << peer.method << ": " << peer.message;
      const double error =
          test_support::heading_error_deg(trial, samples.raw, peer.calibration);
      best_peer = std::min(best_peer, error);
      peer_figures += " " + peer.method + " " + std::to_string(error);
    }
    const PeerFit motioncal = test_support::motioncal_peer(samples.raw);
    ASSERT_TRUE(motioncal.usable) << motioncal.message;
    const double motioncal_error =
        test_support::heading_error_deg(trial, samples.raw, motioncal.calibration);
    std::printf(
        "%s draw %d: magcal %.3f deg (predicted %.3f over %s, ratio %.2f);%s; "
        "MotionCal-like %.3f\n",
        test_support::to_string(GetParam()), draw, measured, predicted,
        to_string(summary.heading_envelope), measured / predicted, peer_figures.c_str(),
        motioncal_error);
    EXPECT_TRUE(summary.gyroscope.used) << summary.gyroscope.reason;
    EXPECT_LE(measured, best_peer) << "draw " << draw << ":" << peer_figures;
    EXPECT_LE(measured, motioncal_table_deg(GetParam())) << "draw " << draw;
    EXPECT_GE(measured / predicted, 0.5) << "draw " << draw;
    EXPECT_LE(measured / predicted, 2.0) << "draw " << draw;
    magcal_sum += measured;
    motioncal_sum += motioncal_error;
  }
  EXPECT_LE(magcal_sum / kDraws, motioncal_sum / kDraws);
}

// fit() of one draw under two sets of options, both accepted, and their heading errors.
struct Compared {
  FitSummary with, alone;
  double with_deg = 0.0, alone_deg = 0.0;
};

Compared compare(const RealTrial& trial, int draw, const FitOptions& with,
                 const FitOptions& alone) {
  const Samples samples = test_support::distorted_samples(
      trial, test_support::draw_distortion(static_cast<std::uint64_t>(draw)));
  Compared out;
  out.with = fit(samples, with);
  out.alone = fit(samples, alone);
  EXPECT_TRUE(out.with.ok()) << out.with.message;
  EXPECT_TRUE(out.alone.ok()) << out.alone.message;
  out.with_deg =
      test_support::heading_error_deg(trial, samples.raw, out.with.calibration);
  out.alone_deg =
      test_support::heading_error_deg(trial, samples.raw, out.alone.calibration);
  return out;
}

// Issue 13: with the accelerometer (the joint fit of the magnitude and the dip, used
// where it holds) the heading error is no worse than the magnitude-only fit's by more
// than 10 %.
TEST_P(BroadTrials, AccelerometerNoWorseThanMagnitudeOnly) {
  constexpr double kMaxWorseRatio = 1.10;
  RealTrial trial;
  const test_support::TrialLoad load = test_support::load_broad_trial(GetParam(), &trial);
  if (load.status == test_support::TrialStatus::kAbsent) GTEST_SKIP() << load.message;
  ASSERT_TRUE(load.ok()) << load.message;
  FitOptions options;
  options.gyroscope.use = false;  // the accelerometer's effect alone
  FitOptions magnitude_only = options;
  magnitude_only.accelerometer.use = false;
  for (int draw = 1; draw <= kDraws; ++draw) {
    const Compared c = compare(trial, draw, options, magnitude_only);
    EXPECT_TRUE(c.with.gravity.attempted);
    std::printf("%s draw %d: with the accelerometer %.3f deg (%s), magnitude-only %.3f\n",
                test_support::to_string(GetParam()), draw, c.with_deg,
                c.with.gravity.reason.c_str(), c.alone_deg);
    EXPECT_LE(c.with_deg, kMaxWorseRatio * c.alone_deg) << "draw " << draw;
  }
}

// The gyroscope-aided fit against the magnitude-only one on the same draws.
TEST_P(BroadTrials, GyroscopeBeatsMagnitudeOnly) {
  RealTrial trial;
  const test_support::TrialLoad load = test_support::load_broad_trial(GetParam(), &trial);
  if (load.status == test_support::TrialStatus::kAbsent) GTEST_SKIP() << load.message;
  ASSERT_TRUE(load.ok()) << load.message;
  FitOptions magnitude_only;
  magnitude_only.gyroscope.use = false;
  for (int draw = 1; draw <= kDraws; ++draw) {
    const Compared c = compare(trial, draw, FitOptions(), magnitude_only);
    EXPECT_TRUE(c.with.gyroscope.used) << c.with.gyroscope.reason;
    std::printf("%s draw %d: with the gyroscope %.3f deg (%s), magnitude-only %.3f\n",
                test_support::to_string(GetParam()), draw, c.with_deg,
                c.with.gyroscope.reason.c_str(), c.alone_deg);
    EXPECT_LT(c.with_deg, c.alone_deg) << "draw " << draw;
  }
}

// The magnetometer's timing against the gyroscope is the IMU's: the same on both trials
// within 3 of their combined sigmas (with a floor of 0.1 sample periods, 1.4 ms, for what
// the motion itself may shift).
TEST(BroadTrialsTiming, TheTwoTrialsAgree) {
  double delay[2], sigma[2];
  int k = 0;
  for (const BroadTrial which :
       {BroadTrial::k02SlowRotation, BroadTrial::k21FastCombined}) {
    RealTrial trial;
    const test_support::TrialLoad load = test_support::load_broad_trial(which, &trial);
    if (load.status == test_support::TrialStatus::kAbsent) GTEST_SKIP() << load.message;
    ASSERT_TRUE(load.ok()) << load.message;
    const FitSummary summary =
        fit(test_support::distorted_samples(trial, test_support::draw_distortion(1)),
            FitOptions());
    ASSERT_TRUE(summary.gyroscope.used) << summary.gyroscope.reason;
    delay[k] = summary.gyroscope.delay_ms;
    sigma[k] = summary.gyroscope.delay_sigma_ms;
    std::printf("%s: timing %.2f ms (sigma %.2f)\n", test_support::to_string(which),
                delay[k], sigma[k]);
    ++k;
  }
  const double allowed = std::max(1.4, 3.0 * std::hypot(sigma[0], sigma[1]));
  EXPECT_LE(std::abs(delay[0] - delay[1]), allowed);
}

INSTANTIATE_TEST_SUITE_P(Real, BroadTrials,
                         ::testing::Values(BroadTrial::k02SlowRotation,
                                           BroadTrial::k21FastCombined),
                         [](const ::testing::TestParamInfo<BroadTrial>& info) {
                           return std::string(test_support::to_string(info.param));
                         });

}  // namespace
}  // namespace magcal
