// The simulator's clocks (simulate.h): the gyroscope's samples are the body rate at the
// time stamps, so integrating them reproduces the orientations; mag_delay_s moves the
// magnetometer's samples against the time stamps, the accelerometer and gyroscope not.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "magcal/simulate.h"
#include "support/noiseless_simulation.h"

namespace magcal {
namespace {

constexpr std::int64_t kLogSamples = 14326;  // 143 s at 100 Hz

SimulationOptions noiseless(Trajectory trajectory) {
  return test_support::noiseless(trajectory, kLogSamples);
}

// Exp of a rotation vector as a unit quaternion.
Eigen::Quaterniond exp_rotation(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle == 0.0) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, v / angle));
}

// The body's turn from sample i to sample j the gyroscope measured: its rate less the
// bias, integrated sample to sample by the trapezoid rule over the time column,
// C_k+1 = C_k Exp(((w_k + w_k+1) / 2 - bias) dt_k), as the gyroscope-aided fit does.
Eigen::Quaterniond gyro_turn(const Simulation& simulation, const Eigen::Vector3d& bias,
                             Eigen::Index i, Eigen::Index j) {
  Eigen::Quaterniond turn = Eigen::Quaterniond::Identity();
  for (Eigen::Index k = i; k < j; ++k) {
    const double dt = simulation.time_s[static_cast<std::size_t>(k + 1)] -
                      simulation.time_s[static_cast<std::size_t>(k)];
    const Eigen::Vector3d rate =
        0.5 * (simulation.gyro_radps.col(k) + simulation.gyro_radps.col(k + 1)) - bias;
    turn = (turn * exp_rotation(rate * dt)).normalized();
  }
  return turn;
}

struct TurnError {
  double rms_rad = 0.0, max_rad = 0.0;
};

// Over every pair (i, i + steps): the angle between the gyroscope's turn and the true
// attitudes' relative orientation R_i^T R_i+steps.
TurnError gyro_turn_error(const Simulation& simulation, const Eigen::Vector3d& bias,
                          Eigen::Index steps) {
  TurnError error;
  const auto n = static_cast<Eigen::Index>(simulation.orientations.size());
  double squares = 0.0;
  Eigen::Index pairs = 0;
  for (Eigen::Index i = 0; i + steps < n; ++i) {
    const Eigen::Quaterniond truth =
        simulation.orientations[static_cast<std::size_t>(i)].conjugate() *
        simulation.orientations[static_cast<std::size_t>(i + steps)];
    const double angle = gyro_turn(simulation, bias, i, i + steps).angularDistance(truth);
    squares += angle * angle;
    error.max_rad = std::max(error.max_rad, angle);
    ++pairs;
  }
  error.rms_rad = std::sqrt(squares / static_cast<double>(pairs));
  return error;
}

// The default gyroscope noise integrated over `steps` samples by the trapezoid rule:
// dt sigma sqrt(steps - 1/2) per axis, RMS angle sqrt(3) times that.
double integrated_noise_rad(const SimulationOptions& options, Eigen::Index steps) {
  return SimulationOptions().gyro_noise_radps / options.rate_hz *
         std::sqrt(3.0 * (static_cast<double>(steps) - 0.5));
}

TEST(SimulateTiming, GyroscopeIntegratesToTheAttitudesOverOneSecond) {
  // Over every pair of samples 1 s apart at 100 Hz, the gyroscope's turn (trapezoid,
  // sample to sample, bias removed) against the true attitudes' R_i^T R_i+100.
  // Measured (seed 1, 14,326 samples): noise-free RMS 0.079 mrad (smooth-tumble) and
  // 0.126 mrad (level-vehicle), the trapezoid rule's own error at 100 Hz (about
  // dt^2 / 4 times the change of the angular acceleration; it does not grow with the
  // rate, so it looks like no timing offset); with the default noise, 0.360 and 0.374
  // mrad against 0.346 for the noise alone. A gyroscope read as the step after its
  // stamp (a half-sample, 5 ms shift) gave 5.5 and 1.6 mrad; a shift of 0.15 ms would
  // pass the noise-free bound no longer.
  for (Trajectory trajectory : {Trajectory::kSmoothTumble, Trajectory::kLevelVehicle}) {
    SimulationOptions options = noiseless(trajectory);
    options.inertial = true;
    const Eigen::Index steps = 100;
    const Simulation noisy = simulate(options);
    options.gyro_noise_radps = 0.0;
    const Simulation exact = simulate(options);
    const TurnError model = gyro_turn_error(exact, options.gyro_bias_radps, steps);
    const TurnError measured = gyro_turn_error(noisy, options.gyro_bias_radps, steps);
    const double noise = integrated_noise_rad(options, steps);
    std::printf(
        "%s: noise-free RMS %.3g rad (max %.3g); with noise %.3g (max %.3g); the "
        "noise alone %.3g\n",
        to_string(trajectory), model.rms_rad, model.max_rad, measured.rms_rad,
        measured.max_rad, noise);
    EXPECT_LT(model.rms_rad, 0.5 * noise) << to_string(trajectory);
    // With noise: the two in quadrature. The RMS over the log's 143 s of pairs has a
    // relative standard error of about 3 %; 15 % is 5 of them.
    EXPECT_NEAR(measured.rms_rad / std::hypot(noise, model.rms_rad), 1.0, 0.15)
        << to_string(trajectory);
  }
}

