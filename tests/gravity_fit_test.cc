#include "gravity_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <string>

#include "gravity_fit_scenarios.h"

namespace magcal::internal {
namespace {

using namespace gravity_test;  // NOLINT: the suite's scenarios

TEST(GravityFit, LevelOnlyRecoversHeadingAndMisalignment) {
  const Simulation sim = simulate_scenario(turning_in_place(1));
  const GravityFitResult fit = joint_fit(sim, magnitude_only(sim.raw).ellipsoid);
  std::printf("%s\n", fit.BriefReport().c_str());
  ASSERT_TRUE(fit.ok()) << fit.message;
  const double joint = heading_error_deg(sim, fit);
  const double alone = pipeline_heading_error_deg(sim);
  std::printf("heading error: joint %.3f deg (predicted %.3f), magnitude-only fit() %s\n",
              joint, fit.predicted_heading_error_deg,
              std::isnan(alone) ? "refused" : std::to_string(alone).c_str());
  // Issue 13: <= 1.0 deg. The magnitude-only fit accepts this level log (its verdict is
  // over the sweep about its axis) but cannot see the 2 deg misalignment between the
  // magnetometer and the body, which makes most of its 2.2 deg; the joint fit is far
  // below it.
  EXPECT_LE(joint, 1.0);
  EXPECT_TRUE(std::isnan(alone) || alone > 10.0 * joint) << alone;
  // The prediction is honest here (white noise as modelled): within 2x, as issue 13 asks
  // of the real trial.
  EXPECT_LE(joint, 2.0 * fit.predicted_heading_error_deg);
  ExpectMisalignmentWithin(sim, fit, 2.0);
}

// The dip's Sampson scaling (gravity_fit.h): with it the dip is unbiased on level-only
// data, where constant weights pulled it 0.2 deg (10 sigma) towards the vertical.
TEST(GravityFit, LevelOnlyDipUnbiased) {
  for (std::uint64_t seed : {2, 3}) {
    const Simulation sim = simulate_scenario(turning_in_place(seed));
    const GravityFitResult fit = joint_fit(sim, magnitude_only(sim.raw).ellipsoid);
    ASSERT_TRUE(fit.ok()) << fit.message;
    const double error = fit.dip_rad - 60.0 * kDegToRad;
    // 3 sigma: a fixed seed, and the bias was 10 sigma.
    EXPECT_LE(std::abs(error), 3.0 * std::sqrt(fit.covariance(12, 12))) << seed;
  }
}

// A slow vehicle (0.5 m/s, the sensor 0.1 m from the centre of rotation): the static
// samples' down is off by up to 0.5 deg from motion the thresholds let through, model
// error the white-noise prediction does not hold (measured 3x the prediction where the
// consistency check passes: the motion error is correlated in time, which the
// chi-square does not see, but the time-block sandwich does). The estimate stays within
// issue 13's target, whether the check passes or fires.
TEST(GravityFit, SlowVehicleNeverConfidentlyWrong) {
  for (std::uint64_t seed : {1, 2}) {
    Scenario scenario;
    scenario.seed = seed;
    const Simulation sim = simulate_scenario(scenario);
    const GravityFitResult fit = joint_fit(sim, magnitude_only(sim.raw).ellipsoid);
    const double joint = heading_error_deg(sim, fit);
    std::printf(
        "%s\nheading error %.3f deg (with the time-block sandwich predicted %.3f, "
        "z %.2f)\n",
        fit.BriefReport().c_str(), joint, fit.predicted_heading_error_structured_deg,
        fit.time_structure_z);
    EXPECT_TRUE(fit.ok() || fit.status == GravityFitStatus::kInconsistent) << fit.message;
    EXPECT_LE(joint, 1.0);
    // The time-block sandwich counts the motion error's correlation in time: where the
    // check passes (seed 2) the white-noise figure was 3.2x optimistic (0.10 against
    // 0.32 deg), the structured one is within issue 13's 2x (0.19).
    if (fit.ok()) EXPECT_LE(joint, 2.0 * fit.predicted_heading_error_structured_deg);
  }
}

// A field that varies with position (3 % over the sensor's positions, as in a lab) is
// told apart: the same motion in a homogeneous field is consistent, in the gradient the
// dip is not one number and the fit says so. The vehicle moves at 0.2 m/s with the
// sensor at its centre of rotation, so that it crosses the gradient (turning in place,
// position and heading go together and W, b absorb the gradient) while turning adds
// only v omega <= 0.04 m/s^2 to the static samples.
TEST(GravityFit, FieldVaryingWithPositionIsInconsistent) {
  for (double gradient : {0.0, 0.03}) {
    Scenario scenario = turning_in_place(7);
    scenario.speed_mps = 0.2;
    scenario.gradient_spread = gradient;
    const Simulation sim = simulate_scenario(scenario);
    const GravityFitResult fit = joint_fit(sim, magnitude_only(sim.raw).ellipsoid);
    std::printf("gradient %.2f: %s\n", gradient, fit.BriefReport().c_str());
    if (gradient == 0.0) {
      EXPECT_TRUE(fit.ok()) << fit.message;
    } else {
      EXPECT_EQ(fit.status, GravityFitStatus::kInconsistent) << fit.message;
      EXPECT_FALSE(fit.dip_consistent);
      EXPECT_NE(fit.message.find("magnitude-only"), std::string::npos) << fit.message;
    }
  }
}

// The degenerate solution (every sample near the gravity axis) is never returned as
// good: started from a W that squashes the horizontal field 3x, the fit either comes
// back to the truth or refuses (degenerate, or no convergence), dip free or known.
TEST(GravityFit, DegenerateSolutionNeverReturned) {
  const Simulation sim = simulate_scenario(turning_in_place(4));
  Ellipsoid squashed = magnitude_only(sim.raw).ellipsoid;
  squashed.shape = squashed.shape * Eigen::Vector3d(3.0, 3.0, 1.0).asDiagonal();
  squashed.shape = 0.5 * (squashed.shape + squashed.shape.transpose()).eval();
  for (bool known : {false, true}) {
    GravityFitOptions options;
    if (known) options.known_inclination_deg = 60.0;
    const GravityFitResult fit = joint_fit(sim, squashed, options);
    std::printf("%s\n", fit.BriefReport().c_str());
    if (fit.ok()) {
      EXPECT_LE(std::abs(fit.dip_rad / kDegToRad - 60.0), 1.0);
      EXPECT_LE(heading_error_deg(sim, fit), 1.0);
    } else {
      EXPECT_TRUE(fit.status == GravityFitStatus::kDegenerate ||
                  fit.status == GravityFitStatus::kNoConvergence)
          << fit.message;
    }
  }
}

TEST(GravityFit, RefusesWithoutStaticSamples) {
  const Simulation sim = simulate_scenario(turning_in_place(5));
  Eigen::Matrix3Xd moving = sim.accel_mps2;
  moving.row(0).array() += 3.0;  // 3 m/s^2 along x throughout
  const Eigen::VectorXd weights = Eigen::VectorXd::Ones(sim.raw.cols());
  const GravityFitResult fit =
      fit_with_gravity(sim.raw, moving, sim.gyro_radps, weights,
                       magnitude_only(sim.raw).ellipsoid, GravityFitOptions());
  EXPECT_EQ(fit.status, GravityFitStatus::kTooFewStatic);
  EXPECT_NE(fit.message.find("static"), std::string::npos);
  // The message gives the log's median |a| (10.39 here, with the 3 m/s^2 along x), so
  // that a stuck, unread or mis-scaled accelerometer shows, and the gyroscope's median
  // rate.
  EXPECT_NE(fit.message.find("the log's median |a| is 10.39"), std::string::npos)
      << fit.message;
  EXPECT_NE(fit.message.find("median |omega|"), std::string::npos) << fit.message;
  // An accelerometer whose readings never change (stuck, or never read) is named.
  const Eigen::Matrix3Xd stuck =
      Eigen::Vector3d(0.0, 0.0, 9.80665).replicate(1, sim.raw.cols());
  const GravityFitResult stuck_fit =
      fit_with_gravity(sim.raw, stuck, sim.gyro_radps, weights,
                       magnitude_only(sim.raw).ellipsoid, GravityFitOptions());
  EXPECT_EQ(stuck_fit.status, GravityFitStatus::kInvalidInput);
  EXPECT_NE(stuck_fit.message.find("accelerometer's noise could not be estimated"),
            std::string::npos)
      << stuck_fit.message;
}

TEST(GravityFit, BadInputIsNamed) {
  const Simulation sim = simulate_scenario(turning_in_place(6));
  const Ellipsoid start = magnitude_only(sim.raw).ellipsoid;
  const Eigen::VectorXd weights = Eigen::VectorXd::Ones(sim.raw.cols());
  const GravityFitResult short_accel =
      fit_with_gravity(sim.raw, sim.accel_mps2.leftCols(10), sim.gyro_radps, weights,
                       start, GravityFitOptions());
  EXPECT_EQ(short_accel.status, GravityFitStatus::kInvalidInput);
  EXPECT_NE(short_accel.message.find("accelerometer"), std::string::npos);
  GravityFitOptions bad;
  bad.max_abs_dip_deg = 95.0;
  const GravityFitResult bad_options =
      fit_with_gravity(sim.raw, sim.accel_mps2, sim.gyro_radps, weights, start, bad);
  EXPECT_EQ(bad_options.status, GravityFitStatus::kInvalidInput);
  EXPECT_NE(bad_options.message.find("max_abs_dip_deg"), std::string::npos);
}

// Full motion (a hand tumbling the device, no misalignment): the joint fit's heading
// error is no worse than the magnitude-only refinement's by more than 10 % (issue 13),
// or the fit falls back (then it is the magnitude-only one).
TEST(GravityFit, FullMotionNotWorseThanMagnitudeOnly) {
  for (std::uint64_t seed : {1, 2}) {
    Scenario scenario;
    scenario.trajectory = Trajectory::kSmoothTumble;
    scenario.misaligned = false;
    scenario.seed = seed;
    const Simulation sim = simulate_scenario(scenario);
    const MagnitudeOnly magnitude = magnitude_only(sim.raw);
    ASSERT_TRUE(magnitude.success);
    const GravityFitResult fit = joint_fit(sim, magnitude.ellipsoid);
    const double alone = heading_error_deg(sim, magnitude.ellipsoid);
    // A refused joint fit is a fall back to the magnitude-only one.
    const double joint = fit.ok() ? heading_error_deg(sim, fit) : alone;
    std::printf("%s\nfull motion: joint %.3f deg, magnitude-only %.3f deg\n",
                fit.BriefReport().c_str(), joint, alone);
    EXPECT_LE(joint, 1.1 * alone);
  }
}

}  // namespace
}  // namespace magcal::internal
