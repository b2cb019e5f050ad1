#include "residual_structure.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "heading_error.h"
#include "magcal/fit.h"
#include "magcal/simulate.h"

namespace magcal::internal {
namespace {

// A fitted log and its residual analysis.
struct Analysed {
  ResidualStructure structure;
  double sigma = 0.0;  // the simulation's white noise, raw units
};

Analysed analyse(const Eigen::Matrix3Xd& raw, double sigma) {
  FitOptions options;
  options.min_coverage = 0.0;
  const FitSummary summary = fit(raw, options);
  EXPECT_TRUE(summary.calibration.Validate(nullptr)) << summary.message;
  Eigen::VectorXd distances;
  Eigen::Matrix3Xd directions;
  const Ellipsoid ellipsoid = ellipsoid_of(summary.calibration);
  EXPECT_TRUE(project_all(raw, ellipsoid, &distances, &directions));
  const Eigen::VectorXd weights = Eigen::VectorXd::Ones(raw.cols());
  FittedSamples fitted;
  fitted.ellipsoid = ellipsoid;
  fitted.distances = &distances;
  fitted.directions = &directions;
  fitted.weights = &weights;
  return {analyse_residuals(fitted, UncertaintyOptions(), 1e-10), sigma};
}

Simulation tumble(std::uint64_t seed) {
  SimulationOptions options;
  options.truth = thesis_truth();
  options.seed = seed;
  options.quantisation = 0.0;
  return simulate(options);
}

// The heading error over the sphere predicted from a structure, relative to that of its
// white covariance alone.
double structure_over_white(const Simulation& sim, const ResidualStructure& structure) {
  FitOptions options;
  options.min_coverage = 0.0;
  const Ellipsoid ellipsoid = ellipsoid_of(fit(sim.raw, options).calibration);
  const Eigen::Matrix3Xd none(3, 1);
  HeadingErrorInputs inputs;
  inputs.ellipsoid = ellipsoid;
  inputs.directions = &none;
  inputs.covariance = structure.white_covariance;
  const double white = predict_heading_error(inputs).sphere_deg;
  inputs.covariance = structure.time_covariance + structure.absorbed_covariance;
  return predict_heading_error(inputs).sphere_deg / white;
}

// On an exact model with white noise the structure terms leave the prediction where the
// white-noise covariance puts it: the second-difference sigma is the noise (its MAD-based
// estimate from 14,326 samples has a relative standard error of about
// 1.16 sqrt(2 / 14326) = 1.4 %; 6 % is 4 of them plus the fit's effect on the residual),
// and the ramps add at most a fraction of a standard error of their white-noise scatter:
// over 8 logs the prediction rises by under 3 % on average and 10 % at most.
TEST(ResidualStructure, WhiteNoiseLeavesThePredictionAlone) {
  double sum = 0.0, largest = 0.0;
  const int logs = 8;
  for (std::uint64_t seed = 1; seed <= logs; ++seed) {
    const Simulation sim = tumble(seed);
    const Analysed a = analyse(sim.raw, 0.3);
    EXPECT_NEAR(a.structure.white_sigma / a.sigma, 1.0, 0.06) << seed;
    EXPECT_FALSE(a.structure.structured) << seed;
    EXPECT_TRUE(a.structure.conditioned);
    EXPECT_GT(a.structure.revisited_cells, 90);
    const double ratio = structure_over_white(sim, a.structure);
    EXPECT_GE(ratio, 1.0 - 1e-9) << seed;
    sum += ratio;
    largest = std::max(largest, ratio);
  }
  EXPECT_LT(sum / logs, 1.03);
  EXPECT_LT(largest, 1.10);
}

// A disturbance correlated over 3 s (AR(1) at 100 Hz) of 1 % of the field: the scores it
// drives are correlated in time, but it does not repeat with direction (the orientations
// are random). (With an independent orientation per sample its radial component changes
// sign from sample to sample, so the second differences count it as white noise: whether
// the residual is "structured" depends on the motion, and is not asserted here.)
TEST(ResidualStructure, TimeCorrelatedDisturbanceIsSeenInTime) {
  Simulation sim = tumble(3);
  std::mt19937_64 random(3);
  std::normal_distribution<double> normal;
  const double rho = std::exp(-1.0 / 300.0);
  const double size = 0.01 * sim.truth.field_strength / std::sqrt(3.0);
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  const Eigen::Matrix3d unwarp = sim.truth.soft_iron.inverse();
  for (Eigen::Index i = 0; i < sim.raw.cols(); ++i) {
    for (int k = 0; k < 3; ++k) {
      d(k) = rho * d(k) + std::sqrt(1 - rho * rho) * size * normal(random);
    }
    sim.raw.col(i) += unwarp * d;
  }
  const Analysed a = analyse(sim.raw, 0.3);
  EXPECT_TRUE(a.structure.time_correlated);
  EXPECT_FALSE(a.structure.repeatable);
}

// A radial error that is a fixed function of direction (degree 3, which no ellipsoid
// absorbs) repeats at every visit: its variance is what repeatable_variance estimates.
// The 100 cells (about 20 degrees) average a degree-3 harmonic down a little; the cell
// means keep 80-100 % of its variance.
TEST(ResidualStructure, DirectionalErrorRepeats) {
  Simulation sim = tumble(4);
  const double amplitude = 0.01;
  double mean_square = 0.0;
  for (Eigen::Index i = 0; i < sim.raw.cols(); ++i) {
    const Eigen::Vector3d u = sim.directions.col(i);
    // sqrt(35/8) x (x^3 - 3 x y^2) -> unit mean square over the sphere (a sectoral
    // Y_3^3).
    const double y =
        std::sqrt(35.0 / 8.0) * (u.x() * u.x() * u.x() - 3 * u.x() * u.y() * u.y());
    const double s = amplitude * y;
    mean_square += s * s;
    const Eigen::Vector3d h = sim.truth.apply(sim.raw.col(i));
    sim.raw.col(i) = sim.truth.soft_iron.inverse() * (h * (1.0 + s)) + sim.truth.offset;
  }
  mean_square /= static_cast<double>(sim.raw.cols());
  const Analysed a = analyse(sim.raw, 0.3);
  EXPECT_TRUE(a.structure.repeatable);
  EXPECT_GT(a.structure.repeatable_variance, 0.7 * mean_square);
  EXPECT_LT(a.structure.repeatable_variance, 1.1 * mean_square);
}

TEST(ResidualStructure, OptionsAreValidated) {
  std::string error;
  UncertaintyOptions options;
  EXPECT_TRUE(options.Validate(&error));
  options.time_blocks = 1;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("time_blocks"), std::string::npos);
}

}  // namespace
}  // namespace magcal::internal