TEST(SimulateTiming, MisalignedMagnetometerSeesTheGyroscopesTurnInItsFrame) {
  // The gyroscope is in the body frame, the magnetometer in its own: between samples
  // i and j its field turns by body_R_mag^T (R_i^T R_j)^T body_R_mag.
  SimulationOptions options = noiseless(Trajectory::kSmoothTumble);
  options.inertial = true;
  options.gyro_noise_radps = 0.0;
  options.body_R_mag =
      Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Simulation simulation = simulate(options);
  const Eigen::Matrix3d& m = simulation.body_R_mag;
  const Eigen::Matrix3Xd h = simulation.truth.apply_batch(simulation.raw);
  const Eigen::Index steps = 100;
  double squares = 0.0, unaligned_squares = 0.0;
  Eigen::Index pairs = 0;
  for (Eigen::Index i = 0; i + steps < h.cols(); i += 10, ++pairs) {
    const Eigen::Matrix3d turn =
        gyro_turn(simulation, options.gyro_bias_radps, i, i + steps).toRotationMatrix();
    const Eigen::Vector3d expected = m.transpose() * turn.transpose() * m * h.col(i);
    const Eigen::Vector3d unaligned = turn.transpose() * h.col(i);
    const Eigen::Vector3d seen = h.col(i + steps);
    squares += std::pow(std::atan2(expected.cross(seen).norm(), expected.dot(seen)), 2);
    unaligned_squares +=
        std::pow(std::atan2(unaligned.cross(seen).norm(), unaligned.dot(seen)), 2);
  }
  const double rms = std::sqrt(squares / static_cast<double>(pairs));
  // The field direction's share of the turn's error, within the turn's own bound
  // (measured 0.064 mrad RMS).
  EXPECT_LT(rms, 0.5 * integrated_noise_rad(options, steps));
  // The body frame's turn misses by about the misalignment times the turn (measured
  // 28 mrad: 440 times as much).
  EXPECT_GT(std::sqrt(unaligned_squares / static_cast<double>(pairs)), 20.0 * rms);
}

// Options for a delay test: a smooth trajectory with the accelerometer and gyroscope,
// every noise off, the model-error scenarios that depend on time and position on.
SimulationOptions delay_options(Trajectory trajectory) {
  SimulationOptions options = noiseless(trajectory);
  options.samples = 3000;
  options.inertial = true;
  options.accel_noise_mps2 = 0.0;
  options.gyro_noise_radps = 0.0;
  options.gradient_spread = 0.02;
  options.disturbance_rms = 0.01;
  return options;
}

TEST(SimulateTiming, MagnetometerDelayOfTwoSamplesIsTheLogTwoSamplesOn) {
  // mag_delay_s = 0.02 at 100 Hz: sample i holds the field of the undelayed log's sample
  // i + 2 (its attitude, its position on the lever arm and the path, the disturbance
  // there), while the accelerometer and the gyroscope stay as they were.
  for (Trajectory trajectory : {Trajectory::kSmoothTumble, Trajectory::kLevelVehicle}) {
    SCOPED_TRACE(to_string(trajectory));
    const SimulationOptions plain_options = delay_options(trajectory);
    SimulationOptions options = plain_options;
    options.mag_delay_s = 0.02;
    const Simulation plain = simulate(plain_options);
    const Simulation delayed = simulate(options);
    EXPECT_EQ(delayed.mag_delay_s, 0.02);
    const Eigen::Index n = delayed.raw.cols();
    const double field = options.truth.field_strength;
    ASSERT_EQ(plain.mag_orientations.size(), plain.orientations.size());
    for (Eigen::Index i = 0; i < n; ++i) {
      const auto s = static_cast<std::size_t>(i);
      ASSERT_EQ(plain.mag_orientations[s].coeffs(), plain.orientations[s].coeffs());
      ASSERT_EQ(delayed.orientations[s].coeffs(), plain.orientations[s].coeffs());
      ASSERT_EQ(delayed.accel_mps2.col(i), plain.accel_mps2.col(i)) << i;
      ASSERT_EQ(delayed.gyro_radps.col(i), plain.gyro_radps.col(i)) << i;
      if (i + 2 >= n) continue;  // beyond the last sample: below
      ASSERT_EQ(delayed.mag_orientations[s].coeffs(), plain.orientations[s + 2].coeffs());
      ASSERT_LT((delayed.field_world.col(i) - plain.field_world.col(i + 2)).norm(),
                1e-12 * field)
          << i;
      ASSERT_LT((delayed.raw.col(i) - plain.raw.col(i + 2)).norm(), 1e-12 * field) << i;
    }
    // The last two: the last step's rate carried on for one and two more periods.
    const Eigen::Quaterniond& last = plain.orientations[static_cast<std::size_t>(n - 1)];
    const Eigen::AngleAxisd step(
        plain.orientations[static_cast<std::size_t>(n - 2)].conjugate() * last);
    for (int extra : {1, 2}) {
      const Eigen::Quaterniond expected =
          last * Eigen::AngleAxisd(extra * step.angle(), step.axis());
      EXPECT_LT(delayed.mag_orientations[static_cast<std::size_t>(n - 3 + extra)]
                    .angularDistance(expected),
                1e-12);
    }
  }
}

