// The simulator's clocks (simulate.h): the gyroscope's samples are the body rate at the
// time stamps, so integrating them reproduces the orientations.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "magcal/simulate.h"

namespace magcal {
namespace {

constexpr std::int64_t kLogSamples = 14326;  // 143 s at 100 Hz

SimulationOptions noiseless(Trajectory trajectory) {
  SimulationOptions options;
  options.truth =
      make_distortion(Eigen::Vector3d(10, -20, 30), Eigen::Vector3d(1.2, 1.0, 0.8),
                      Eigen::Vector3d(0.3, -0.2, 0.1), 50.0);
  options.trajectory = trajectory;
  options.samples = kLogSamples;
  options.noise_sigma = 0.0;
  options.quantisation = 0.0;
  return options;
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

}  // namespace
}  // namespace magcal
