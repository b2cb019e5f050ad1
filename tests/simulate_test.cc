#include "magcal/simulate.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "magcal/coverage.h"
#include "support/noiseless_simulation.h"

namespace magcal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::int64_t kSamples = 5000;

SimulationOptions noiseless(Trajectory trajectory) {
  return test_support::noiseless(trajectory, kSamples);
}

// Noise-free samples lie exactly on the truth's ellipsoid: |W (m - b)| = F, and the
// calibrated direction is the true direction.
void ExpectOnEllipsoid(const Simulation& simulation) {
  const Eigen::Matrix3Xd h = simulation.truth.apply_batch(simulation.raw);
  for (Eigen::Index i = 0; i < h.cols(); ++i) {
    ASSERT_NEAR(h.col(i).norm(), simulation.truth.field_strength, 1e-9);
    ASSERT_NEAR(simulation.directions.col(i).norm(), 1.0, 1e-12);
    ASSERT_LT((h.col(i) / simulation.truth.field_strength - simulation.directions.col(i))
                  .norm(),
              1e-9);
  }
}

class EveryTrajectory : public ::testing::TestWithParam<Trajectory> {};

TEST_P(EveryTrajectory, NoiselessSamplesLieOnTheTruth) {
  const Simulation simulation = simulate(noiseless(GetParam()));
  ASSERT_EQ(simulation.raw.cols(), kSamples);
  ASSERT_EQ(simulation.orientations.size(), static_cast<std::size_t>(kSamples));
  ExpectOnEllipsoid(simulation);
}

TEST_P(EveryTrajectory, SameSeedSameData) {
  SimulationOptions options = noiseless(GetParam());
  options.noise_sigma = 0.3;
  const Simulation a = simulate(options);
  const Simulation b = simulate(options);
  EXPECT_EQ(a.raw, b.raw);
  options.seed = 2;
  EXPECT_NE(simulate(options).raw, a.raw);
}

TEST_P(EveryTrajectory, NameRoundTrips) {
  Trajectory parsed;
  ASSERT_TRUE(parse_trajectory(to_string(GetParam()), &parsed));
  EXPECT_EQ(parsed, GetParam());
}