TEST(SimulateTiming, MagnetometerDelayBetweenSamplesFollowsTheMotion) {
  // The BROAD trials' delay, -10.7 ms: t_i - 1.07 periods, 93 % of the way from sample
  // i - 2 to sample i - 1 on the constant-rate step between them (a slerp), and before
  // the first sample at the first step's rate.
  const SimulationOptions plain_options = delay_options(Trajectory::kSmoothTumble);
  SimulationOptions options = plain_options;
  options.mag_delay_s = -0.0107;
  const Simulation delayed = simulate(options);
  const std::vector<Eigen::Quaterniond>& r = delayed.orientations;
  const Eigen::AngleAxisd first(r[0].conjugate() * r[1]);
  const double fraction = 1.0 - 0.07;
  const Eigen::Index n = delayed.raw.cols();
  double worst = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const Eigen::Quaterniond expected =
        i >= 2 ? r[s - 2].slerp(fraction, r[s - 1])
               : r[0] * Eigen::AngleAxisd((static_cast<double>(i) - 1.07) * first.angle(),
                                          first.axis());
    worst = std::max(worst, delayed.mag_orientations[s].angularDistance(expected));
  }
  EXPECT_LT(worst, 1e-12);
  // The samples are the field under those attitudes, in the magnetometer's frame.
  const Eigen::Matrix3Xd h = delayed.truth.apply_batch(delayed.raw);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d expected =
        delayed.mag_orientations[static_cast<std::size_t>(i)].conjugate() *
        delayed.field_world.col(i);
    ASSERT_LT((h.col(i) - expected).norm(), 1e-9 * options.truth.field_strength) << i;
  }
  // And the field is the undelayed one's, interpolated: the disturbance linearly, the
  // gradient at the lever arm's point on the slerped attitude, not on the chord
  // (measured: 1.4e-7 of the field apart at most).
  const Simulation plain = simulate(plain_options);
  for (Eigen::Index i = 2; i < n; ++i) {
    const Eigen::Vector3d between =
        plain.field_world.col(i - 2) +
        fraction * (plain.field_world.col(i - 1) - plain.field_world.col(i - 2));
    ASSERT_LT((delayed.field_world.col(i) - between).norm(),
              1e-6 * options.truth.field_strength)
        << i;
  }
}

TEST(SimulateTiming, MagnetometerDelayIsValidated) {
  SimulationOptions options = noiseless(Trajectory::kSmoothTumble);
  std::string error;
  for (double delay : {-0.999, -0.0107, 0.0, 0.02, 0.999}) {
    options.mag_delay_s = delay;
    EXPECT_TRUE(options.Validate(&error)) << delay << ": " << error;
  }
  for (double delay : {-1.0, 1.0, 5.0, std::nan(""), HUGE_VAL}) {
    options.mag_delay_s = delay;
    error.clear();
    EXPECT_FALSE(options.Validate(&error)) << delay;
    EXPECT_EQ(error.rfind("mag_delay_s must be finite and within (-1, 1) s", 0), 0u)
        << error;
  }
  for (Trajectory trajectory : {Trajectory::kTumble, Trajectory::kFigureEight,
                                Trajectory::kYawOnly, Trajectory::kCap}) {
    options = noiseless(trajectory);
    EXPECT_TRUE(options.Validate(&error)) << error;
    options.mag_delay_s = 0.01;
    error.clear();
    EXPECT_FALSE(options.Validate(&error)) << to_string(trajectory);
    EXPECT_EQ(error.rfind("mag_delay_s needs a motion between the samples", 0), 0u)
        << error;
  }
  options = noiseless(Trajectory::kLevelVehicle);
  options.mag_delay_s = -0.5;
  EXPECT_TRUE(options.Validate(&error)) << error;
}

}  // namespace
}  // namespace magcal
