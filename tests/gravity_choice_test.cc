// fit(const Samples&) with an accelerometer: the joint magnitude-and-dip fit and the
// model choice of src/gravity_choice.h (issue 13's "done when", synthetic part).
#include "gravity_choice.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "gravity_fit_scenarios.h"
#include "magcal/fit.h"
#include "magcal/samples.h"
#include "support/inertial_log.h"

namespace magcal::internal {
namespace {

using namespace gravity_test;  // NOLINT: the suite's scenarios

// Issue 13's level-only target: heading error at most 1 deg.
constexpr double kMaxLevelHeadingErrorDeg = 1.0;
// ... and the misalignment within 2x its bound (1-sigma RMS, the joint covariance).
constexpr double kMisalignmentBoundFactor = 2.0;

// The simulation as a log magcal_fit reads: magnetometer, accelerometer (m/s^2) and
// gyroscope (rad/s) columns.
Samples log_of(const Simulation& sim) {
  return test_support::inertial_log(sim.raw, sim.accel_mps2, sim.gyro_radps, sim.time_s);
}

double heading_error_deg(const Simulation& sim, const Calibration& c) {
  return gravity_test::heading_error_deg(sim, c.offset, c.soft_iron, c.rotation());
}

FitSummary magnitude_only_fit(const Samples& samples) {
  FitOptions options;
  options.accelerometer.use = false;
  return fit(samples, options);
}

// A scenario's log fitted with its accelerometer (`with`) and without (`alone`).
struct BothFits {
  Simulation sim;
  FitSummary with, alone;
};

BothFits both_fits(const Scenario& scenario) {
  BothFits out;
  out.sim = simulate_scenario(scenario);
  const Samples samples = log_of(out.sim);
  out.with = fit(samples, FitOptions());
  out.alone = magnitude_only_fit(samples);
  return out;
}

// Turning in place with tilts within +-25 deg, white noise, a homogeneous field and a
// 2 deg misalignment (gravity_fit_scenarios.h): fit() uses the accelerometer, its
// calibration is within 1 deg of heading and far better than the magnitude-only fit's,
// which cannot see the misalignment, and the misalignment is within 2x its bound.
TEST(GravityChoice, LevelOnlyLogCalibratesWithTheAccelerometer) {
  for (const auto& [seed, tilt] :
       {std::pair<std::uint64_t, double>{1, 25.0}, {2, 25.0}, {3, 10.0}, {4, 5.0}}) {
    Scenario scenario = turning_in_place(seed);
    scenario.max_tilt_deg = tilt;
    const BothFits fits = both_fits(scenario);
    const Simulation& sim = fits.sim;
    const FitSummary& summary = fits.with;
    const FitSummary& alone = fits.alone;
    ASSERT_TRUE(summary.ok()) << summary.message;
    ASSERT_TRUE(summary.gravity.used) << summary.gravity.reason;
    const double joint = heading_error_deg(sim, summary.calibration);
    const double magnitude = alone.calibration.Validate(nullptr)
                                 ? heading_error_deg(sim, alone.calibration)
                                 : std::nan("");
    const Eigen::AngleAxisd error(summary.calibration.rotation() *
                                  sim.body_R_mag.transpose());
    std::printf(
        "seed %llu, tilt %.0f: joint %.3f deg (predicted %.3f, noise %.3f), "
        "magnitude-only %s %.3f deg; misalignment error %.4f deg, bound %.4f deg; %s\n",
        static_cast<unsigned long long>(seed), tilt, joint,
        summary.predicted_heading_error_deg,
        summary.gravity.predicted_heading_error_noise_deg,
        alone.ok() ? "accepted" : "refused", magnitude, error.angle() / kDegToRad,
        summary.gravity.misalignment_sigma_deg, summary.gravity.reason.c_str());
    EXPECT_LE(joint, kMaxLevelHeadingErrorDeg);
    EXPECT_TRUE(!alone.ok() || magnitude > 10.0 * joint) << magnitude;
    EXPECT_LE(error.angle() / kDegToRad,
              kMisalignmentBoundFactor * summary.gravity.misalignment_sigma_deg);
    // Never confidently wrong: the measured error within 2x the prediction. (Not bounded
    // below: at 5 deg of tilt the prediction is 6x pessimistic, docs/gravity.md.)
    EXPECT_LE(joint, 2.0 * summary.predicted_heading_error_deg);
    // The calibration carries the alignment and the dip it was fitted with.
    ASSERT_TRUE(summary.calibration.alignment.has_value());
    ASSERT_TRUE(summary.calibration.dip.has_value());
    EXPECT_NEAR(summary.calibration.dip->degrees, 60.0, 0.5);
    EXPECT_EQ(summary.heading_envelope, FitSummary::HeadingEnvelope::kVertical);
  }
}

// --inclination fixes the dip of the joint fit (a known inclination, from the WMM).
TEST(GravityChoice, KnownInclinationIsPassedToTheJointFit) {
  const Simulation sim = simulate_scenario(turning_in_place(1));
  FitOptions options;
  options.inclination_deg = 60.0;
  const FitSummary summary = fit(log_of(sim), options);
  ASSERT_TRUE(summary.ok()) << summary.message;
  ASSERT_TRUE(summary.gravity.used) << summary.gravity.reason;
  EXPECT_TRUE(summary.gravity.dip_given);
  EXPECT_NEAR(summary.gravity.dip_deg, 60.0, 1e-9);
  ASSERT_TRUE(summary.calibration.dip.has_value());
  EXPECT_EQ(summary.calibration.dip->source, DipSource::kGiven);
  EXPECT_LE(heading_error_deg(sim, summary.calibration), kMaxLevelHeadingErrorDeg);
}

// AccelerometerOptions::use = false (magcal_fit --no-accel) turns the joint fit off.
TEST(GravityChoice, TurnedOffWithTheAccelerometer) {
  const Simulation sim = simulate_scenario(turning_in_place(1));
  const FitSummary summary = magnitude_only_fit(log_of(sim));
  EXPECT_FALSE(summary.gravity.attempted);
  EXPECT_FALSE(summary.gravity.used);
  EXPECT_FALSE(summary.calibration.alignment.has_value());
}

// A hand tumble: its few static samples (the joint fit needs 50) leave the magnitude-only
// fit in place, and the summary says why.
TEST(GravityChoice, FallsBackAndSaysWhy) {
  Scenario scenario;
  scenario.trajectory = Trajectory::kSmoothTumble;
  scenario.misaligned = false;
  const BothFits fits = both_fits(scenario);
  const FitSummary& summary = fits.with;
  const FitSummary& alone = fits.alone;
  ASSERT_TRUE(summary.ok()) << summary.message;
  EXPECT_TRUE(summary.gravity.attempted);
  std::printf("%s: %s\n", summary.gravity.status.c_str(), summary.gravity.reason.c_str());
  if (!summary.gravity.used) {
    EXPECT_EQ(summary.gravity.reason.rfind("not used: ", 0), 0u)
        << summary.gravity.reason;
    EXPECT_EQ(summary.calibration.offset, alone.calibration.offset);
  }
}

// A level vehicle (0.2 m/s) crossing a field that varies with position, with and
// without a 2 deg misalignment: never a confident wrong answer (accepted only with the
// measured heading error within 2x the prediction), and where the dip is inconsistent
// the summary names the field's variation. At 1 % the magnitude-only fit is kept, and
// the misalignment the inconsistent joint fit saw counts in its prediction (without it,
// 1.92 deg measured against 0.77 predicted); at 3 % both refuse.
TEST(GravityChoice, FieldVaryingWithPositionNeverConfidentlyWrong) {
  for (const double gradient : {0.005, 0.01, 0.03}) {
    for (const bool misaligned : {false, true}) {
      Scenario scenario = turning_in_place(7);
      scenario.speed_mps = 0.2;
      scenario.gradient_spread = gradient;
      scenario.misaligned = misaligned;
      const BothFits fits = both_fits(scenario);
      const FitSummary& summary = fits.with;
      const FitSummary::Gravity& g = summary.gravity;
      const double measured = heading_error_deg(fits.sim, summary.calibration);
      std::printf(
          "gradient %.3f, misaligned %d: %s, %.3f deg (predicted %.3f); joint %s, "
          "misalignment %.2f deg (sigma %.2f), chi2 %.2f\n",
          gradient, misaligned, summary.ok() ? "accepted" : "refused", measured,
          summary.predicted_heading_error_deg, g.status.c_str(), g.misalignment_deg,
          g.misalignment_sigma_deg, g.dip_chi2);
      if (summary.ok()) EXPECT_LE(measured, 2.0 * summary.predicted_heading_error_deg);
      if (g.status == "dip inconsistent") {
        EXPECT_NE(g.reason.find("a field varying with position"), std::string::npos)
            << g.reason;
      }
      if (gradient >= 0.03) {
        EXPECT_FALSE(summary.ok());
        EXPECT_EQ(g.status, "dip inconsistent");
      }
    }
  }
}

// Issue 12's model error on the level log (turning in place, 2 deg misalignment): a
// disturbance correlated in time (1 % of the field), an offset drift (1.6 uT over the
// log), a dwell (70 % of the samples at 5 attitudes). With the accelerometer the answer
// is never confidently wrong: accepted only with the measured heading error within 2x
// the prediction (measured: the disturbance and the drift refused, the joint dip
// inconsistent; the dwell accepted at 0.06-0.18 deg, predicted 0.12-0.15), while the
// magnitude-only fit accepts the dwell at 2.6-2.8 deg against 1.1-1.5 predicted (the
// misalignment it cannot see).
TEST(GravityChoice, ModelErrorNeverConfidentlyWrong) {
  for (int kind = 0; kind < 3; ++kind) {
    for (const std::uint64_t seed : {1, 2}) {
      Scenario scenario = turning_in_place(seed);
      if (kind == 0) scenario.disturbance_rms = 0.01;
      if (kind == 1) scenario.offset_drift = Eigen::Vector3d(1.0, -1.0, 0.5);
      if (kind == 2) scenario.dwell_fraction = 0.7;
      const BothFits fits = both_fits(scenario);
      const double measured = heading_error_deg(fits.sim, fits.with.calibration);
      std::printf("model error %d, seed %llu: %s, %.3f deg (predicted %.3f); joint %s\n",
                  kind, static_cast<unsigned long long>(seed),
                  fits.with.ok() ? "accepted" : "refused", measured,
                  fits.with.predicted_heading_error_deg,
                  fits.with.gravity.status.c_str());
      if (fits.with.ok()) {
        EXPECT_LE(measured, 2.0 * fits.with.predicted_heading_error_deg) << kind;
      }
    }
  }
}

TEST(GravityChoice, AccelerometerUnits) {
  Eigen::Matrix3Xd accel(3, 3);
  accel << 0.0, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0;
  EXPECT_DOUBLE_EQ(accel_in_mps2(accel, "g")(2, 0), 9.80665);
  EXPECT_DOUBLE_EQ(accel_in_mps2(1000.0 * accel, "mg")(2, 0), 9.80665);
  EXPECT_DOUBLE_EQ(accel_in_mps2(accel, "m/s^2")(2, 0), 1.0);
  // Counts: scaled so that the median |a| is g.
  EXPECT_NEAR(accel_in_mps2(4096.0 * accel, "counts").col(1).norm(), 9.80665, 1e-12);
}

}  // namespace
}  // namespace magcal::internal
