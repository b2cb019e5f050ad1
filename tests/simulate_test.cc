#include "magcal/simulate.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>

namespace magcal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::int64_t kSamples = 5000;

SimulationOptions noiseless(Trajectory trajectory) {
  SimulationOptions options;
  options.truth =
      make_distortion(Eigen::Vector3d(10, -20, 30), Eigen::Vector3d(1.2, 1.0, 0.8),
                      Eigen::Vector3d(0.3, -0.2, 0.1), 50.0);
  options.trajectory = trajectory;
  options.samples = kSamples;
  options.noise_sigma = 0.0;
  options.quantisation = 0.0;
  return options;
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
                                           Trajectory::kUpperHemisphere,
                                           Trajectory::kCap),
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

}  // namespace
}  // namespace magcal