INSTANTIATE_TEST_SUITE_P(Simulate, EveryTrajectory,
                         ::testing::Values(Trajectory::kTumble, Trajectory::kFigureEight,
                                           Trajectory::kYawOnly,
                                           Trajectory::kUpperHemisphere, Trajectory::kCap,
                                           Trajectory::kSmoothTumble,
                                           Trajectory::kLevelVehicle),
                         [](const ::testing::TestParamInfo<Trajectory>& info) {
                           std::string name = to_string(info.param);
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

TEST(Simulate, YawOnlyKeepsTheTiltLimit) {
  SimulationOptions options = noiseless(Trajectory::kYawOnly);
  options.max_tilt_deg = 20.0;
  const Simulation simulation = simulate(options);
  for (const Eigen::Quaterniond& q : simulation.orientations) {
    const Eigen::Vector3d body_z_world = q * Eigen::Vector3d::UnitZ();
    // Pitch and roll each within 20 deg bound the tilt of body z by acos(cos^2 20deg).
    EXPECT_GE(body_z_world.z(), std::pow(std::cos(20.0 * kPi / 180.0), 2) - 1e-12);
  }
}

TEST(Simulate, UpperHemisphereWithVerticalFieldGivesUpperHemisphereDirections) {
  SimulationOptions options = noiseless(Trajectory::kUpperHemisphere);
  options.inclination_deg = -90.0;
  const Simulation simulation = simulate(options);
  EXPECT_GE(simulation.directions.row(2).minCoeff(), -1e-12);
  // Uniform in area on the hemisphere: the mean of z is 1/2 (std of z is 1/sqrt(12),
  // so 5 standard errors at 5000 samples is 0.02).
  EXPECT_NEAR(simulation.directions.row(2).mean(), 0.5, 0.02);
}

TEST(Simulate, CapStaysWithinItsHalfAngle) {
  SimulationOptions options = noiseless(Trajectory::kCap);
  options.cap_half_angle_deg = 60.0;
  const Simulation simulation = simulate(options);
  const Eigen::Vector3d centre = simulation.directions.rowwise().mean().normalized();
  double widest = 0.0;
  for (Eigen::Index i = 0; i < simulation.directions.cols(); ++i) {
    widest = std::max(widest, std::acos(std::clamp(
                                  simulation.directions.col(i).dot(centre), -1.0, 1.0)));
  }
  // The mean direction of a uniform cap is its axis up to sampling error (~1 deg here).
  EXPECT_LT(widest * 180.0 / kPi, 61.5);
  EXPECT_GT(widest * 180.0 / kPi, 58.0);
}

TEST(Simulate, TumbleCoversTheSphereUniformly) {
  const Simulation simulation = simulate(noiseless(Trajectory::kTumble));
  // Uniform on the sphere: mean 0 and second moment I/3 for each axis; standard errors
  // at 5000 samples are about 0.008 and 0.004, so 5 sigma is 0.04 and 0.02.
  const Eigen::Vector3d mean = simulation.directions.rowwise().mean();
  const Eigen::Matrix3d second =
      simulation.directions * simulation.directions.transpose() / kSamples;
  EXPECT_LT(mean.cwiseAbs().maxCoeff(), 0.04);
  EXPECT_LT((second - Eigen::Matrix3d::Identity() / 3.0).cwiseAbs().maxCoeff(), 0.02);
}

TEST(Simulate, NoiseHasTheRequestedSigma) {
  SimulationOptions options = noiseless(Trajectory::kTumble);
  options.noise_sigma = 0.5;
  const Simulation noisy = simulate(options);
  options.noise_sigma = 0.0;
  const Simulation clean = simulate(options);
  // Same seed: orientations are drawn before noise in each sample, so they differ; use
  // the distance of each noisy sample from the truth's noise-free point instead.
  const Eigen::Matrix3d shape =
      options.truth.field_strength * options.truth.soft_iron.inverse();
  const Eigen::Matrix3Xd expected =
      (shape * noisy.directions).colwise() + options.truth.offset;
  const double sigma = std::sqrt((noisy.raw - expected).squaredNorm() / (3.0 * kSamples));
  // Standard error of a sigma estimate from 15000 values: sigma / sqrt(2 * 15000).
  EXPECT_NEAR(sigma, 0.5, 5.0 * 0.5 / std::sqrt(2.0 * 3 * kSamples));
  EXPECT_EQ(clean.raw.cols(), kSamples);
}

TEST(Simulate, QuantisationGivesMultiplesOfTheStep) {
  SimulationOptions options = noiseless(Trajectory::kTumble);
  options.quantisation = 0.15;
  const Simulation simulation = simulate(options);
  for (Eigen::Index i = 0; i < simulation.raw.size(); ++i) {
    const double counts = simulation.raw(i) / 0.15;
    ASSERT_NEAR(counts, std::round(counts), 1e-6);
  }
}

TEST(Simulate, OutlierBurstsMarkTheRequestedFraction) {
  SimulationOptions options = noiseless(Trajectory::kTumble);
  options.outlier_fraction = 0.02;
  options.outlier_burst_length = 20;
  const Simulation simulation = simulate(options);
  const auto marked =
      std::count(simulation.outlier.begin(), simulation.outlier.end(), true);
  EXPECT_EQ(marked, 100);
  const Eigen::Matrix3Xd h = simulation.truth.apply_batch(simulation.raw);
  for (Eigen::Index i = 0; i < h.cols(); ++i) {
    const bool on_surface = std::abs(h.col(i).norm() - 50.0) < 1e-9;
    EXPECT_EQ(on_surface, !simulation.outlier[static_cast<std::size_t>(i)])
        << "sample " << i;
  }
}

TEST(Simulate, ThesisTruthHasTheThesisEllipsoid) {
  const Calibration truth = thesis_truth();
  EXPECT_TRUE(truth.offset.isApprox(Eigen::Vector3d(-14.2737, 0.3695, -74.5737)));
  // Semi-axes of the raw ellipsoid are F / eigenvalues(W).
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(truth.soft_iron);
  Eigen::Vector3d radii = (truth.field_strength * eigen.eigenvalues().cwiseInverse());
  std::sort(radii.data(), radii.data() + 3);
  EXPECT_NEAR(radii(0), 42.8517, 1e-9);
  EXPECT_NEAR(radii(1), 47.0252, 1e-9);
  EXPECT_NEAR(radii(2), 47.8603, 1e-9);
  EXPECT_NEAR(truth.soft_iron.determinant(), 1.0, 1e-12);
  // Rotated: not diagonal.
  EXPECT_GT(std::abs(truth.soft_iron(0, 1)), 1e-3);
  std::string error;
  EXPECT_TRUE(truth.Validate(&error)) << error;
}

// --- The smooth trajectories, the model-error scenarios and the inertial sensors ---

constexpr double kDegToRad = kPi / 180.0;
// A log as the issue's: 14,326 samples at 100 Hz (143 s).
constexpr std::int64_t kLogSamples = 14326;
// Long logs for the statistics of correlated processes: 4000 s at 100 Hz.
constexpr std::int64_t kLongSamples = 400000;

Eigen::Vector3d field_direction(const SimulationOptions& options) {
  const double inclination = options.inclination_deg * kDegToRad;
  return Eigen::Vector3d(std::cos(inclination), 0.0, -std::sin(inclination));
}

// 3 x (N - 1) body rates between successive orientations, rad/s: column i takes
// orientation i to i + 1 over dt.
Eigen::Matrix3Xd true_rates(const Simulation& simulation, double dt) {
  const auto n = static_cast<Eigen::Index>(simulation.orientations.size());
  Eigen::Matrix3Xd rates(3, std::max<Eigen::Index>(n - 1, 0));
  for (Eigen::Index i = 0; i + 1 < n; ++i) {
    const Eigen::AngleAxisd step(
        simulation.orientations[static_cast<std::size_t>(i)].conjugate() *
        simulation.orientations[static_cast<std::size_t>(i + 1)]);
    rates.col(i) = step.axis() * (step.angle() / dt);
  }
  return rates;
}

// Noise-free, drift-free samples follow the field simulated: truth.apply(m) is
// h = body_R_mag^T R^T f for each sample's field f, and directions is h / |h|.
void ExpectRawFollowsTheField(const Simulation& simulation) {
  const Eigen::Matrix3Xd h = simulation.truth.apply_batch(simulation.raw);
  const double tolerance = 1e-9 * simulation.truth.field_strength;
  for (Eigen::Index i = 0; i < h.cols(); ++i) {
    const Eigen::Vector3d expected =
        simulation.body_R_mag.transpose() *
        (simulation.orientations[static_cast<std::size_t>(i)].conjugate() *
         simulation.field_world.col(i));
    ASSERT_LT((h.col(i) - expected).norm(), tolerance) << "sample " << i;
    ASSERT_LT((simulation.directions.col(i) - expected.normalized()).norm(), 1e-9);
  }
}

// Autocorrelation at `lag` samples of zero-mean series (one per row), pooled over rows.
double autocorrelation(const Eigen::MatrixXd& series, Eigen::Index lag) {
  const Eigen::Index n = series.cols();
  const double at_lag =
      (series.leftCols(n - lag).array() * series.rightCols(n - lag).array()).sum() /
      static_cast<double>(n - lag);
  return at_lag / (series.squaredNorm() / static_cast<double>(n));
}

TEST(Simulate, OptionsValidateTheirRanges) {
  std::string error;
  EXPECT_TRUE(noiseless(Trajectory::kTumble).Validate(&error)) << error;
  const struct {
    void (*change)(SimulationOptions*);
    const char* message;
  } kCases[] = {
      {[](SimulationOptions* o) { o->dwell_fraction = 1.0; },
       "dwell_fraction must be in"},
      {[](SimulationOptions* o) { o->gradient_spread = 0.6; },
       "gradient_spread must be in"},
      {[](SimulationOptions* o) { o->disturbance_correlation_s = 0.0; },
       "disturbance_correlation_s must be in"},
      {[](SimulationOptions* o) { o->lever_arm_m.x() = std::nan(""); },
       "lever_arm_m (largest axis) must be in"},
      {[](SimulationOptions* o) { o->rate_hz = -1.0; }, "rate_hz must be in"},
      {[](SimulationOptions* o) { o->body_R_mag(0, 1) = 0.1; },
       "body_R_mag must be a rotation"},
      {[](SimulationOptions* o) { o->body_R_mag = -Eigen::Matrix3d::Identity(); },
       "body_R_mag must be a rotation"},
      {[](SimulationOptions* o) {
         o->gradient_spread = 0.02;
         o->lever_arm_m.setZero();
         o->wander_m = 0.0;
       },
       "gradient_spread needs a moving sensor"},
      {[](SimulationOptions* o) {
         o->trajectory = Trajectory::kFigureEight;
         o->inertial = true;
       },
       "inertial: the figure-eight"},
      {[](SimulationOptions* o) { o->truth.field_strength = -1.0; }, "truth: "},
  };
  for (const auto& c : kCases) {
    SimulationOptions options = noiseless(Trajectory::kTumble);
    c.change(&options);
    error.clear();
    EXPECT_FALSE(options.Validate(&error)) << c.message;
    EXPECT_EQ(error.rfind(c.message, 0), 0u) << error;
    EXPECT_FALSE(options.Validate(nullptr));
  }
}

TEST(Simulate, ScenariosLeaveTheMotionAndTheNoiseAsTheyWere) {
  // Each scenario draws from a stream of its own: the same seed gives the same motion
  // and noise with or without it, so a test can compare like with like.
  for (Trajectory trajectory : {Trajectory::kTumble, Trajectory::kSmoothTumble}) {
    SimulationOptions plain = noiseless(trajectory);
    plain.noise_sigma = 0.3;
    const Simulation base = simulate(plain);
    SimulationOptions changed = plain;
    changed.gradient_spread = 0.02;
    changed.disturbance_rms = 0.01;
    changed.offset_drift = Eigen::Vector3d(1.0, -2.0, 0.5);
    changed.inertial = true;
    const Simulation other = simulate(changed);
    ASSERT_EQ(other.orientations.size(), base.orientations.size());
    for (std::size_t i = 0; i < base.orientations.size(); ++i) {
      ASSERT_EQ(other.orientations[i].coeffs(), base.orientations[i].coeffs()) << i;
    }
    // The noise is the same draw: what differs is the field's and the offset's change.
    const Eigen::Matrix3d shape = plain.truth.soft_iron.inverse();
    const Eigen::Index n = base.raw.cols();
    for (Eigen::Index i = 0; i < n; ++i) {
      const double t = static_cast<double>(i) / static_cast<double>(n - 1) - 0.5;
      const Eigen::Vector3d field_change =
          base.orientations[static_cast<std::size_t>(i)].conjugate() *
          (other.field_world.col(i) - base.field_world.col(i));
      const Eigen::Vector3d expected = shape * field_change + t * changed.offset_drift;
      ASSERT_LT((other.raw.col(i) - base.raw.col(i) - expected).norm(), 1e-9) << i;
    }
    EXPECT_EQ(base.accel_mps2.cols(), 0);
    EXPECT_EQ(other.accel_mps2.cols(), n);
  }
}

TEST(Simulate, SmoothTumbleCoversTheSphere) {
  // "Covers the sphere" as the fit judges it: over 10 seeds of a 143 s log, at least
  // 80 % of the 100 coverage cells (the fit's gate is 50 %) and no weak axis (every
  // spread above CoverageOptions::weak_spread, 0.3). Measured: 90-100 % and weakest
  // spread 0.57-0.88 over 20 seeds.
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SimulationOptions options = noiseless(Trajectory::kSmoothTumble);
    options.samples = kLogSamples;
    options.seed = seed;
    const Coverage coverage = compute_coverage(simulate(options).directions);
    EXPECT_GE(coverage.fraction, 0.8) << "seed " << seed;
    EXPECT_TRUE(coverage.weak_axes.empty()) << "seed " << seed;
  }
}

TEST(Simulate, SmoothTumbleTurnsSmoothly) {
  SimulationOptions options = noiseless(Trajectory::kSmoothTumble);
  options.samples = kLogSamples;
  const Simulation simulation = simulate(options);
  const double largest_step =
      true_rates(simulation, 1.0 / options.rate_hz).colwise().norm().maxCoeff();
  // |w| is chi-distributed with RMS 1 rad/s (axis sigma 0.58): above 5 rad/s, 8.7 axis
  // sigmas, never happens; kTumble's independent draws turn by ~2 rad a sample.
  EXPECT_LT(largest_step, 5.0);
}

TEST(Simulate, SmoothTumbleRateHasItsRmsAndCorrelationTime) {
  SimulationOptions options = noiseless(Trajectory::kSmoothTumble);
  options.samples = kLongSamples;
  const Simulation simulation = simulate(options);
  const double dt = 1.0 / options.rate_hz;
  const Eigen::MatrixXd rate = true_rates(simulation, dt);
  const double rms = std::sqrt(rate.squaredNorm() / static_cast<double>(rate.cols()));
  // The autocorrelation is (1 + 2|t|/tau) exp(-2|t|/tau), whose square integrates to
  // 1.25 tau: a mean square over T = 4000 s has relative standard error
  // sqrt(2 * 1.25 tau / (3 T)) = 1.4 % (3 axes), so the RMS 0.7 %; 4 sigma is 2.9 %.
  EXPECT_NEAR(rms, options.angular_rate_rms_radps, 0.029);
  // At lag tau the autocorrelation is 3 exp(-2) = 0.406 (0.74 or 0.09 were tau off by
  // 2x); Bartlett's formula bounds its standard error by 0.020 here; 4 sigma 0.08.
  const auto lag = static_cast<Eigen::Index>(options.angular_rate_correlation_s / dt);
  EXPECT_NEAR(autocorrelation(rate, lag), 3.0 * std::exp(-2.0), 0.08);
}

// A level-vehicle log with noise-free inertial sensors, the sensor at the vehicle's
// reference point (no lever arm).
SimulationOptions exact_vehicle(double max_tilt_deg) {
  SimulationOptions options = noiseless(Trajectory::kLevelVehicle);
  options.samples = kLogSamples;
  options.max_tilt_deg = max_tilt_deg;
  options.lever_arm_m.setZero();
  options.inertial = true;
  options.accel_noise_mps2 = 0.0;
  options.gyro_noise_radps = 0.0;
  return options;
}

TEST(Simulate, LevelVehicleTurnsAllRoundAtSmallTilts) {
  const SimulationOptions options = exact_vehicle(25.0);
  const Simulation simulation = simulate(options);
  std::vector<int> sectors(12, 0);  // headings of the body x axis, 30 degrees each
  double lateral_squares = 0.0;
  for (std::size_t i = 0; i < simulation.orientations.size(); ++i) {
    const Eigen::Quaterniond& q = simulation.orientations[i];
    // Pitch and roll each within 25 deg bound the tilt of body z by acos(cos^2 25deg).
    ASSERT_GE((q * Eigen::Vector3d::UnitZ()).z(),
              std::pow(std::cos(options.max_tilt_deg * kDegToRad), 2) - 1e-12);
    const Eigen::Vector3d forward = q * Eigen::Vector3d::UnitX();
    const double heading = std::atan2(forward.y(), forward.x());
    ++sectors[static_cast<std::size_t>((heading + kPi) / (2.0 * kPi) * 12.0) % 12];
    const Eigen::Vector3d motion =
        q * simulation.accel_mps2.col(static_cast<Eigen::Index>(i)) -
        options.gravity_mps2 * Eigen::Vector3d::UnitZ();
    lateral_squares += motion.head<2>().squaredNorm();
    // The path is level: no vertical acceleration without a lever arm.
    ASSERT_LT(std::abs(motion.z()), 1e-6);
  }
  EXPECT_EQ(std::count(sectors.begin(), sectors.end(), 0), 0);
  // A car turning: lateral acceleration speed x yaw rate, about 5 m/s x 0.3 rad/s =
  // 1.5 m/s^2 RMS (speed +-25 %, plus the longitudinal part); within 2x of that.
  const double horizontal_rms =
      std::sqrt(lateral_squares / static_cast<double>(simulation.orientations.size()));
  EXPECT_GT(horizontal_rms, 0.75);
  EXPECT_LT(horizontal_rms, 3.0);
}

TEST(Simulate, LevelVehicleAccelerationIsTheTurnTheGyroscopeSees) {
  // Centripetal acceleration = yaw rate x velocity: the accelerometer (from the
  // positions) and the gyroscope (from the orientations) agree on the turn, sign
  // included. Level (no tilt), so that the world z rate is the yaw rate: with tilts it
  // has a roll rate x sin(pitch) part as well (10 % here at 20 deg).
  const SimulationOptions options = exact_vehicle(0.0);
  const Simulation simulation = simulate(options);
  const double dt = 1.0 / options.rate_hz;
  double error_squares = 0.0, centripetal_squares = 0.0;
  for (Eigen::Index i = 1; i + 1 < simulation.positions_m.cols(); ++i) {
    const Eigen::Quaterniond& q = simulation.orientations[static_cast<std::size_t>(i)];
    const Eigen::Vector3d velocity =
        (simulation.positions_m.col(i + 1) - simulation.positions_m.col(i - 1)) /
        (2 * dt);
    const Eigen::Vector3d rate_world =
        q * (simulation.gyro_radps.col(i) - options.gyro_bias_radps);
    const Eigen::Vector3d normal = Eigen::Vector3d::UnitZ().cross(velocity.normalized());
    const double centripetal = rate_world.z() * velocity.norm();
    const double measured = normal.dot(q * simulation.accel_mps2.col(i));
    error_squares += (measured - centripetal) * (measured - centripetal);
    centripetal_squares += centripetal * centripetal;
  }
  // What is left is the finite differences' error (both central, about t_i), second
  // order in dt: 0.23 % measured, for 4 s turns at 100 Hz.
  EXPECT_LT(std::sqrt(error_squares / centripetal_squares), 0.01);
}

TEST(Simulate, GradientVariesTheFieldByTheRequestedSpread) {
  for (Trajectory trajectory :
       {Trajectory::kSmoothTumble, Trajectory::kTumble, Trajectory::kLevelVehicle}) {
    for (double spread : {0.01, 0.02, 0.03}) {
      SimulationOptions options = noiseless(trajectory);
      options.samples = kLogSamples;
      options.gradient_spread = spread;
      const Simulation simulation = simulate(options);
      const Eigen::Matrix3d& gradient = simulation.field_gradient;
      // A real field's gradient: symmetric (curl-free) and traceless (divergence-free).
      EXPECT_LT((gradient - gradient.transpose()).norm(), 1e-12 * gradient.norm());
      EXPECT_LT(std::abs(gradient.trace()), 1e-12 * gradient.norm());
      // f = f0 + G (p - p_mean), and its magnitude spreads by the fraction asked for
      // (scale_gradient solves for it to 1e-12 relative).
      const double field = options.truth.field_strength;
      const Eigen::Vector3d mean = simulation.positions_m.rowwise().mean();
      const Eigen::Matrix3Xd expected =
          (gradient * (simulation.positions_m.colwise() - mean)).colwise() +
          field * field_direction(options);
      EXPECT_LT((simulation.field_world - expected).cwiseAbs().maxCoeff(), 1e-9 * field);
      const Eigen::VectorXd magnitude = simulation.field_world.colwise().norm();
      EXPECT_NEAR((magnitude.maxCoeff() - magnitude.minCoeff()) / field, spread, 1e-9)
          << to_string(trajectory);
      ExpectRawFollowsTheField(simulation);
    }
  }
}

TEST(Simulate, DisturbanceHasItsRmsAndCorrelationTime) {
  SimulationOptions options = noiseless(Trajectory::kSmoothTumble);
  options.samples = kLongSamples;
  options.disturbance_rms = 0.01;
  options.disturbance_correlation_s = 3.0;
  const Simulation simulation = simulate(options);
  const double field = options.truth.field_strength;
  const Eigen::MatrixXd disturbance =
      simulation.field_world.colwise() - field * field_direction(options);
  const double rms =
      std::sqrt(disturbance.squaredNorm() / static_cast<double>(kLongSamples));
  // An exponential autocorrelation's square integrates to tau: a mean square over
  // T = 4000 s has relative standard error sqrt(2 tau / (3 T)) = 2.2 % (3 axes), the
  // RMS half that; 4 sigma is 4.5 %.
  const double duration = kLongSamples / options.rate_hz;
  const double tau = options.disturbance_correlation_s;
  EXPECT_NEAR(rms / (options.disturbance_rms * field), 1.0,
              4.0 * 0.5 * std::sqrt(2.0 * tau / (3.0 * duration)));
  // At lag tau the autocorrelation is exp(-1). Bartlett's variance for an AR(1) of
  // pole phi at lag k: ((1 + phi^2)(1 - phi^2k) / (1 - phi^2) - 2k phi^2k) / N.
  const auto lag = static_cast<Eigen::Index>(tau * options.rate_hz);
  const double phi = std::exp(-1.0 / (tau * options.rate_hz));
  const double phi_2k = std::pow(phi, 2.0 * static_cast<double>(lag));
  const double variance = ((1 + phi * phi) * (1 - phi_2k) / (1 - phi * phi) -
                           2.0 * static_cast<double>(lag) * phi_2k) /
                          (3.0 * static_cast<double>(kLongSamples));
  EXPECT_NEAR(autocorrelation(disturbance, lag), std::exp(-1.0),
              4.0 * std::sqrt(variance));
  ExpectRawFollowsTheField(simulation);
}

TEST(Simulate, DwellHoldsTheRequestedFractionAtTheRequestedAttitudes) {
  for (Trajectory trajectory : {Trajectory::kTumble, Trajectory::kSmoothTumble}) {
    SimulationOptions options = noiseless(trajectory);
    options.samples = kLogSamples;
    options.noise_sigma = 0.3;
    options.dwell_fraction = 0.7;
    options.dwell_attitudes = 5;
    const Simulation simulation = simulate(options);
    std::vector<std::int64_t> holds;  // the length of each run of held samples
    for (std::size_t i = 0; i < simulation.dwell.size(); ++i) {
      const bool same = i > 0 && simulation.orientations[i].coeffs() ==
                                     simulation.orientations[i - 1].coeffs();
      ASSERT_EQ(same, simulation.dwell[i]) << "sample " << i;
      if (simulation.dwell[i]) {
        if (!simulation.dwell[i - 1]) holds.push_back(0);
        ++holds.back();
        // The noise goes on while the attitude is held.
        ASSERT_NE(simulation.raw.col(static_cast<Eigen::Index>(i)),
                  simulation.raw.col(static_cast<Eigen::Index>(i - 1)));
      }
    }
    ASSERT_EQ(holds.size(), 5u) << to_string(trajectory);
    const std::int64_t held =
        std::accumulate(holds.begin(), holds.end(), std::int64_t{0});
    EXPECT_EQ(held, std::llround(0.7 * kLogSamples));
    // Nearly equal holds (integer division), and moving stretches between them.
    EXPECT_LE(*std::max_element(holds.begin(), holds.end()) -
                  *std::min_element(holds.begin(), holds.end()),
              1);
    EXPECT_FALSE(simulation.dwell.front());
    EXPECT_FALSE(simulation.dwell.back());
  }
}

TEST(Simulate, OffsetDriftsLinearlyAboutTheMidLogOffset) {
  SimulationOptions options = noiseless(Trajectory::kSmoothTumble);
  options.samples = 1001;  // odd: a middle sample
  options.offset_drift = Eigen::Vector3d(2.0, -1.0, 0.5);
  const Simulation simulation = simulate(options);
  // The offset each sample saw: m - W^-1 h, h from the true field.
  auto offset_at = [&](Eigen::Index i) -> Eigen::Vector3d {
    const Eigen::Vector3d h =
        simulation.orientations[static_cast<std::size_t>(i)].conjugate() *
        simulation.field_world.col(i);
    return simulation.raw.col(i) - options.truth.soft_iron.inverse() * h;
  };
  const Eigen::Vector3d& b = options.truth.offset;
  EXPECT_LT((offset_at(0) - (b - options.offset_drift / 2)).norm(), 1e-9);
  EXPECT_LT((offset_at(500) - b).norm(), 1e-9);
  EXPECT_LT((offset_at(1000) - (b + options.offset_drift / 2)).norm(), 1e-9);
  EXPECT_LT((offset_at(250) - (b - options.offset_drift / 4)).norm(), 1e-9);
  EXPECT_TRUE(simulation.truth.offset.isApprox(b));  // the truth: the mid-log offset
}

TEST(Simulate, AccelerometerAtRestReadsGravityAlongUp) {
  SimulationOptions options = noiseless(Trajectory::kTumble);
  options.inertial = true;
  options.accel_noise_mps2 = 0.0;
  options.gyro_noise_radps = 0.0;
  Simulation simulation = simulate(options);
  for (std::size_t i = 0; i < simulation.orientations.size(); ++i) {
    const Eigen::Vector3d up =
        simulation.orientations[i].conjugate() * Eigen::Vector3d::UnitZ();
    const auto c = static_cast<Eigen::Index>(i);
    ASSERT_LT((simulation.accel_mps2.col(c) - options.gravity_mps2 * up).norm(), 1e-12);
    // Poses at rest: the gyroscope reads its bias.
    ASSERT_EQ(simulation.gyro_radps.col(c), options.gyro_bias_radps);
  }
  // With noise: zero mean and the sigma asked for. Standard errors over 15000 values:
  // sigma / sqrt(5000) per axis for a mean, sigma / sqrt(2 * 15000) for the sigma.
  options.accel_noise_mps2 = 0.03;
  simulation = simulate(options);
  Eigen::Matrix3Xd residual(3, kSamples);
  for (Eigen::Index i = 0; i < kSamples; ++i) {
    residual.col(i) =
        simulation.accel_mps2.col(i) -
        options.gravity_mps2 *
            (simulation.orientations[static_cast<std::size_t>(i)].conjugate() *
             Eigen::Vector3d::UnitZ());
  }
  const double sigma = options.accel_noise_mps2;
  EXPECT_LT(residual.rowwise().mean().cwiseAbs().maxCoeff(),
            5.0 * sigma / std::sqrt(double{kSamples}));
  EXPECT_NEAR(std::sqrt(residual.squaredNorm() / (3.0 * kSamples)), sigma,
              5.0 * sigma / std::sqrt(2.0 * 3 * kSamples));
}

// 3 x N body rates at the sample times: the mean of the rates of the steps either side
// (true_rates), the first and last step's at the ends.
Eigen::Matrix3Xd rates_at_stamps(const Simulation& simulation, double dt) {
  const Eigen::Matrix3Xd steps = true_rates(simulation, dt);
  const Eigen::Index n = steps.cols() + 1;
  Eigen::Matrix3Xd rates(3, n);
  rates.col(0) = steps.col(0);
  for (Eigen::Index i = 1; i + 1 < n; ++i) {
    rates.col(i) = 0.5 * (steps.col(i - 1) + steps.col(i));
  }
  rates.col(n - 1) = steps.col(n - 2);
  return rates;
}

TEST(Simulate, GyroscopeReadsTheBodyRateAtTheStamps) {
  // The central difference of the orientations: the rate at t_i, not the step after
  // it (tests/simulate_timing_test.cc integrates it over a second).
  for (Trajectory trajectory : {Trajectory::kSmoothTumble, Trajectory::kLevelVehicle}) {
    SimulationOptions options = noiseless(trajectory);
    options.samples = kLogSamples;
    options.inertial = true;
    options.gyro_noise_radps = 0.0;
    options.dwell_fraction = 0.3;  // holds read zero rate
    const Simulation simulation = simulate(options);
    const Eigen::Matrix3Xd expected = rates_at_stamps(simulation, 1.0 / options.rate_hz);
    for (Eigen::Index i = 0; i < kLogSamples; ++i) {
      const Eigen::Vector3d rate = simulation.gyro_radps.col(i) - options.gyro_bias_radps;
      ASSERT_LT((rate - expected.col(i)).norm(), 1e-12) << to_string(trajectory) << i;
      // Within a hold (the attitude held on both sides of sample i) the body is still.
      if (i + 1 < kLogSamples && simulation.dwell[static_cast<std::size_t>(i)] &&
          simulation.dwell[static_cast<std::size_t>(i + 1)]) {
        ASSERT_LT(rate.norm(), 1e-12) << "held sample " << i;
      }
    }
  }
}

TEST(Simulate, GyroscopeNoiseHasTheRequestedSigma) {
  SimulationOptions options = noiseless(Trajectory::kSmoothTumble);
  options.inertial = true;
  const Simulation simulation = simulate(options);
  const Eigen::Matrix3Xd residual =
      (simulation.gyro_radps - rates_at_stamps(simulation, 1.0 / options.rate_hz))
          .colwise() -
      options.gyro_bias_radps;
  const double sigma = options.gyro_noise_radps;
  const double n = static_cast<double>(residual.cols());
  EXPECT_LT(residual.rowwise().mean().cwiseAbs().maxCoeff(), 5.0 * sigma / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(residual.squaredNorm() / (3.0 * n)), sigma,
              5.0 * sigma / std::sqrt(2.0 * 3.0 * n));
}

TEST(Simulate, MisalignmentTurnsTheMagnetometerAgainstGravity) {
  // h_body = body_R_mag W (m - b): with the alignment, the angle between gravity and
  // the field (90 deg + the inclination) is the same in every pose; without it, it
  // wobbles by up to the misalignment angle either way.
  SimulationOptions options = noiseless(Trajectory::kTumble);
  options.inertial = true;
  options.accel_noise_mps2 = 0.0;
  const double misalignment = 3.0 * kDegToRad;
  options.body_R_mag =
      Eigen::AngleAxisd(misalignment, Eigen::Vector3d(1, 2, 3).normalized())
          .toRotationMatrix();
  const Simulation simulation = simulate(options);
  ExpectRawFollowsTheField(simulation);
  const Eigen::Matrix3Xd h = simulation.truth.apply_batch(simulation.raw);
  double lowest = kPi, highest = 0.0;
  for (Eigen::Index i = 0; i < h.cols(); ++i) {
    const Eigen::Vector3d up = simulation.accel_mps2.col(i).normalized();
    const double aligned = std::acos(
        std::clamp(up.dot((simulation.body_R_mag * h.col(i)).normalized()), -1.0, 1.0));
    ASSERT_NEAR(aligned, (90.0 + options.inclination_deg) * kDegToRad, 1e-9);
    const double raw_frame =
        std::acos(std::clamp(up.dot(h.col(i).normalized()), -1.0, 1.0));
    lowest = std::min(lowest, raw_frame);
    highest = std::max(highest, raw_frame);
  }
  // Over 5000 random poses the wobble reaches nearly its full +-3 deg.
  EXPECT_GT(highest - lowest, 1.5 * misalignment);
  EXPECT_LT(highest - lowest, 2.0 * misalignment + 1e-9);
}

}  // namespace
}  // namespace magcal
